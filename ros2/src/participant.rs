//! The live side: a ROS 2 node on a DDS domain, in pure Rust (ros2-client on RustDDS).

use crate::Ros2Error;
use crate::msg::{Bool, JointTrajectory, RosMessage, Time};
use crate::sink::Sink;
use crate::topics::{Delivery, Topic, Topics};
use ros2_client::dds::rustdds::{DomainParticipant, DomainParticipantBuilder};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::collections::HashMap;
use std::net::{IpAddr, Ipv4Addr};

/// Which domain, and who may see it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParticipantConfig {
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u16,
    /// The node's name, as `ros2 node list` shows it.
    pub node_name: String,
    /// Loopback only, as `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`: nothing leaves the
    /// machine. Off, the twin is seen on every network the machine is on.
    pub localhost_only: bool,
}

impl Default for ParticipantConfig {
    fn default() -> Self {
        ParticipantConfig {
            domain_id: 0,
            node_name: "twinpick".into(),
            localhost_only: true,
        }
    }
}

/// The twin's node: publishes what it is given, and takes trajectories and gripper commands.
pub struct Participant {
    domain: DomainParticipant,
    node: Node,
    publishers: HashMap<String, Box<dyn Any + Send>>,
    trajectories: Subscription<JointTrajectory>,
    gripper: Subscription<Bool>,
    topics: Topics,
}

impl std::fmt::Debug for Participant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Participant")
            .field("domain_id", &self.node.domain_id())
            .field("publishers", &self.publishers.keys().collect::<Vec<_>>())
            .finish_non_exhaustive()
    }
}

fn qos(delivery: Delivery) -> QosProfile {
    let base = QosProfile::publisher_default();
    match delivery {
        Delivery::SensorData => base
            .reliability_best_effort()
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 5 }),
        Delivery::State => base
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 }),
        Delivery::Transforms => base
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 100 }),
        Delivery::Latched => base
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 }),
    }
}

fn topic_error(topic: &Topic, reason: impl std::fmt::Display) -> Ros2Error {
    Ros2Error::Topic {
        topic: topic.name.clone(),
        reason: reason.to_string(),
    }
}

/// `/a/b/c` as ros2-client names it: namespace `/a/b`, base `c`.
fn ros_name(topic: &Topic) -> Result<Name, Ros2Error> {
    let (namespace, base) = topic
        .name
        .rsplit_once('/')
        .ok_or_else(|| topic_error(topic, "expected an absolute name, /namespace/name"))?;
    Name::new(if namespace.is_empty() { "/" } else { namespace }, base)
        .map_err(|e| topic_error(topic, format!("{e:?}")))
}

fn create_topic<M: RosMessage>(
    node: &mut Node,
    topic: &Topic,
) -> Result<ros2_client::dds::rustdds::Topic, Ros2Error> {
    node.create_topic(
        &ros_name(topic)?,
        MessageTypeName::new(M::PACKAGE, M::NAME),
        &qos(topic.delivery),
    )
    .map_err(|e| topic_error(topic, format!("{e:?}")))
}

