//! A FollowJointTrajectory goal as the twin runs it: checked as a topic's trajectory is,
//! then watched as it runs against its path tolerances, and at its end against its goal
//! tolerances within its goal time tolerance; feedback as it goes.

use super::trajectory::{TrajectoryError, trajectory_path};
use twinpick_robot::planner::MotionModel;
use twinpick_robot::safety::SafetyEnvelope;
use twinpick_robot::ur::JOINT_NAMES;
use twinpick_ros2::msg::{
    FollowJointTrajectoryFeedback, FollowJointTrajectoryGoal, FollowJointTrajectoryResult as Code,
    Header, JointTolerance, JointTrajectoryPoint, Time,
};

/// A goal's position tolerance at its end where it gives none, rad.
pub const DEFAULT_GOAL_TOLERANCE_RAD: f64 = 1e-3;
/// How long past its last point a goal may take to come within its tolerance where it gives
/// no goal time tolerance, s.
pub const DEFAULT_GOAL_TIME_TOLERANCE_S: f64 = 1.0;

/// A goal being run.
#[derive(Debug, Clone)]
pub struct RunningGoal {
    pub samples: Vec<(f64, [f64; 6])>,
    pub started_s: f64,
    path_tolerance: [Option<f64>; 6],
    goal_tolerance: [f64; 6],
    goal_time_tolerance_s: f64,
}

/// What the goal's watch found this step.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Running,
    Done(Code),
    /// Stop the arm and end the goal with this result.
    Abort(Code),
}

fn refused(code: i32, error_string: String) -> Code {
    Code {
        error_code: code,
        error_string,
    }
}

/// The tolerances by arm joint: `None` unchecked.
fn tolerances(
    given: &[JointTolerance],
    default: Option<f64>,
    what: &str,
) -> Result<[Option<f64>; 6], Code> {
    let mut by_joint = [default; 6];
    for t in given {
        let Some(j) = JOINT_NAMES.iter().position(|n| *n == t.name) else {
            return Err(refused(
                Code::INVALID_JOINTS,
                format!(
                    "{what}: no joint {:?}; expected one of {JOINT_NAMES:?}",
                    t.name
                ),
            ));
        };
        by_joint[j] = match t.position {
            p if p > 0.0 => Some(p),
            p if p < 0.0 => None,
            _ => default,
        };
    }
    Ok(by_joint)
}

impl RunningGoal {
    /// The goal's path from `q_now`, or the result that refuses it.
    pub fn plan(
        goal: &FollowJointTrajectoryGoal,
        q_now: [f64; 6],
        model: &MotionModel,
        envelope: &SafetyEnvelope,
        tool0_from_tcp: &nalgebra::Isometry3<f64>,
        period_s: f64,
        now_s: f64,
    ) -> Result<RunningGoal, Code> {
        if !goal.multi_dof_trajectory.points.is_empty() {
            return Err(refused(
                Code::INVALID_JOINTS,
                "multi_dof_trajectory: the UR10 has no multi-DOF joints".into(),
            ));
        }
        let samples = trajectory_path(
            &goal.trajectory,
            q_now,
            model,
            envelope,
            tool0_from_tcp,
            period_s,
        )
        .map_err(|e: TrajectoryError| refused(e.code(), e.to_string()))?;
        let path_tolerance = tolerances(&goal.path_tolerance, None, "path_tolerance")?;
        let goal_tolerance = tolerances(
            &goal.goal_tolerance,
            Some(DEFAULT_GOAL_TOLERANCE_RAD),
            "goal_tolerance",
        )?
        .map(|t| t.unwrap_or(f64::INFINITY));
        let goal_time = goal.goal_time_tolerance.as_secs();
        Ok(RunningGoal {
            samples,
            started_s: now_s,
            path_tolerance,
            goal_tolerance,
            goal_time_tolerance_s: if goal_time > 0.0 {
                goal_time
            } else {
                DEFAULT_GOAL_TIME_TOLERANCE_S
            },
        })
    }

