//! `twinpick run --mcap`: the run as a ROS 2 bag, read back by the MCAP project's own Python
//! readers (`mcap`, `mcap-ros2-support`, from the Python registry) with the schemas the bag
//! carries: every topic, its count, and the first colour and depth images byte for byte as
//! the cell's camera gave them. Skipped where they are not installed, unless
//! TWINPICK_REQUIRE_MCAP is set (CI sets it).

use crate::common;
use crate::rerun_check::rerun_cli;
use nalgebra::Isometry3;
use std::path::Path;
use std::process::Command;
use twinpick::cell::sight::Sight;
use twinpick::cell::{CellEvent, Observer};
use twinpick::ros2::BagRecorder;
use twinpick::run::{Backend, RunWatcher, Watchers, run_scenario_on};
use twinpick_frame::{DepthImage, RgbdFrame};
use twinpick_ros2::TopicsConfig;
use twinpick_ros2::camera::DepthEncoding;

fn mcap_or_skip() -> bool {
    common::python_has(
        "import mcap, mcap_ros2.decoder",
        "TWINPICK_REQUIRE_MCAP",
        "pip install mcap mcap-ros2-support",
    )
}

/// The frames the cell took, as it took them.
#[derive(Default)]
struct Frames(Vec<RgbdFrame>);

impl Observer for Frames {
    fn event(&mut self, _: &CellEvent) {}

    fn frame(&mut self, frame: &RgbdFrame, _: &Sight, _: &Isometry3<f64>) {
        self.0.push(frame.clone());
    }
}

impl RunWatcher for Frames {}

#[test]
fn a_run_as_a_bag_reads_back_with_the_frames_the_cell_took() {
    if !mcap_or_skip() {
        return;
    }
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let path = out.path().join("run.mcap");
    let mut scenario = common::scenario("mixed_static");
    scenario.trials = 1;
    let mut bag = BagRecorder::create(
        &path,
        TopicsConfig::default(),
        DepthEncoding::Millimetres,
        1.0 / 125.0,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut frames = Frames::default();
    let output = run_scenario_on(
        Backend::InProcess,
        &scenario,
        None,
        common::classifier(),
        &mut (),
        &mut Watchers(vec![&mut bag, &mut frames]),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let (_, written) = bag.close().unwrap_or_else(|e| panic!("{e}"));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cell/ros2/read_bag.py");
    let (color_file, depth_file) = (out.path().join("color.bin"), out.path().join("depth.bin"));
    let read = Command::new("python3")
        .arg(script)
        .arg(&path)
        .arg(&color_file)
        .arg(&depth_file)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stdout = String::from_utf8_lossy(&read.stdout);
    assert!(
        read.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&read.stderr)
    );
    let bag: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    eprintln!("{bag}");
    assert_eq!(bag["profile"], "ros2");
    let count = |topic: &str| bag["topics"][topic]["count"].as_u64().unwrap_or(0);
    let total: u64 = bag["topics"]
        .as_object()
        .map_or(0, |t| t.values().filter_map(|v| v["count"].as_u64()).sum());
    assert_eq!(total, written, "every message written reads back");
    let took = frames.0.len() as u64;
    assert!(took > 0);
    for topic in [
        "/camera/color/image_raw",
        "/camera/color/camera_info",
        "/camera/depth/image_raw",
        "/camera/depth/camera_info",
        "/camera/depth_registered/points",
    ] {
        assert_eq!(count(topic), took, "{topic}: one per frame the cell took");
        assert_eq!(bag["topics"][topic]["encoding"], "cdr");
    }
    // The state at 125 Hz over the trial's sim time.
    let expected = (output.report.trial_sim_s.iter().sum::<f64>() * 125.0).round() as u64;
    for topic in ["/clock", "/joint_states", "/tf", "/twin/ground_truth"] {
        assert!(
            count(topic).abs_diff(expected) <= 2,
            "{topic}: {} against {expected}",
            count(topic)
        );
    }
    assert_eq!(bag["clock_in_order"], true);
    assert_eq!(bag["topics"]["/tf"]["type"], "tf2_msgs/msg/TFMessage");
    assert_eq!(
        bag["topics"]["/camera/depth_registered/points"]["type"],
        "sensor_msgs/msg/PointCloud2"
    );
    assert!(count("/tf_static") >= 1 && count("/robot_description") >= 1);
    let statics = bag["static_frames"].to_string();
    for pair in [
        r#"["world","base_link"]"#,
        r#"["world","camera_color_optical_frame"]"#,
        r#"["world","camera_color_optical_frame_calibrated"]"#,
        r#"["flange","tool0"]"#,
    ] {
        assert!(statics.contains(pair), "{pair} in {statics}");
    }
    assert_eq!(bag["joint_names"][0], "shoulder_pan_joint");
    assert_eq!(
        bag["joint_names"].as_array().map(Vec::len),
        Some(9),
        "the arm's 6 and 3 fingers"
    );
    assert_eq!(bag["cloud"]["width"], 640);
    assert_eq!(bag["cloud"]["point_step"], 16);
    let first = &frames.0[0];
    let rgb: Vec<u8> = first
        .rgb
        .as_ref()
        .map(|i| i.pixels.iter().flatten().copied().collect())
        .unwrap_or_default();
    assert_eq!(
        std::fs::read(&color_file).unwrap_or_default(),
        rgb,
        "the first colour image, byte for byte"
    );
    let mm: Vec<u8> = match &first.depth {
        DepthImage::Millimetres(d) => d.iter().flat_map(|v| v.to_le_bytes()).collect(),
        DepthImage::Metres(d) => d
            .iter()
            .flat_map(|z| {
                (if z.is_finite() && *z > 0.0 {
                    (z * 1000.0).round() as u16
                } else {
                    0
                })
                .to_le_bytes()
            })
            .collect(),
    };
    assert_eq!(
        std::fs::read(&depth_file).unwrap_or_default(),
        mm,
        "the first depth image, in mm"
    );

    // rerun's own MCAP reader: every channel structurally sound.
    if let Some(mut rerun) = rerun_cli() {
        let check = rerun
            .args(["mcap", "check"])
            .arg(&path)
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        let table = String::from_utf8_lossy(&check.stdout);
        assert!(
            check.status.success(),
            "{table}{}",
            String::from_utf8_lossy(&check.stderr)
        );
        let sound = table
            .lines()
            .filter(|l| l.trim_start().starts_with("ok "))
            .count();
        assert_eq!(sound, 11, "every channel: {table}");
    }
}
