//! The control_msgs/FollowJointTrajectory action, as a joint trajectory controller serves it
//! (MoveIt's way of running a plan): goals accepted or refused, feedback while one runs, cancel,
//! and each goal's result with its status, answered whenever the client asks for it. The
//! caller decides and moves; this keeps the protocol. One goal runs at a time.
//!
//! A client of the same action is here too, which the tests drive the server with (no
//! third-party client of this action installs from the Python registry).

use crate::Ros2Error;
use crate::msg::{
    FollowJointTrajectoryFeedback, FollowJointTrajectoryGoal, FollowJointTrajectoryResult, Time,
};
use crate::participant::Participant;
use ros2_client::action::{
    ActionClient, ActionClientQosPolicies, ActionServer, ActionServerQosPolicies,
    CancelGoalResponse, GetResultResponse, GoalId, GoalInfo, GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces;
use ros2_client::qos::{Durability, History};
use ros2_client::{ActionTypeName, Message, Name, QosProfile, RmwRequestId, ServiceMapping};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

impl Message for FollowJointTrajectoryGoal {}
impl Message for FollowJointTrajectoryResult {}
impl Message for FollowJointTrajectoryFeedback {}

type Server = ActionServer<
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    FollowJointTrajectoryFeedback,
>;
type Client = ActionClient<
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    FollowJointTrajectoryFeedback,
>;

/// How a goal ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalEnd {
    Succeeded,
    Aborted,
    Canceled,
}

/// What a client asked for.
#[derive(Debug, Clone)]
pub enum ActionRequest {
    /// A new goal, not yet answered: [`TrajectoryActionServer::accept`] or
    /// [`TrajectoryActionServer::reject`] it.
    Goal {
        id: GoalId,
        goal: Box<FollowJointTrajectoryGoal>,
    },
    /// Stop these goals (already told the client they are being canceled); end each with
    /// [`GoalEnd::Canceled`].
    Cancel { ids: Vec<GoalId> },
}

#[derive(Debug)]
struct Tracked {
    info: GoalInfo,
    status: GoalStatusEnum,
    request: Option<RmwRequestId>,
    result: Option<FollowJointTrajectoryResult>,
    /// Result requests not yet answered.
    waiting: Vec<RmwRequestId>,
}

pub struct TrajectoryActionServer {
    server: Server,
    goals: BTreeMap<GoalId, Tracked>,
    name: String,
}

impl std::fmt::Debug for TrajectoryActionServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrajectoryActionServer")
            .field("name", &self.name)
            .field("goals", &self.goals.len())
            .finish_non_exhaustive()
    }
}

fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Goal statuses: the last kept for a client that joins late.
fn status_qos() -> QosProfile {
    QosProfile::publisher_default()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// The action's name and its type, control_msgs/FollowJointTrajectory.
fn action_names(name: &str) -> Result<(Name, ActionTypeName), Ros2Error> {
    Ok((
        action_name(name)?,
        ActionTypeName::new("control_msgs", "FollowJointTrajectory"),
    ))
}

fn action_error(name: &str, e: impl std::fmt::Debug) -> Ros2Error {
    Ros2Error::Topic {
        topic: name.to_string(),
        reason: format!("{e:?}"),
    }
}

fn stamp(t: Time) -> builtin_interfaces::Time {
    builtin_interfaces::Time::new(t.sec, t.nanosec)
}

fn action_name(name: &str) -> Result<Name, Ros2Error> {
    let bad = |reason: String| Ros2Error::Topic {
        topic: name.to_string(),
        reason,
    };
    let (namespace, base) = name
        .rsplit_once('/')
        .ok_or_else(|| bad("expected an absolute name, /namespace/name".into()))?;
    Name::new(if namespace.is_empty() { "/" } else { namespace }, base)
        .map_err(|e| bad(format!("{e:?}")))
}

/// The cancel request's goal, read through its encoding (ros2-client keeps the field to
/// itself): a zero id with a zero stamp asks for every goal.
#[derive(Deserialize, Serialize)]
struct CancelRequestFields {
    goal_id: [u8; 16],
    sec: i32,
    nanosec: u32,
}

impl TrajectoryActionServer {
    /// The action `name` (`/scaled_joint_trajectory_controller/follow_joint_trajectory`).
    pub fn new(
        participant: &mut Participant,
        name: &str,
    ) -> Result<TrajectoryActionServer, Ros2Error> {
        let qos = ActionServerQosPolicies {
            goal_service: service_qos(),
            result_service: service_qos(),
            cancel_service: service_qos(),
            feedback_publisher: service_qos(),
            status_publisher: status_qos(),
        };
        let (action, kind) = action_names(name)?;
        let server = participant
            .node_mut()
            .create_action_server(ServiceMapping::Enhanced, &action, &kind, qos)
            .map_err(|e| action_error(name, e))?;
        Ok(TrajectoryActionServer {
            server,
            goals: BTreeMap::new(),
            name: name.to_string(),
        })
    }

    fn fail(&self, what: &str, e: impl std::fmt::Debug) -> Ros2Error {
        Ros2Error::Publish {
            topic: self.name.clone(),
            reason: format!("{what}: {e:?}"),
        }
    }

    /// New goals and cancel requests since the last call; answers result requests itself.
    pub fn poll(&mut self, now: Time) -> Result<Vec<ActionRequest>, Ros2Error> {
        let mut requests = Vec::new();
        while let Some((request, goal)) = self
            .server
            .receive_goal()
            .map_err(|e| self.fail("goal", e))?
        {
            self.goals.insert(
                goal.goal_id,
                Tracked {
                    info: GoalInfo {
                        goal_id: goal.goal_id,
                        stamp: stamp(now),
                    },
                    status: GoalStatusEnum::Unknown,
                    request: Some(request),
                    result: None,
                    waiting: Vec::new(),
                },
            );
            requests.push(ActionRequest::Goal {
                id: goal.goal_id,
                goal: Box::new(goal.goal),
            });
        }
        while let Some((request, cancel)) = self
            .server
            .receive_cancel_request()
            .map_err(|e| self.fail("cancel", e))?
        {
            let fields: Option<CancelRequestFields> = crate::msg::to_cdr(&cancel)
                .ok()
                .and_then(|bytes| crate::msg::from_cdr(&bytes).ok());
            let everything = fields
                .as_ref()
                .is_none_or(|f| f.goal_id == [0; 16] && f.sec == 0 && f.nanosec == 0);
            let named = fields.map(|f| uuid_bytes(&f.goal_id));
            let canceling: Vec<GoalInfo> = self
                .goals
                .values_mut()
                .filter(|t| {
                    matches!(
                        t.status,
                        GoalStatusEnum::Accepted | GoalStatusEnum::Executing
                    )
                })
                .filter(|t| everything || named.as_ref() == Some(&t.info.goal_id))
                .map(|t| {
                    t.status = GoalStatusEnum::Canceling;
                    t.info.clone()
                })
                .collect();
            let return_code = if canceling.is_empty() {
                CancelGoalResponseEnum::UnknownGoal
            } else {
                CancelGoalResponseEnum::None
            };
            let ids = canceling.iter().map(|g| g.goal_id).collect::<Vec<_>>();
            self.server
                .send_cancel_response(
                    request,
                    CancelGoalResponse {
                        return_code,
                        goals_canceling: canceling,
                    },
                )
                .map_err(|e| self.fail("cancel response", e))?;
            if !ids.is_empty() {
                self.publish_statuses()?;
                requests.push(ActionRequest::Cancel { ids });
            }
        }
        while let Some((request, asked)) = self
            .server
            .receive_result_request()
            .map_err(|e| self.fail("result request", e))?
        {
            match self.goals.get_mut(&asked.goal_id) {
                Some(t) => t.waiting.push(request),
                None => {
                    self.server
                        .send_result(
                            request,
                            GetResultResponse {
                                status: GoalStatusEnum::Unknown,
                                result: FollowJointTrajectoryResult::default(),
                            },
                        )
                        .map_err(|e| self.fail("result", e))?;
                }
            }
        }
        self.answer_results()?;
        Ok(requests)
    }

    fn respond(&mut self, id: GoalId, accepted: bool, now: Time) -> Result<(), Ros2Error> {
        let request = self.goals.get_mut(&id).and_then(|t| t.request.take());
        if let Some(request) = request {
            self.server
                .send_goal_response(
                    request,
                    SendGoalResponse {
                        accepted,
                        stamp: stamp(now),
                    },
                )
                .map_err(|e| self.fail("goal response", e))?;
        }
        Ok(())
    }

    /// Accepts the goal and starts it.
    pub fn accept(&mut self, id: GoalId, now: Time) -> Result<(), Ros2Error> {
        self.respond(id, true, now)?;
        if let Some(t) = self.goals.get_mut(&id) {
            t.status = GoalStatusEnum::Executing;
        }
        self.publish_statuses()
    }

    /// Refuses the goal: the client's goal response says so, and nothing runs.
    pub fn reject(&mut self, id: GoalId, now: Time) -> Result<(), Ros2Error> {
        self.respond(id, false, now)?;
        self.goals.remove(&id);
        Ok(())
    }

    pub fn feedback(
        &self,
        id: GoalId,
        feedback: FollowJointTrajectoryFeedback,
    ) -> Result<(), Ros2Error> {
        self.server
            .send_feedback(id, feedback)
            .map_err(|e| self.fail("feedback", e))
    }

    /// Ends the goal with `result`; its client gets it when it asks (or now, if it has).
    pub fn finish(
        &mut self,
        id: GoalId,
        end: GoalEnd,
        result: FollowJointTrajectoryResult,
    ) -> Result<(), Ros2Error> {
        if let Some(t) = self.goals.get_mut(&id) {
            t.status = match end {
                GoalEnd::Succeeded => GoalStatusEnum::Succeeded,
                GoalEnd::Aborted => GoalStatusEnum::Aborted,
                GoalEnd::Canceled => GoalStatusEnum::Canceled,
            };
            t.result = Some(result);
        }
        self.publish_statuses()?;
        self.answer_results()
    }

    fn answer_results(&mut self) -> Result<(), Ros2Error> {
        let mut answers = Vec::new();
        for t in self.goals.values_mut() {
            if let Some(result) = &t.result {
                for request in t.waiting.drain(..) {
                    answers.push((request, t.status, result.clone()));
                }
            }
        }
        for (request, status, result) in answers {
            self.server
                .send_result(request, GetResultResponse { status, result })
                .map_err(|e| self.fail("result", e))?;
        }
        Ok(())
    }

    fn publish_statuses(&mut self) -> Result<(), Ros2Error> {
        let status_list = self
            .goals
            .values()
            .filter(|t| t.status != GoalStatusEnum::Unknown)
            .map(|t| GoalStatus {
                goal_info: t.info.clone(),
                status: t.status,
            })
            .collect();
        self.server
            .send_goal_statuses(GoalStatusArray { status_list })
            .map_err(|e| self.fail("status", e))
    }
}

fn uuid_bytes(bytes: &[u8; 16]) -> GoalId {
    GoalId {
        uuid: uuid::Uuid::from_bytes(*bytes),
    }
}

/// A client of the action, polled: for tests, and for a cell that drives a ROS 2 arm.
pub struct TrajectoryActionClient {
    client: Client,
    /// The action's services as DDS names them, which must be discovered before a request.
    services: Vec<(String, bool)>,
}

impl std::fmt::Debug for TrajectoryActionClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrajectoryActionClient")
            .finish_non_exhaustive()
    }
}

