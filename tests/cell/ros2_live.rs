//! `twinpick twin --ros2` against a ROS 2 user's node: rclpy (ROS 2's Python client, on
//! Fast DDS), from the Python registry, discovers the twin, receives its camera, joints,
//! clock and robot description, drives the arm with a joint trajectory and is refused one
//! past a joint limit. DDS stays on loopback, on a domain of this test's own. Skipped where
//! rclpy is not installed, unless TWINPICK_REQUIRE_RCLPY is set (CI sets it).

use crate::common;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Duration;
use twinpick::ros2::{Ros2Options, Ros2Server};
use twinpick_frame::Camera;
use twinpick_robot::controller_model::ControllerModel;
use twinpick_robot::ur::JOINT_NAMES;
use twinpick_ros2::action::TrajectoryActionClient;
use twinpick_ros2::msg::{FollowJointTrajectoryGoal, JointTolerance, JointTrajectory};
use twinpick_ros2::{GoalStatusEnum, Participant, ParticipantConfig, Sink};
use twinpick_sim::server::{ServerConfig, TwinServer, scene_for};
use twinpick_sim::world::{lock, share};
use twinpick_sim::{World, XtionSim};

/// Whether rclpy and the messages the tests use import.
pub fn rclpy_or_skip() -> bool {
    common::python_has(
        "import rclpy, sensor_msgs.msg, std_msgs.msg, trajectory_msgs.msg, rosgraph_msgs.msg",
        "TWINPICK_REQUIRE_RCLPY",
        ".ci/run installs them",
    )
}

/// A domain id of this test's own (ids 100 to 199, by process), so that test runs side by
/// side do not see each other.
pub fn test_domain(salt: u32) -> u16 {
    (100 + (std::process::id().wrapping_mul(7).wrapping_add(salt)) % 100) as u16
}

/// Loopback only, the test's own domain, and Fast DDS's sockets as large as docs/ros2.md
/// tells a user to make them for whole clouds.
pub fn ros2_env(command: &mut Command, domain: u16) -> &mut Command {
    let profile =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/ros2/fastdds_large_messages.xml");
    command
        .env("FASTDDS_DEFAULT_PROFILES_FILE", profile)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
}

#[test]
fn a_ros_2_node_sees_the_twin_and_drives_its_arm() {
    if !rclpy_or_skip() {
        return;
    }
    let (_twin, node, domain, world) = served_twin(11);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cell/ros2/live.py");
    let run = ros2_env(Command::new("python3").arg(script).arg("120"), domain)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stdout = String::from_utf8_lossy(&run.stdout);
    let log = node.log().join("\n");
    assert!(
        run.status.success(),
        "{stdout}\n{}\ntwin: {log}",
        String::from_utf8_lossy(&run.stderr)
    );
    let seen: serde_json::Value = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| panic!("no JSON from the node: {stdout}"));
    eprintln!("{seen}");
    assert_eq!(seen["all_topics"], true, "{seen}");
    assert_eq!(seen["info"]["width"], 640);
    assert_eq!(seen["info"]["height"], 480);
    assert_eq!(seen["info"]["frame_id"], "camera_color_optical_frame");
    assert_eq!(seen["color"]["bytes"], 640 * 480 * 3);
    assert_eq!(seen["depth"]["encoding"], "16UC1");
    assert_eq!(seen["cloud"]["width"], 640);
    assert_eq!(seen["cloud"]["height"], 480);
    assert_eq!(seen["cloud"]["bytes"], 640 * 480 * 16);
    assert_eq!(seen["description_has_tool0"], true);
    assert!(seen["clock"].as_f64() > Some(0.0), "{seen}");

    // The cloud and the depth image agree, and both agree with a frame of the twin's own
    // taken now (the belt and the objects are still; the sensor's noise is a few mm).
    let own = XtionSim::new(world.clone())
        .and_then(|mut c| {
            c.capture()
                .map_err(|e| twinpick_sim::Error::Physics(e.to_string()))
        })
        .unwrap_or_else(|e| panic!("{e}"));
    for (k, (u, v)) in [(320usize, 240usize), (200, 150), (450, 330)]
        .into_iter()
        .enumerate()
    {
        let mm = seen["depth"]["mm"][k].as_f64().unwrap_or(f64::NAN);
        let z = seen["cloud"]["z"][k].as_f64().unwrap_or(f64::NAN);
        let ours = own.depth.metres_at(v * 640 + u).map_or(f64::NAN, f64::from);
        assert!(
            (mm * 1e-3 - z).abs() < 1e-3,
            "pixel ({u}, {v}): {mm} mm against {z} m"
        );
        assert!(
            (z - ours).abs() < 0.02,
            "pixel ({u}, {v}): {z} m against the twin's {ours} m"
        );
    }

    assert_eq!(seen["arrived"], true, "{seen}\n{log}");
    let goal: Vec<f64> = serde_json::from_value(seen["goal"].clone()).unwrap_or_default();
    let q = lock(&world).joint_positions();
    for j in 0..6 {
        assert!(
            (q[j] - goal[j]).abs() < 1e-3,
            "joint {j}: {} against {}",
            q[j],
            goal[j]
        );
    }
    let after: Vec<f64> = serde_json::from_value(seen["after_refused"].clone()).unwrap_or_default();
    assert_eq!(after.len(), 6, "{seen}");
    for j in 0..6 {
        assert!(
            (after[j] - goal[j]).abs() < 1e-3,
            "the refused trajectory moved joint {j}"
        );
    }
    assert!(
        log.contains("refused (error code -1)") && log.contains("shoulder_lift_joint"),
        "{log}"
    );
    assert_eq!(seen["gripper_closed"], true, "{seen}\n{log}");
    assert!(log.contains("gripper: close"), "{log}");
}

