//! Recordings checked with rerun's own CLI, of the version they were written with, where it is
//! installed (CI installs it and sets TWINPICK_REQUIRE_RERUN, so that there it must be).

#![allow(dead_code)]

use std::path::Path;
use std::process::Command;

/// What a recording of a run holds (prefixes of entity paths).
pub const ENTITIES: [&str; 22] = [
    "/world/cell",
    "/world/robot",
    "/world/objects",
    "/world/camera_true",
    "/world/camera/image",
    "/world/camera/image/colour",
    "/world/camera/image/depth",
    "/world/camera/cloud/roi",
    "/world/camera/cloud/voxels",
    "/world/camera/cloud/plane_inliers",
    "/world/camera/cloud/clusters",
    "/world/detections",
    "/world/grasp",
    "/world/grasp/axes",
    "/world/grasp/point",
    "/world/tcp/planned",
    "/world/tcp/executed",
    "/gripper/opening",
    "/gripper/force_n",
    "/log",
    "/world/camera",
    "/world",
];

/// rerun's CLI, where it is installed.
pub fn rerun_cli() -> Option<Command> {
    let found = Command::new("rerun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        assert!(
            std::env::var_os("TWINPICK_REQUIRE_RERUN").is_none(),
            "TWINPICK_REQUIRE_RERUN is set but rerun is not installed (pip install rerun-sdk==0.36.3)"
        );
        eprintln!("rerun is not installed: the recording is not verified");
        return None;
    }
    let mut cmd = Command::new("rerun");
    cmd.env("RERUN_ANALYTICS", "0");
    Some(cmd)
}

pub fn check_recording(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > 100_000,
        "{} holds {} bytes",
        path.display(),
        bytes.len()
    );
    let Some(mut verify) = rerun_cli() else {
        return;
    };
    let verified = verify
        .args(["rrd", "verify"])
        .arg(path)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        verified.status.success(),
        "rerun rrd verify: {}{}",
        String::from_utf8_lossy(&verified.stdout),
        String::from_utf8_lossy(&verified.stderr)
    );
    let Some(mut print) = rerun_cli() else {
        return;
    };
    let printed = print
        .args(["rrd", "print", "--verbose"])
        .arg(path)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let listing = String::from_utf8_lossy(&printed.stdout);
    for entity in ENTITIES {
        assert!(
            listing.contains(entity),
            "{entity} is not in the recording; rerun rrd print gave {} bytes",
            listing.len()
        );
    }
}
