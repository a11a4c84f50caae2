//! `twinpick twin --ros2` against a ROS 2 user's node: rclpy (ROS 2's Python client, on
//! Fast DDS), from the Python registry, discovers the twin, receives its camera, joints,
//! clock and robot description, drives the arm with a joint trajectory and is refused one
//! past a joint limit. DDS stays on loopback, on a domain of this test's own. Skipped where
//! rclpy is not installed, unless TWINPICK_REQUIRE_RCLPY is set (CI sets it).

use crate::common;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use twinpick::ros2::{Ros2Options, Ros2Server};
use twinpick_frame::Camera;
use twinpick_robot::controller_model::ControllerModel;
use twinpick_ros2::ParticipantConfig;
use twinpick_sim::server::{ServerConfig, TwinServer, scene_for};
use twinpick_sim::world::{lock, share};
use twinpick_sim::{World, XtionSim};

/// Whether rclpy and the messages the tests use import; panics where CI requires them.
pub fn rclpy_or_skip() -> bool {
    let found = Command::new("python3")
        .args([
            "-c",
            "import rclpy, sensor_msgs.msg, std_msgs.msg, trajectory_msgs.msg, rosgraph_msgs.msg",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        found || std::env::var_os("TWINPICK_REQUIRE_RCLPY").is_none(),
        "TWINPICK_REQUIRE_RCLPY is set but rclpy does not import (.ci/run installs it)"
    );
    if !found {
        eprintln!("skipped: rclpy is not installed");
    }
    found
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
    let domain = test_domain(11);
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
}