impl TrajectoryActionClient {
    pub fn new(
        participant: &mut Participant,
        name: &str,
    ) -> Result<TrajectoryActionClient, Ros2Error> {
        let qos = ActionClientQosPolicies {
            goal_service: service_qos(),
            result_service: service_qos(),
            cancel_service: service_qos(),
            feedback_subscription: service_qos(),
            status_subscription: status_qos(),
        };
        let (action, kind) = action_names(name)?;
        let client = participant
            .node_mut()
            .create_action_client(ServiceMapping::Enhanced, &action, &kind, qos)
            .map_err(|e| action_error(name, e))?;
        let base = format!("{}/_action", name.trim_end_matches('/'));
        let services = ["send_goal", "get_result", "cancel_goal"]
            .iter()
            .flat_map(|s| {
                [
                    (format!("rq{base}/{s}Request"), true),
                    (format!("rr{base}/{s}Reply"), false),
                ]
            })
            .collect();
        Ok(TrajectoryActionClient { client, services })
    }

    /// Waits up to `timeout` for the server's services to be discovered.
    pub fn wait_for_server(&self, participant: &Participant, timeout: std::time::Duration) -> bool {
        let until = std::time::Instant::now() + timeout;
        loop {
            if self
                .services
                .iter()
                .all(|(n, reader)| participant.discovered(n, *reader))
            {
                // Discovered is not yet matched: the endpoints' own handshake follows.
                std::thread::sleep(std::time::Duration::from_millis(200));
                return true;
            }
            if std::time::Instant::now() >= until {
                return false;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }

    fn fail(e: impl std::fmt::Debug) -> Ros2Error {
        Ros2Error::Publish {
            topic: "follow_joint_trajectory".into(),
            reason: format!("{e:?}"),
        }
    }

    /// Sends `goal`; waits up to `timeout` for the answer: accepted or not, `None` if none came.
    pub fn send(
        &self,
        goal: FollowJointTrajectoryGoal,
        timeout: std::time::Duration,
    ) -> Result<(GoalId, Option<bool>), Ros2Error> {
        let (request, id) = self.client.send_goal(goal).map_err(Self::fail)?;
        let until = std::time::Instant::now() + timeout;
        while std::time::Instant::now() < until {
            if let Some(answer) = self
                .client
                .receive_goal_response(request)
                .map_err(Self::fail)?
            {
                return Ok((id, Some(answer.accepted)));
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        Ok((id, None))
    }

    /// Asks for the goal's result and waits up to `timeout` for it: its final status and
    /// the result.
    pub fn result(
        &self,
        id: GoalId,
        timeout: std::time::Duration,
    ) -> Result<Option<(GoalStatusEnum, FollowJointTrajectoryResult)>, Ros2Error> {
        let request = self.client.request_result(id).map_err(Self::fail)?;
        let until = std::time::Instant::now() + timeout;
        while std::time::Instant::now() < until {
            if let Some((status, result)) =
                self.client.receive_result(request).map_err(Self::fail)?
            {
                return Ok(Some((status, result)));
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        Ok(None)
    }

    /// Asks the server to cancel the goal; whether it agreed comes back as the goal's status.
    pub fn cancel(&self, id: GoalId) -> Result<(), Ros2Error> {
        self.client.cancel_goal(id).map(|_| ()).map_err(Self::fail)
    }

    /// Feedback that has arrived for the goal, oldest first.
    pub fn feedback(&self, id: GoalId) -> Vec<FollowJointTrajectoryFeedback> {
        let mut all = Vec::new();
        while let Ok(Some(f)) = self.client.receive_feedback(id) {
            all.push(f);
        }
        all
    }
}
