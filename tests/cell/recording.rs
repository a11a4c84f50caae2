//! A run streamed to a viewer that is already running (`--rerun-connect`), as a developer
//! watches one live: a rerun server saving what it receives gets the whole run.

use crate::rerun_check::rerun_cli;
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_run_streams_to_a_running_viewer() {
    let Some(mut server) = rerun_cli() else {
        return;
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let saved = out.path().join("streamed.rrd");
    let port = free_port();
    let mut child = server
        .args(["--port", &port.to_string(), "--save"])
        .arg(&saved)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let start = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the rerun server never listened"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let run = Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .current_dir(out.path())
        .arg("run")
        .arg(root.join("scenarios/empty_belt.toml"))
        .arg("--rerun-connect")
        .arg(format!("rerun+http://127.0.0.1:{port}/proxy"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    // `rerun` is a Python wrapper that starts the viewer and waits for it. A Ctrl-C (SIGINT)
    // reaches neither when the suite was started from a background job, which inherits SIGINT
    // ignored (the test then hung for good): the viewer itself is sent SIGTERM, and a viewer
    // that does not stop fails the test instead of hanging it.
    let _ = Command::new("pkill")
        .args(["-TERM", "-P", &child.id().to_string()])
        .status();
    let stopping = Instant::now();
    while child.try_wait().ok().flatten().is_none() {
        if stopping.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("the rerun server did not stop within 60 s of SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let Some(mut print) = rerun_cli() else {
        return;
    };
    let printed = print
        .args(["rrd", "print"])
        .arg(&saved)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let listing = String::from_utf8_lossy(&printed.stdout);
    for entity in [
        "/world/cell/00_belt",
        "/world/robot",
        "/world/camera/image/depth",
        "/world/camera/cloud/voxels",
        "/log",
    ] {
        assert!(
            listing.contains(entity),
            "{entity} did not arrive: {listing}"
        );
    }
}