    pub fn duration_s(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.0)
    }

    /// Where the arm should be `elapsed_s` after the start.
    pub fn desired(&self, elapsed_s: f64) -> [f64; 6] {
        let k = self.samples.partition_point(|(t, _)| *t <= elapsed_s);
        self.samples[k.saturating_sub(1).min(self.samples.len() - 1)].1
    }

    /// Checks the arm at `q` at sim time `now_s`.
    pub fn watch(&self, q: [f64; 6], now_s: f64) -> Verdict {
        let elapsed = now_s - self.started_s;
        let desired = self.desired(elapsed);
        for j in 0..6 {
            if let Some(tol) = self.path_tolerance[j]
                && (q[j] - desired[j]).abs() > tol
            {
                return Verdict::Abort(refused(
                    Code::PATH_TOLERANCE_VIOLATED,
                    format!(
                        "{} {:.4} rad off its path at {elapsed:.2} s, past its tolerance {tol:.4} rad",
                        JOINT_NAMES[j],
                        (q[j] - desired[j]).abs()
                    ),
                ));
            }
        }
        if elapsed < self.duration_s() {
            return Verdict::Running;
        }
        let end = self.samples.last().map_or(q, |s| s.1);
        let off = (0..6).find(|&j| (q[j] - end[j]).abs() > self.goal_tolerance[j]);
        match off {
            None => Verdict::Done(Code::default()),
            Some(_) if elapsed <= self.duration_s() + self.goal_time_tolerance_s => {
                Verdict::Running
            }
            Some(j) => Verdict::Abort(refused(
                Code::GOAL_TOLERANCE_VIOLATED,
                format!(
                    "{} {:.4} rad from its goal {:.2} s after the trajectory's end, past its tolerance {:.4} rad",
                    JOINT_NAMES[j],
                    (q[j] - end[j]).abs(),
                    elapsed - self.duration_s(),
                    self.goal_tolerance[j]
                ),
            )),
        }
    }

    /// Desired, actual and their difference now.
    pub fn feedback(&self, q: [f64; 6], qd: [f64; 6], now_s: f64) -> FollowJointTrajectoryFeedback {
        let elapsed = now_s - self.started_s;
        let desired = self.desired(elapsed);
        let at = twinpick_ros2::msg::Duration::from_secs(elapsed);
        let point = |positions: Vec<f64>, velocities: Vec<f64>| JointTrajectoryPoint {
            positions,
            velocities,
            time_from_start: at,
            ..JointTrajectoryPoint::default()
        };
        FollowJointTrajectoryFeedback {
            header: Header::new(Time::from_secs(now_s), ""),
            joint_names: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            desired: point(desired.to_vec(), Vec::new()),
            actual: point(q.to_vec(), qd.to_vec()),
            error: point((0..6).map(|j| desired[j] - q[j]).collect(), Vec::new()),
            ..FollowJointTrajectoryFeedback::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;
    use twinpick_ros2::msg::JointTrajectory;

    const HOME: [f64; 6] = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];

    fn goal(to: [f64; 6], seconds: f64) -> FollowJointTrajectoryGoal {
        FollowJointTrajectoryGoal {
            trajectory: JointTrajectory::through(&JOINT_NAMES, &[(seconds, &to)]),
            ..FollowJointTrajectoryGoal::default()
        }
    }

    fn plan(g: &FollowJointTrajectoryGoal) -> Result<RunningGoal, Code> {
        RunningGoal::plan(
            g,
            HOME,
            &MotionModel::UR10,
            &SafetyEnvelope::default(),
            &Isometry3::translation(0.0, 0.0, 0.16),
            0.008,
            10.0,
        )
    }

    #[test]
    fn a_goal_succeeds_only_within_its_tolerance_in_its_time() {
        let mut to = HOME;
        to[0] = 0.2;
        let running = plan(&goal(to, 2.0)).expect("plans");
        assert_eq!(running.watch(HOME, 11.0), Verdict::Running);
        assert_eq!(running.watch(to, 12.0), Verdict::Done(Code::default()));
        let mut short = to;
        short[0] -= 0.01;
        assert_eq!(
            running.watch(short, 12.5),
            Verdict::Running,
            "within the goal time"
        );
        match running.watch(short, 13.5) {
            Verdict::Abort(r) => {
                assert_eq!(r.error_code, Code::GOAL_TOLERANCE_VIOLATED);
                assert!(
                    r.error_string.contains("shoulder_pan_joint"),
                    "{}",
                    r.error_string
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_path_tolerance_aborts_a_goal_left_behind() {
        let mut to = HOME;
        to[0] = 0.4;
        let mut g = goal(to, 2.0);
        g.path_tolerance.push(JointTolerance {
            name: "shoulder_pan_joint".into(),
            position: 0.05,
            ..JointTolerance::default()
        });
        let running = plan(&g).expect("plans");
        // Halfway in time the path is at 0.2: the arm still at home is 0.2 rad behind.
        match running.watch(HOME, 11.0) {
            Verdict::Abort(r) => assert_eq!(r.error_code, Code::PATH_TOLERANCE_VIOLATED),
            other => panic!("{other:?}"),
        }
        let feedback = running.feedback(HOME, [0.0; 6], 11.0);
        assert!(
            (feedback.error.positions[0] - 0.2).abs() < 0.01,
            "{feedback:?}"
        );
        g.goal_tolerance.push(JointTolerance {
            name: "gripper".into(),
            ..JointTolerance::default()
        });
        assert_eq!(
            plan(&g).map(|_| ()).expect_err("no such joint").error_code,
            Code::INVALID_JOINTS
        );
    }
}