impl Participant {
    /// Joins the domain and declares every topic the twin publishes, so that subscribers
    /// match before the first message.
    pub fn new(config: &ParticipantConfig, topics: Topics) -> Result<Participant, Ros2Error> {
        let join = |reason: String| Ros2Error::Join {
            domain_id: config.domain_id,
            reason,
        };
        let mut builder = DomainParticipantBuilder::new(config.domain_id);
        if config.localhost_only {
            builder = builder
                .with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)])
                .same_host_loopback(true);
        }
        let domain = builder.build().map_err(|e| join(format!("{e:?}")))?;
        let context =
            Context::from_domain_participant(domain.clone()).map_err(|e| join(format!("{e:?}")))?;
        let name = NodeName::new("/", &config.node_name)
            .map_err(|e| join(format!("node name {:?}: {e:?}", config.node_name)))?;
        let mut node = context
            .new_node(name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| join(format!("{e:?}")))?;
        let trajectory_topic =
            create_topic::<JointTrajectory>(&mut node, &topics.joint_trajectory)?;
        let trajectories = node
            .create_subscription(&trajectory_topic, None)
            .map_err(|e| topic_error(&topics.joint_trajectory, format!("{e:?}")))?;
        let gripper_topic = create_topic::<Bool>(&mut node, &topics.gripper_command)?;
        let gripper = node
            .create_subscription(&gripper_topic, None)
            .map_err(|e| topic_error(&topics.gripper_command, format!("{e:?}")))?;
        Ok(Participant {
            domain,
            node,
            publishers: HashMap::new(),
            trajectories,
            gripper,
            topics,
        })
    }

    /// Waits up to `timeout` for another node's subscriber on `topic` to be discovered: a
    /// reliable message published before it is reaches no one.
    pub fn wait_for_subscriber(&self, topic: &Topic, timeout: std::time::Duration) -> bool {
        let until = std::time::Instant::now() + timeout;
        while self.node.subscription_count(&topic.name) == 0 {
            if std::time::Instant::now() >= until {
                return false;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        // Discovered is not yet matched: the endpoints' own handshake follows.
        std::thread::sleep(std::time::Duration::from_millis(200));
        true
    }

    /// Whether another participant has a reader (`reader` true) or a writer on the DDS topic
    /// `dds_name` (`rq/.../send_goalRequest`, say): what a request needs before it is sent,
    /// since a request sent before its service is discovered reaches no one.
    pub(crate) fn discovered(&self, dds_name: &str, reader: bool) -> bool {
        if reader {
            self.domain
                .discovered_readers()
                .iter()
                .any(|r| r.subscription_topic_data.topic_name == dds_name)
        } else {
            self.domain
                .discovered_writers()
                .iter()
                .any(|w| w.publication_topic_data.topic_name == dds_name)
        }
    }

    pub(crate) fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }

    pub fn topics(&self) -> &Topics {
        &self.topics
    }

    /// Creates `topic`'s publisher now rather than at its first message.
    pub fn declare<M: RosMessage + Send + 'static>(
        &mut self,
        topic: &Topic,
    ) -> Result<(), Ros2Error> {
        self.publisher::<M>(topic).map(|_| ())
    }

    fn publisher<M: RosMessage + Send + 'static>(
        &mut self,
        topic: &Topic,
    ) -> Result<&Publisher<M>, Ros2Error> {
        if !self.publishers.contains_key(&topic.name) {
            let dds_topic = create_topic::<M>(&mut self.node, topic)?;
            let publisher = self
                .node
                .create_publisher::<M>(&dds_topic, None)
                .map_err(|e| topic_error(topic, format!("{e:?}")))?;
            self.publishers
                .insert(topic.name.clone(), Box::new(publisher));
        }
        self.publishers
            .get(&topic.name)
            .and_then(|p| p.downcast_ref::<Publisher<M>>())
            .ok_or_else(|| {
                topic_error(
                    topic,
                    format!("published before as another type than {}", M::type_name()),
                )
            })
    }

    /// The trajectories that arrived since the last call, oldest first.
    pub fn take_trajectories(&self) -> Vec<Result<JointTrajectory, Ros2Error>> {
        take_all(&self.trajectories, &self.topics.joint_trajectory)
    }

    /// The gripper commands that arrived since the last call: `true` to close.
    pub fn take_gripper_commands(&self) -> Vec<Result<bool, Ros2Error>> {
        take_all(&self.gripper, &self.topics.gripper_command)
            .into_iter()
            .map(|r| r.map(|b| b.data))
            .collect()
    }
}

fn take_all<M>(from: &Subscription<M>, topic: &Topic) -> Vec<Result<M, Ros2Error>>
where
    M: RosMessage + for<'de> Deserialize<'de> + 'static,
{
    let mut taken = Vec::new();
    loop {
        match from.take() {
            Ok(Some((message, _))) => taken.push(Ok(message)),
            Ok(None) => return taken,
            Err(e) => {
                taken.push(Err(Ros2Error::Decode {
                    topic: topic.name.clone(),
                    expected: M::type_name(),
                    reason: format!("{e:?}"),
                }));
                return taken;
            }
        }
    }
}

impl Sink for Participant {
    fn write<M: RosMessage + Send + 'static>(
        &mut self,
        topic: &Topic,
        _stamp: Time,
        message: M,
    ) -> Result<(), Ros2Error> {
        let publisher = self.publisher::<M>(topic)?;
        publisher.publish(message).map_err(|e| Ros2Error::Publish {
            topic: topic.name.clone(),
            reason: format!("{e:?}"),
        })
    }
}
