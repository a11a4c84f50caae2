//! The other side: the same topics written as a ROS 2 bag in MCAP (CDR messages, `ros2msg`
//! schemas), which `ros2 bag play`, Foxglove and rerun open.

use crate::Ros2Error;
use crate::msg::{RosMessage, Time, to_cdr};
use crate::sink::Sink;
use crate::topics::{Delivery, Topic};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// A bag being written; [`Bag::finish`] writes its index.
pub struct Bag {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// Channel ids by topic name, with the type each was opened for.
    channels: HashMap<String, (u16, String)>,
    sequence: u32,
    messages: u64,
}

impl std::fmt::Debug for Bag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bag")
            .field("path", &self.path)
            .field("messages", &self.messages)
            .finish_non_exhaustive()
    }
}

/// The QoS rosbag2 records a topic with, so that `ros2 bag play` offers it again the same way.
fn offered_qos(delivery: Delivery) -> String {
    let (reliability, durability, depth) = match delivery {
        Delivery::SensorData => (2, 2, 5),
        Delivery::State => (1, 2, 10),
        Delivery::Transforms => (1, 2, 100),
        Delivery::Latched => (1, 1, 1),
    };
    format!(
        "- history: 1\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n"
    )
}

impl Bag {
    pub fn create(path: &Path) -> Result<Bag, Ros2Error> {
        let fail = |reason: String| Ros2Error::Bag {
            path: path.display().to_string(),
            reason,
        };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .map_err(|e| fail(format!("cannot create its folder: {e}")))?;
        }
        let file = File::create(path).map_err(|e| fail(format!("cannot create it: {e}")))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(Some(mcap::Compression::Lz4))
            .chunk_size(Some(4 * 1024 * 1024))
            .create(BufWriter::new(file))
            .map_err(|e| fail(e.to_string()))?;
        Ok(Bag {
            path: path.to_path_buf(),
            writer,
            channels: HashMap::new(),
            sequence: 0,
            messages: 0,
        })
    }

    fn fail(&self, reason: impl std::fmt::Display) -> Ros2Error {
        Ros2Error::Bag {
            path: self.path.display().to_string(),
            reason: reason.to_string(),
        }
    }

    fn channel<M: RosMessage>(&mut self, topic: &Topic) -> Result<u16, Ros2Error> {
        if let Some((id, type_name)) = self.channels.get(&topic.name) {
            return if *type_name == M::type_name() {
                Ok(*id)
            } else {
                Err(self.fail(format!(
                    "topic {} was opened for {type_name}, not {}",
                    topic.name,
                    M::type_name()
                )))
            };
        }
        let schema = self
            .writer
            .add_schema(&M::type_name(), "ros2msg", M::schema().as_bytes())
            .map_err(|e| self.fail(e))?;
        let metadata = BTreeMap::from([(
            "offered_qos_profiles".to_string(),
            offered_qos(topic.delivery),
        )]);
        let id = self
            .writer
            .add_channel(schema, &topic.name, "cdr", &metadata)
            .map_err(|e| self.fail(e))?;
        self.channels
            .insert(topic.name.clone(), (id, M::type_name()));
        Ok(id)
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary and index, and closes the file.
    pub fn finish(mut self) -> Result<PathBuf, Ros2Error> {
        self.writer.finish().map_err(|e| self.fail(e))?;
        Ok(self.path)
    }
}

impl Sink for Bag {
    fn write<M: RosMessage + Send + 'static>(
        &mut self,
        topic: &Topic,
        stamp: Time,
        message: M,
    ) -> Result<(), Ros2Error> {
        let channel_id = self.channel::<M>(topic)?;
        let data = to_cdr(&message).map_err(|e| Ros2Error::Encode {
            topic: topic.name.clone(),
            type_name: M::type_name(),
            reason: e.to_string(),
        })?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: stamp.as_nanos(),
            publish_time: stamp.as_nanos(),
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(|e| self.fail(e))?;
        self.messages += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Clock, StringMsg, from_cdr};

    #[test]
    fn a_bag_reads_back_with_its_schemas() {
        let dir = tempfile::tempdir().expect("a folder");
        let path = dir.path().join("run.mcap");
        let mut bag = Bag::create(&path).expect("created");
        let clock = Topic::new("/clock", Delivery::State);
        for k in 0..3 {
            let t = Time::from_secs(f64::from(k) * 0.5);
            bag.write(&clock, t, Clock { clock: t }).expect("written");
        }
        let description = Topic::new("/robot_description", Delivery::Latched);
        bag.write(
            &description,
            Time::default(),
            StringMsg {
                data: "<robot/>".into(),
            },
        )
        .expect("written");
        assert!(
            bag.write(&clock, Time::default(), StringMsg::default())
                .is_err(),
            "a topic keeps its type"
        );
        bag.finish().expect("finished");
        let bytes = std::fs::read(&path).expect("read");
        let mut clocks = Vec::new();
        for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
            let message = message.expect("a message");
            let schema = message.channel.schema.as_ref().expect("a schema");
            assert_eq!(schema.encoding, "ros2msg");
            assert_eq!(message.channel.message_encoding, "cdr");
            if message.channel.topic == "/clock" {
                assert_eq!(schema.name, "rosgraph_msgs/msg/Clock");
                clocks.push(
                    from_cdr::<Clock>(&message.data)
                        .expect("a clock")
                        .clock
                        .as_secs(),
                );
            }
        }
        assert_eq!(clocks, [0.0, 0.5, 1.0]);
    }
}