/// The twin served with its ROS 2 node, on a domain of the test's own.
fn served_twin(salt: u32) -> (Arc<TwinServer>, Ros2Server, u16, twinpick_sim::SharedWorld) {
    let scenario = common::scenario("mixed_static");
    let scene = scene_for(scenario.trial_scene(scenario.seed, 0), ControllerModel::Cb3);
    let world = share(World::new(scene).unwrap_or_else(|e| panic!("{e}")));
    let twin = Arc::new(
        TwinServer::start(
            world.clone(),
            &ServerConfig {
                port_offset: None,
                speed: Some(1.0),
                ..ServerConfig::default()
            },
        )
        .unwrap_or_else(|e| panic!("{e}")),
    );
    let domain = test_domain(salt);
    let node = Ros2Server::start(
        twin.clone(),
        ControllerModel::Cb3,
        Ros2Options {
            participant: ParticipantConfig {
                domain_id: domain,
                ..ParticipantConfig::default()
            },
            envelope: scenario.cell.envelope,
            ..Ros2Options::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    (twin, node, domain, world)
}

fn goal_to(q: [f64; 6], seconds: f64) -> FollowJointTrajectoryGoal {
    FollowJointTrajectoryGoal {
        trajectory: JointTrajectory::through(&JOINT_NAMES, &[(seconds, &q)]),
        goal_tolerance: vec![JointTolerance {
            name: "shoulder_pan_joint".into(),
            position: 1e-3,
            ..JointTolerance::default()
        }],
        ..FollowJointTrajectoryGoal::default()
    }
}

/// The FollowJointTrajectory action from a client of this project's (ros2-client's action
/// client under it): no third-party client of this action installs from the registries here,
/// so rclpy cannot be the other side; what the client sees is the action's wire protocol all
/// the same (goal, result and cancel services, feedback and status topics over DDS).
#[test]
fn the_trajectory_action_runs_reports_refuses_and_cancels() {
    let (_twin, node, domain, world) = served_twin(23);
    let mut participant = Participant::new(
        &ParticipantConfig {
            domain_id: domain,
            node_name: "trajectory_client".into(),
            ..ParticipantConfig::default()
        },
        twinpick_ros2::Topics::new(&twinpick_ros2::TopicsConfig {
            camera: "client_camera".into(),
            ..twinpick_ros2::TopicsConfig::default()
        }),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let client = TrajectoryActionClient::new(
        &mut participant,
        "/scaled_joint_trajectory_controller/follow_joint_trajectory",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let wait = Duration::from_secs(60);
    assert!(
        client.wait_for_server(&participant, wait),
        "the action server was never discovered"
    );
    // Declared now, so that it is matched with the twin's subscriber long before it is used.
    let topic = twinpick_ros2::Topics::default().joint_trajectory;
    participant
        .declare::<JointTrajectory>(&topic)
        .unwrap_or_else(|e| panic!("{e}"));
    let arm = || lock(&world).joint_positions();
    let send = |goal| {
        let (id, answer) = client.send(goal, wait).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(answer, Some(true), "the goal was answered and accepted");
        id
    };
    let log = || node.log().join("\n");

    // A goal run to its end: feedback on the way, success within its tolerance.
    let start = arm();
    let mut goal = start;
    goal[0] += 0.2;
    let id = send(goal_to(goal, 2.0));
    let (status, result) = client
        .result(id, wait)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no result: {}", log()));
    assert_eq!(status, GoalStatusEnum::Succeeded, "{result:?} {}", log());
    assert_eq!(result.error_code, 0);
    let feedback = client.feedback(id);
    assert!(!feedback.is_empty(), "feedback while it ran");
    assert_eq!(feedback[0].joint_names[0], "shoulder_pan_joint");
    assert_eq!(feedback[0].desired.positions.len(), 6);
    assert!((arm()[0] - goal[0]).abs() < 1e-3, "{:?}", arm());

    // Past a joint limit: refused with its code and reason, the arm where it was.
    let here = arm();
    let mut beyond = here;
    beyond[1] = -7.0;
    let id = send(goal_to(beyond, 2.0));
    let (status, result) = client
        .result(id, wait)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no result: {}", log()));
    assert_eq!(status, GoalStatusEnum::Aborted);
    assert_eq!(result.error_code, -1, "INVALID_GOAL");
    assert!(
        result.error_string.contains("shoulder_lift_joint"),
        "{}",
        result.error_string
    );
    let mut unknown = goal_to(here, 1.0);
    unknown.trajectory.joint_names[2] = "knee_joint".into();
    let id = send(unknown);
    let (_, result) = client
        .result(id, wait)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no result: {}", log()));
    assert_eq!(
        result.error_code, -2,
        "INVALID_JOINTS: {}",
        result.error_string
    );
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        (0..6).all(|j| (arm()[j] - here[j]).abs() < 1e-3),
        "the refused goals moved nothing"
    );

    // A trajectory on the topic takes the arm over from a goal, which ends preempted.
    let mut away = here;
    away[0] += 0.4;
    let id = send(goal_to(away, 6.0));
    let t0 = lock(&world).time_s();
    while lock(&world).time_s() < t0 + 0.5 {
        std::thread::sleep(Duration::from_millis(20));
    }
    let back = JointTrajectory::through(&JOINT_NAMES, &[(1.5, &here)]);
    assert!(
        participant.wait_for_subscriber(&topic, wait),
        "the twin's trajectory topic was never discovered"
    );
    participant
        .write(&topic, twinpick_ros2::msg::Time::default(), back)
        .unwrap_or_else(|e| panic!("{e}"));
    let (status, result) = client
        .result(id, wait)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no result: {}", log()));
    assert_eq!(status, GoalStatusEnum::Aborted, "{}", log());
    assert!(
        result.error_string.contains("topic"),
        "{}",
        result.error_string
    );
    let t1 = lock(&world).time_s();
    while lock(&world).time_s() < t1 + 2.0 {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        (0..6).all(|j| (arm()[j] - here[j]).abs() < 1e-3),
        "the topic's trajectory brought the arm back: {:?}",
        arm()
    );

    // Canceled on the way: the arm stops short of the goal and stays there.
    let mut far = here;
    far[0] -= 0.6;
    let id = send(goal_to(far, 6.0));
    let t0 = lock(&world).time_s();
    while lock(&world).time_s() < t0 + 1.0 {
        std::thread::sleep(Duration::from_millis(20));
    }
    client.cancel(id).unwrap_or_else(|e| panic!("{e}"));
    let (status, _) = client
        .result(id, wait)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no result: {}", log()));
    assert_eq!(status, GoalStatusEnum::Canceled, "{}", log());
    let stopped = arm()[0];
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        stopped < here[0] - 0.01 && stopped > far[0] + 0.1,
        "stopped at {stopped} between {} and {}",
        here[0],
        far[0]
    );
    assert!((arm()[0] - stopped).abs() < 1e-3, "and stays");
}

/// `twinpick run --ros2`: the cell's run in the twin, published as it goes, seen by rclpy.
#[test]
fn a_run_publishes_its_topics_as_it_goes() {
    if !rclpy_or_skip() {
        return;
    }
    let domain = test_domain(37);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut listener = ros2_env(
        Command::new("python3")
            .arg(root.join("tests/cell/ros2/listen_run.py"))
            .arg("120")
            .stdout(Stdio::piped()),
        domain,
    )
    .spawn()
    .unwrap_or_else(|e| panic!("{e}"));
    // Subscribed before the run starts: the run's first messages are not missed.
    let mut ready = String::new();
    if let Some(out) = listener.stdout.as_mut() {
        use std::io::BufRead;
        let _ = std::io::BufReader::new(out).read_line(&mut ready);
    }
    assert_eq!(ready.trim(), "listening");
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let run = Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .arg("run")
        .arg(root.join("scenarios/static_two_bottles.toml"))
        .arg("--report")
        .arg(out.path())
        .args(["--ros2", "--ros2-domain", &domain.to_string()])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        run.status.success(),
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let heard = listener
        .wait_with_output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stdout = String::from_utf8_lossy(&heard.stdout);
    let seen: serde_json::Value = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| panic!("no JSON from the listener: {stdout}"));
    for topic in ["clock", "joints", "color"] {
        assert!(seen["counts"][topic].as_u64() >= Some(3), "{topic}: {seen}");
    }
    assert_eq!(seen["color_bytes"], 640 * 480 * 3);
    assert!(seen["clock"].as_f64() > Some(0.0), "{seen}");
}
