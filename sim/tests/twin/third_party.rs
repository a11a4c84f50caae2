//! A client the project did not write reads the twin as it reads a CB3: ur_rtde's RTDE
//! receive interface and dashboard client (`pip install ur-rtde`), through the library's own
//! handshake (its trailing comma, its version-dependent output list). Runs when the package
//! is installed; CI installs it and sets `TWINPICK_REQUIRE_UR_RTDE`, so there it must run.

use crate::support::world;
use std::process::Command;
use twinpick_sim::server::controller::Verdict;
use twinpick_sim::server::{ServerConfig, TwinServer};
use twinpick_sim::world::{lock, share};

fn ur_rtde_installed() -> bool {
    Command::new("python3")
        .args(["-c", "import rtde_receive, rtde_io, dashboard_client"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// ur_rtde takes no port for RTDE, so each twin here serves on the stock ones, each on a
/// loopback address of its own (Linux answers on all of 127.0.0.0/8): the tests run side by
/// side, and beside any other twin or robot driver on this machine, which holds 127.0.0.1's.
fn on_stock_ports(world: twinpick_sim::world::SharedWorld, config: ServerConfig) -> TwinServer {
    for host in 1..=254u8 {
        let listen = std::net::IpAddr::V4(std::net::Ipv4Addr::new(127, 0, 2, host));
        match TwinServer::start(
            world.clone(),
            &ServerConfig {
                listen,
                ..config.clone()
            },
        ) {
            Ok(server) => return server,
            Err(twinpick_sim::server::ServerError::Listen { source, .. })
                if source.kind() == std::io::ErrorKind::AddrInUse => {}
            Err(e) => panic!("the twin serves on the stock ports of {listen}: {e}"),
        }
    }
    panic!("every address of 127.0.2.0/24 has a twin on its stock ports");
}

/// An empty belt's twin on the stock ports, which the clients here take no other of.
fn stock_twin() -> TwinServer {
    on_stock_ports(share(world("")), ServerConfig::default())
}

/// Where the clients find `server`.
fn host(server: &TwinServer) -> String {
    server.listen.to_string()
}

/// False (after saying why) when ur_rtde is missing and nothing requires it.
fn ready() -> bool {
    if ur_rtde_installed() {
        return true;
    }
    assert!(
        std::env::var_os("TWINPICK_REQUIRE_UR_RTDE").is_none(),
        "TWINPICK_REQUIRE_UR_RTDE is set but python3 cannot import rtde_receive and rtde_io"
    );
    eprintln!("skipped: ur_rtde is not installed (pip install ur-rtde==1.6.5)");
    false
}

/// The numbers a script reported under `key`.
fn numbers(seen: &serde_json::Value, key: &str) -> Vec<f64> {
    serde_json::from_value(seen[key].clone()).unwrap_or_else(|_| panic!("{key}: {seen}"))
}

/// The largest difference between two lists of numbers, element by element.
fn worst(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Longer than any of the scripts takes on a loaded machine; a script past it is killed, so
/// that a client library that hangs fails the test instead of holding the suite.
const SCRIPT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(180);

/// Runs one of the scripts beside this file against the twin; its JSON.
fn script(name: &str, args: &[&str]) -> serde_json::Value {
    let path = format!("{}/tests/third_party/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut child = Command::new("python3")
        .arg(&path)
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("python3 runs");
    // Both pipes drained as the script writes, so that a chatty library cannot fill one and
    // block.
    let drain = |pipe: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut bytes);
            }
            bytes
        })
    };
    let stdout = drain(
        child
            .stdout
            .take()
            .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
    );
    let stderr = drain(
        child
            .stderr
            .take()
            .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
    );
    let started = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("waits") {
            break status;
        }
        if started.elapsed() > SCRIPT_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            let err = stderr.join().unwrap_or_default();
            panic!(
                "{name} ran past {SCRIPT_TIMEOUT:?} against the twin and was killed:\n{}",
                String::from_utf8_lossy(&err)
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let (out, err) = (
        stdout.join().unwrap_or_default(),
        stderr.join().unwrap_or_default(),
    );
    assert!(
        status.success(),
        "{name} failed against the twin:\n{}",
        String::from_utf8_lossy(&err)
    );
    serde_json::from_slice(&out).expect("the script prints JSON")
}

#[test]
fn ur_rtde_reads_the_twin_as_a_controller() {
    if !ready() {
        return;
    }
    // ur_rtde's receive interface takes no port: the twin must be on RTDE's own, 30004.
    reads_as_a_controller(&stock_twin(), "3.15.8", 0.008);
}

#[test]
fn ur_rtde_reads_an_e_series_twin_at_500_hz() {
    if !ready() {
        return;
    }
    // At 5.11 the library asks for 58 outputs, the e-Series' among them (ft_raw_wrench,
    // payload, payload_cog, payload_inertia), at 500 Hz.
    reads_as_a_controller(&stock_e_series_twin(), "5.11.0", 0.002);
}

/// ur_rtde's receive interface and dashboard client read `server` as a controller of
/// `version` whose packages come every `period_s` of its clock.
fn reads_as_a_controller(server: &TwinServer, version: &str, period_s: f64) {
    // The arm holds at home under physics and its joints wander by micro-radians from step to
    // step, so what ur_rtde read is compared with the snapshot of the step its package came
    // from, not with the world as it is when the script has finished.
    let sent = server.snapshots();
    let got = script(
        "ur_rtde_client.py",
        &[host(server).as_str(), &server.ports.dashboard.to_string()],
    );
    let q: Vec<f64> = serde_json::from_value(got["actual_q"].clone()).expect("six joints");
    let tcp: Vec<f64> = serde_json::from_value(got["actual_tcp_pose"].clone()).expect("pose");
    let at = got["timestamp"].as_f64().expect("the package's timestamp");
    let sent: Vec<_> = sent.try_iter().collect();
    // The values went through JSON text twice (Python's shortest repr, then serde_json's
    // parse), which may move a double by an ulp: far below any joint's step to step wander.
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(1.0);
    let Some(truth) = sent.iter().find(|s| same(s.time_s, at)) else {
        panic!(
            "ur_rtde read a package stamped {at} s; the twin sent none then ({} snapshots, {:?} to {:?} s)",
            sent.len(),
            sent.first().map(|s| s.time_s),
            sent.last().map(|s| s.time_s)
        );
    };
    assert_eq!(q.len(), 6);
    assert_eq!(tcp.len(), 6);
    for (read, sent, what) in [
        (&q, &truth.q, "actual_q"),
        (&tcp, &truth.tcp, "actual_TCP_pose"),
    ] {
        assert!(
            read.iter().zip(sent).all(|(a, b)| same(*a, *b)),
            "{what} at {at} s: ur_rtde read {read:?}, the twin sent {sent:?}"
        );
    }
    // And the snapshot is the world's state at that step: the arm is where it was sent to be.
    let now = lock(&server.world()).joint_positions();
    for (a, b) in truth.q.iter().zip(&now) {
        assert!((a - b).abs() < 1e-3, "the arm left home: {now:?}");
    }
    assert!(got["connected"].as_bool().unwrap_or(false));
    assert_eq!(got["robot_mode"], 7, "{got}");
    assert_eq!(got["safety_mode"], 1, "{got}");
    assert_eq!(got["protective_stopped"], false);
    let (t0, t1) = (
        got["timestamp_first"].as_f64().unwrap_or(0.0),
        got["timestamp"].as_f64().unwrap_or(0.0),
    );
    assert!(
        t1 > t0,
        "the controller's clock did not advance: {t0} then {t1}"
    );
    assert_eq!(got["dashboard_robotmode"], "Robotmode: RUNNING", "{got}");
    assert_eq!(got["dashboard_safetymode"], "Safetymode: NORMAL", "{got}");
    assert!(
        got["dashboard_version"]
            .as_str()
            .is_some_and(|v| v.contains(version)),
        "{got}"
    );
    let step = got["timestamp_step"].as_f64().unwrap_or(0.0);
    // The world steps at 240 Hz on a CB3's twin: a package on the first step at or after each
    // 8 ms tick, 1/240 s or 2/240 s apart.
    let shortest = if period_s > 0.005 {
        1.0 / 240.0
    } else {
        period_s
    };
    assert!(
        (step - shortest).abs() < 1e-6 || (step - period_s).abs() < 1e-6,
        "packages {step} s apart, at a {period_s} s period"
    );
}

#[test]
fn ur_rtde_sets_the_twins_outputs_slider_and_registers() {
    if !ready() {
        return;
    }
    let server = stock_twin();
    let fingers_before = lock(&server.world()).finger_positions();
    let seen = script("ur_rtde_io.py", &[host(&server).as_str()]);
    eprintln!("ur_rtde I/O against the twin: {seen}");
    let before = seen["before"].as_array().expect("18 outputs");
    assert!(before.iter().all(|b| b == false), "{seen}");
    for key in [
        "standard_3_on_s",
        "configurable_2_on_s",
        "tool_0_on_s",
        "standard_3_off_s",
        "slider_s",
        "analog_1_s",
    ] {
        assert!(
            seen[key].is_number(),
            "{key}: the receive interface never read the change back: {seen}"
        );
    }
    // Configurable 2 and tool 0 still on, standard 3 off again.
    assert_eq!(seen["bits"], (1u64 << 10) | (1 << 16), "{seen}");
    assert_eq!(seen["speed_scaling_combined"], 0.4, "{seen}");
    let second = seen["second_client"].as_str().unwrap_or_default();
    assert!(
        second != "accepted",
        "a second client got the inputs the first held: {seen}"
    );
    let s = server.snapshot();
    assert_eq!(s.registers.input.int[18], 42);
    assert_eq!(s.registers.input.double[20], 1.5);
    assert_eq!(s.speed_slider, 0.4);
    // Tool output 0 is the gripper's: the twin's fingers close on it.
    server.wait_steps(120);
    let world = server.world();
    let w = lock(&world);
    assert!(
        matches!(
            w.gripper_command(),
            twinpick_sim::world::GripperCommand::Close { .. }
        ),
        "the gripper did not take the tool output"
    );
    let moved = w
        .finger_positions()
        .iter()
        .zip(&fingers_before)
        .any(|(a, b)| (a - b).abs() > 0.05);
    assert!(
        moved,
        "the fingers did not close: {:?}",
        w.finger_positions()
    );
}

/// False (after saying why) when python-urx is missing and nothing requires it.
fn urx_ready() -> bool {
    let installed = Command::new("python3")
        .args(["-c", "import urx.urrtmon"])
        .output()
        .is_ok_and(|o| o.status.success());
    if installed {
        return true;
    }
    assert!(
        std::env::var_os("TWINPICK_REQUIRE_URX").is_none(),
        "TWINPICK_REQUIRE_URX is set but python3 cannot import urx"
    );
    eprintln!("skipped: python-urx is not installed (pip install urx==0.11.0)");
    false
}

#[test]
fn python_urx_reads_the_real_time_interface() {
    if !urx_ready() {
        return;
    }
    // urx's monitor takes no port either.
    let server = stock_twin();
    let sent = server.snapshots();
    let got = script("urx_realtime.py", &[host(&server).as_str()]);
    let sent: Vec<_> = sent.try_iter().collect();
    let at = got["controller_time"].as_f64().expect("a controller time");
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(1.0);
    let truth = sent
        .iter()
        .find(|s| same(s.time_s, at))
        .unwrap_or_else(|| panic!("urx read a packet stamped {at} s; the twin sent none then"));
    let read = |key: &str| -> Vec<f64> {
        serde_json::from_value(got[key].clone()).unwrap_or_else(|_| panic!("{key}: {got}"))
    };
    assert!(
        read("q_actual")
            .iter()
            .zip(&truth.q)
            .all(|(a, b)| same(*a, *b))
    );
    assert!(
        read("q_target")
            .iter()
            .zip(&truth.target_q)
            .all(|(a, b)| same(*a, *b))
    );
    // urx's `tcp` is the packet's target tool vector, which the twin sets to where it is.
    assert!(
        read("tcp")
            .iter()
            .zip(&truth.tcp)
            .all(|(a, b)| same(*a, *b))
    );
    assert_eq!(read("tcp_force"), vec![0.0; 6]);
    // A packet every 8 ms of controller time, none skipped, within the second urx buffered:
    // each the world's first step at or after its time, so one or two steps (1/240 s) apart,
    // 125 a second of controller time on average.
    let times = read("times");
    assert!(times.len() > 10, "{} packets in a second", times.len());
    let dt = lock(&server.world()).dt();
    for pair in times.windows(2) {
        let steps = (pair[1] - pair[0]) / dt;
        assert!(
            (steps - 1.0).abs() < 1e-6 || (steps - 2.0).abs() < 1e-6,
            "packets {} and {} s apart by {steps} steps",
            pair[0],
            pair[1]
        );
    }
    let span = times[times.len() - 1] - times[0];
    let mean = span / (times.len() - 1) as f64;
    assert!((mean - 0.008).abs() < 0.0002, "a packet every {mean} s");
    eprintln!(
        "python-urx read {} real-time packets in one wall second",
        times.len()
    );
}

/// A program kept on the twin: it sets output 6, turns the base half a radian slowly enough
/// to be paused on the way, then sets output 7.
const KEPT_PROGRAM: &str = "def pick():\n  set_standard_digital_out(6, True)\n  q = get_actual_joint_positions()\n  movej([q[0] + 0.5, q[1], q[2], q[3], q[4], q[5]], a=0.5, v=0.3)\n  set_standard_digital_out(7, True)\nend\n";

#[test]
fn ur_rtde_s_dashboard_loads_plays_pauses_and_resumes_a_program_kept_on_the_twin() {
    if !ready() {
        return;
    }
    let programs = std::env::temp_dir().join(format!("twinpick-programs-{}", std::process::id()));
    std::fs::create_dir_all(&programs).expect("a programs folder");
    std::fs::write(programs.join("pick.script"), KEPT_PROGRAM).expect("writes");
    let config = ServerConfig {
        programs: Some(programs.clone()),
        ..ServerConfig::default()
    };
    let server = on_stock_ports(share(world("")), config);
    let start = server.snapshot().q;
    let seen = script(
        "ur_rtde_dashboard.py",
        &[host(&server).as_str(), "pick.urp"],
    );
    let _ = std::fs::remove_dir_all(&programs);
    eprintln!("ur_rtde's dashboard client saw: {seen}");
    assert_eq!(seen["missing_loaded"], false, "{seen}");
    assert_eq!(
        seen["missing_reply"], "File not found: missing.urp",
        "{seen}"
    );
    assert_eq!(seen["loaded"], "Loaded program: pick.urp", "{seen}");
    assert_eq!(seen["state_loaded"], "STOPPED pick.urp", "{seen}");
    assert_eq!(seen["running_before_play"], false, "{seen}");
    assert_eq!(seen["started"], true, "{seen}");
    assert_eq!(seen["moving"], true, "{seen}");
    assert_eq!(seen["state_playing"], "PLAYING pick.urp", "{seen}");
    assert_eq!(seen["running_playing"], true, "{seen}");
    // Paused: the arm slows to a stop on its path, RTDE says PAUSED (4), the program waits.
    assert_eq!(seen["still_when_paused"], true, "{seen}");
    assert_eq!(seen["state_paused"], "PAUSED pick.urp", "{seen}");
    assert_eq!(seen["runtime_state_paused"], 4, "{seen}");
    let drift = seen["drift_while_paused"].as_f64().unwrap_or(1.0);
    assert!(drift < 1e-3, "the arm moved {drift} rad while paused");
    assert_eq!(seen["done_while_paused"], false, "{seen}");
    // Played again, it goes on along the same move to its end.
    assert_eq!(seen["finished"], true, "{seen}");
    assert_eq!(seen["state_finished"], "STOPPED pick.urp", "{seen}");
    assert_eq!(seen["runtime_state_finished"], 1, "{seen}");
    let turned = server.snapshot().q[0] - start[0];
    assert!((turned - 0.5).abs() < 2e-3, "the base turned {turned} rad");
    assert_eq!(seen["robot_model"], "UR10", "{seen}");
}

/// The controller's snapshots from now until the arm has been still (no joint over 1 mrad/s)
/// for half a second of controller time, or `limit_s` of it has passed.
fn until_still(
    server: &TwinServer,
    limit_s: f64,
) -> Vec<twinpick_sim::server::controller::Snapshot> {
    let snapshots = server.snapshots();
    let mut out: Vec<twinpick_sim::server::controller::Snapshot> = Vec::new();
    let mut still_since: Option<f64> = None;
    while let Ok(s) = snapshots.recv_timeout(std::time::Duration::from_secs(20)) {
        let still = s.qd.iter().all(|v| v.abs() < 1e-3);
        still_since = if still {
            still_since.or(Some(s.time_s))
        } else {
            None
        };
        let t0 = out.first().map_or(s.time_s, |f| f.time_s);
        out.push(s);
        if still_since.is_some_and(|t| s.time_s - t > 0.5) || s.time_s - t0 > limit_s {
            break;
        }
    }
    out
}

#[test]
fn a_ur_rtde_client_that_dies_mid_servoj_leaves_the_arm_at_rest() {
    if !ready() {
        return;
    }
    // Without a watchdog: ur_rtde's script servos on to the last target it was given, and the
    // arm comes to rest there.
    let server = stock_twin();
    let seen = script("ur_rtde_drop.py", &[host(&server).as_str(), "0", "60"]);
    let after = until_still(&server, 10.0);
    let last = numbers(&seen, "last_command");
    let rest = after.last().expect("snapshots").q;
    assert!(
        worst(&rest, &last) < 2e-3,
        "the arm came to rest at {rest:?}, the last command was {last:?}"
    );
    assert_eq!(
        server.snapshot().safety_mode.code(),
        1,
        "no protective stop"
    );
    drop(server);
    // With the library's watchdog at 2 Hz: its input goes quiet at the drop, and 0.5 s of
    // controller time later the twin stops the arm with a protective stop. (Half a second:
    // a client on a loaded machine may miss a period or two before it drops, and must not
    // trip it then.)
    let server = stock_twin();
    let seen = script("ur_rtde_drop.py", &[host(&server).as_str(), "2", "60"]);
    let dropped_at = seen["dropped_at"].as_f64().expect("a time");
    let after = until_still(&server, 10.0);
    let stopped = after
        .iter()
        .find(|s| s.safety_mode.code() == 3)
        .unwrap_or_else(|| panic!("no protective stop: {:?}", server.log()));
    // `dropped_at` is the controller time of the last package the client read after its last
    // command, which the client's receive thread may have got in the period of the command's
    // arrival or one or two later (8 ms each at 125 Hz): the stop comes 0.5 s after the
    // arrival, on the controller's tick (once seen 0.4999999999999999 s after the drop).
    let late = stopped.time_s - dropped_at;
    let period_s = 1.0 / 125.0;
    assert!(
        (0.5 - 2.0 * period_s - 1e-9..0.75).contains(&late),
        "the watchdog stopped the arm {late} s after the drop"
    );
    let log = server.log().join("\n");
    assert!(
        log.contains("RTDE watchdog: no update of input_int_register_0"),
        "{log}"
    );
    eprintln!(
        "a dropped ur_rtde client: protective stop {late:.3} s of controller time after its last command"
    );
}

#[test]
fn one_client_reads_while_another_drives() {
    if !ready() {
        return;
    }
    let server = stock_twin();
    let host = host(&server);
    let start = server.snapshot().q[0];
    let (read, drove) = std::thread::scope(|s| {
        let reader = s.spawn(|| script("ur_rtde_reader.py", &[&host, "0.29"]));
        // The driver: 125 servoJ commands turn the base 0.3 rad, then it leaves.
        std::thread::sleep(std::time::Duration::from_millis(500));
        let driver = s.spawn(|| script("ur_rtde_drop.py", &[&host, "0", "125"]));
        (
            reader.join().expect("the reader ran"),
            driver.join().expect("the driver ran"),
        )
    });
    let times = numbers(&read, "times");
    let base = numbers(&read, "base");
    assert!(times.len() > 100, "the reader saw {} packages", times.len());
    assert!(times.windows(2).all(|w| w[1] > w[0]), "time went back");
    let turned = base.iter().fold(f64::NEG_INFINITY, |m, &b| m.max(b)) - start;
    let target = numbers(&drove, "last_command")[0] - start;
    assert!(
        (turned - target).abs() < 5e-3,
        "the reader saw the base turn {turned} rad, the driver turned it {target}"
    );
}

/// An e-Series twin (5.11, a UR10e, 500 Hz) on the stock ports.
fn stock_e_series_twin() -> TwinServer {
    use twinpick_robot::controller_model::ControllerModel;
    let scene =
        twinpick_sim::server::scene_for(crate::support::scene(""), ControllerModel::ESeries);
    let world = twinpick_sim::World::new(scene).expect("the UR10e's world");
    let config = ServerConfig {
        controller: ControllerModel::ESeries,
        ..ServerConfig::default()
    };
    on_stock_ports(share(world), config)
}

#[test]
fn ur_rtde_s_control_interface_moves_an_e_series_twin() {
    if !ready() {
        return;
    }
    let server = stock_e_series_twin();
    // The library sees 5.11: it asks for the serial number, runs RTDE at 500 Hz and sends the
    // script with its 5.x lines, which the twin's interpreter runs.
    let seen = script("ur_rtde_control.py", &[host(&server).as_str(), "0.002"]);
    let control = check_control_session(&server, &seen, 500);
    assert!(
        control.text.contains("tool_contact("),
        "the library sent its CB3 script to a 5.11 controller"
    );
}

#[test]
fn ur_rtde_s_control_interface_moves_the_twin() {
    if !ready() {
        return;
    }
    let server = stock_twin();
    let seen = script("ur_rtde_control.py", &[host(&server).as_str()]);
    let control = check_control_session(&server, &seen, 125);
    assert!(
        !control.text.contains("tool_contact("),
        "the library sent 5.x lines to a CB3"
    );
}

/// What ur_rtde_control.py saw of the twin, checked: every command did what it says, within
/// the tolerances of a controller running at `hz`; the library's control script, as the twin
/// received it.
fn check_control_session(
    server: &TwinServer,
    seen: &serde_json::Value,
    hz: u32,
) -> twinpick_sim::server::controller::ReceivedScript {
    let received = server.received_scripts();
    let control = received
        .iter()
        .find(|r| r.first_line.starts_with("def rtde_control("))
        .unwrap_or_else(|| panic!("ur_rtde sent no control script: {seen}; {received:?}"))
        .clone();
    eprintln!(
        "ur_rtde's control script at {hz} Hz: {} lines, {:?}; what the library saw: {seen}",
        control.text.lines().count(),
        control.verdict
    );
    // The library's own script, as it sends it, runs in the twin's interpreter.
    assert_eq!(control.verdict, Verdict::Running);
    assert_eq!(seen["connected"], true, "{seen}");
    assert_eq!(seen["program_running"], true, "{seen}");
    let six = |key: &str| numbers(seen, key);
    assert_eq!(seen["movej_ok"], true, "{seen}");
    let joint_error = worst(&six("after_movej"), &six("movej_target"));
    assert!(joint_error < 1e-3, "moveJ ended {joint_error} rad off");
    assert_eq!(seen["movel_ok"], true, "{seen}");
    let (got, want) = (six("after_movel"), six("movel_target"));
    let tcp_error = worst(&got[..3], &want[..3]);
    assert!(tcp_error < 1e-3, "moveL ended {tcp_error} m off");
    // The inverse kinematics of where moveL went is where the arm is, and the forward
    // kinematics where it is is the TCP RTDE reports.
    assert!(worst(&six("ik"), &six("q_after_movel")) < 2e-3, "{seen}");
    assert!(worst(&six("fk")[..3], &got[..3]) < 1e-3, "{seen}");
    assert_eq!(seen["moving_before_stop"], true, "{seen}");
    assert_eq!(seen["still_after_stop"], true, "{seen}");
    let moved = seen["speedj_moved"].as_f64().unwrap_or(0.0);
    let over = seen["speedj_controller_s"].as_f64().unwrap_or(0.0);
    // The commands' speed over the controller time they were streamed for, less the ramps
    // at either end (the twin may run behind the wall clock on a loaded machine).
    assert!(
        moved > 0.5 * 0.2 * over && moved < 0.2 * over + 0.02,
        "speedJ at 0.2 rad/s over {over} s of controller time moved joint 1 by {moved} rad"
    );
    let rose = seen["speedl_rose"].as_f64().unwrap_or(0.0);
    let over = seen["speedl_controller_s"].as_f64().unwrap_or(0.0);
    assert!(
        rose > 0.5 * 0.05 * over && rose < 0.05 * over + 0.005,
        "speedL at 5 cm/s up over {over} s of controller time raised the TCP {rose} m"
    );
    let sideways = seen["speedl_sideways"].as_f64().unwrap_or(1.0);
    assert!(
        sideways < 1e-3,
        "speedL up moved the TCP {sideways} m sideways"
    );
    // The sweep's peak speed is 0.31 rad/s: a lag of a few periods is a few mrad.
    let lag = seen["servoj_worst_lag"].as_f64().unwrap_or(1.0);
    assert!(lag < 0.04, "servoJ lagged {lag} rad behind its commands");
    // ur_rtde's servoStop(2.0) is its script's stopl(2.0): the tool brakes at 2 m/s², which
    // with the TCP under a metre from joint 1's axis slows joint 1 at more than 2 rad/s², so
    // the arm comes to rest within v²/4 of the way between where it was read at the stop and
    // the last command (which it may still have been on its way to), v being the speed read
    // at the stop. The sweep ends at rest: v is small unless a late command made the arm jump.
    assert_eq!(seen["servoj_still_after_stop"], true, "{seen}");
    let offset = |key: &str| seen[key].as_f64().unwrap_or(f64::NAN);
    let (read, last) = (
        offset("servoj_offset_at_stop"),
        offset("servoj_last_command_offset"),
    );
    let end = offset("servoj_end_offset");
    let past = (end - read.max(last)).max(read.min(last) - end).max(0.0);
    let speed = offset("servoj_speed_at_stop");
    assert!(
        past < speed * speed / 4.0 + 5e-3,
        "servoJ's stop ended {past} rad past the way from {read} to {last} rad (off the \
         sweep's start), braking from {speed} rad/s"
    );
    // The blended path ends on its last waypoint, cuts its corner inside the 2 cm radius and
    // keeps moving through it.
    assert_eq!(seen["path_ok"], true, "{seen}");
    assert_eq!(seen["path_done"], true, "{seen}");
    let path_error = worst(&six("path_end")[..3], &six("path_target")[..3]);
    assert!(path_error < 1e-3, "the path ended {path_error} m off");
    let closest = seen["path_closest_to_corner"].as_f64().unwrap_or(0.0);
    assert!(
        (0.003..0.02).contains(&closest),
        "the path passed {closest} m from its blended corner"
    );
    let slowest = seen["path_slowest_near_corner"].as_f64().unwrap_or(0.0);
    assert!(
        slowest > 0.05,
        "the tool slowed to {slowest} m/s at the corner"
    );
    assert_eq!(seen["servoc_ok"], true, "{seen}");
    assert_eq!(seen["servoc_arrived"], true, "servoC never arrived: {seen}");
    assert_eq!(seen["program_running_before_stop"], true, "{seen}");
    assert_eq!(seen["program_running_after_stop"], false, "{seen}");
    // After a disconnect the library reconnects, its script runs again and moves the arm.
    assert_eq!(seen["reconnected"], true, "{seen}");
    assert_eq!(seen["running_after_reconnect"], true, "{seen}");
    assert_eq!(seen["movej_after_reconnect_ok"], true, "{seen}");
    let back = worst(&six("after_reconnect_movej"), &six("start"));
    assert!(back < 1e-3, "moveJ after reconnecting ended {back} rad off");
    control
}

#[test]
fn a_third_party_script_picks_an_object_off_the_twins_belt() {
    if !ready() {
        return;
    }
    let shared = share(crate::support::world(&crate::support::object(
        "soda_can",
        "soda_can_1",
        [0.7, 0.0],
        30.0,
    )));
    lock(&shared).run_for(0.5);
    let config = twinpick_sim::scripted::ScriptedPickConfig::default();
    let (plan, z_before) = {
        let w = lock(&shared);
        let plan = twinpick_sim::scripted::grasp_plan(&w, 0, &config, &w.tcp_pose())
            .expect("the can is there");
        (plan, w.object_pose(0).map_or(0.0, |p| p.translation.z))
    };
    // Three times real time: the library's own timeouts are long enough, and the moves are
    // slow ones.
    let config_3x = ServerConfig {
        speed: Some(3.0),
        ..ServerConfig::default()
    };
    let server = on_stock_ports(shared, config_3x);
    let pose =
        |p: &nalgebra::Isometry3<f64>| twinpick_robot::ur_client::arm::pose_vector(p).to_vec();
    let request = serde_json::json!({
        "high": pose(&plan.high),
        "above": pose(&plan.above),
        "grasp": pose(&plan.grasp),
        "force_fraction": config.grip_force_n / twinpick_robot::ur_client::GripperIo::default().max_force_n,
    });
    let seen = script(
        "ur_rtde_pick.py",
        &[host(&server).as_str(), &request.to_string()],
    );
    for step in ["high", "above", "down", "up"] {
        assert_eq!(seen[step], true, "moveL to {step} failed: {seen}");
    }
    assert_eq!(
        seen["holding"], true,
        "the gripper never reported a hold: {seen}"
    );
    server.wait_steps(120);
    let world = server.world();
    let w = lock(&world);
    let z = w.object_pose(0).map_or(0.0, |p| p.translation.z);
    assert_eq!(
        w.object_state(0),
        Some(twinpick_sim::ObjectState::Held),
        "the can is not in the fingers (z {z_before:.3} -> {z:.3} m)"
    );
    assert!(z - z_before > 0.1, "the can rose {:.3} m", z - z_before);
}

#[test]
fn python_urx_reads_the_secondary_interface_and_moves_the_twin() {
    if !urx_ready() {
        return;
    }
    let server = stock_twin();
    let home = lock(&server.world()).joint_positions();
    let seen = script("urx_secondary.py", &[host(&server).as_str()]);
    eprintln!("python-urx against the twin: {seen}");
    let six = |key: &str| numbers(&seen, key);
    // Read at rest: the joints where the twin holds them, the TCP as RTDE reports it.
    assert!(worst(&six("getj"), &home) < 1e-4, "{seen}");
    assert_eq!(
        seen["mode_size"], 47,
        "a 3.15 robot-mode sub-package: {seen}"
    );
    assert_eq!(seen["robot_mode"], 7, "{seen}");
    assert_eq!(seen["powered"], true, "{seen}");
    assert_eq!(seen["program_running_before"], false, "{seen}");
    assert_eq!(seen["program_running_during_move"], true, "{seen}");
    assert!(seen["movej_s"].is_number(), "movej never arrived: {seen}");
    assert!(
        worst(&six("after_movej"), &six("movej_target")) < 1e-3,
        "{seen}"
    );
    assert!(seen["movel_s"].is_number(), "movel never arrived: {seen}");
    assert!(
        worst(&six("after_movel")[..3], &six("movel_target")[..3]) < 1e-3,
        "{seen}"
    );
    // set_digital_out's programs ran: output 2 on, 5 set and cleared.
    let give_up = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while server.snapshot().digital_outputs & 0b100100 != 0b100 {
        assert!(
            std::time::Instant::now() < give_up,
            "outputs {:#b} after urx set 2 and cleared 5",
            server.snapshot().digital_outputs
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // urx's own reading of a 3.5+ robot mode: its wait=True gives up on a CB3 3.15.
    assert_eq!(seen["movej_wait"], "Robot stopped", "{seen}");
}

#[test]
fn ur_rtde_reads_the_safety_modes_a_person_in_the_cell_puts_the_twin_in() {
    if !ready() {
        return;
    }
    // Late enough that the client is reading before the person comes, on a loaded machine.
    let scene =
        "[[fault]]\nkind = \"person_enters\"\nat_s = 6.0\nclosest_m = 1.0\nduration_s = 1.0\n";
    let server = on_stock_ports(share(world(scene)), ServerConfig::default());
    let seen = script("ur_rtde_safety.py", &[&host(&server)]);
    // In through the warning field to the protective one, and back out: RTDE's NORMAL,
    // REDUCED, SAFEGUARD_STOP, REDUCED, NORMAL.
    assert_eq!(numbers(&seen, "modes"), [1.0, 2.0, 5.0, 2.0, 1.0], "{seen}");
    let names: Vec<String> = serde_json::from_value(seen["names"].clone()).expect("names");
    assert!(
        names.iter().any(|n| n.contains("SAFEGUARD_STOP")),
        "the dashboard said {names:?}"
    );
    // Held on its path: RTDE's speed scaling falls to nothing.
    let least = seen["least_stopped_scaling"].as_f64().expect("a scaling");
    assert!(least < 0.01, "speed scaling {least} in a safeguard stop");
}

#[test]
fn ur_rtde_reads_the_bins_fill_level_sensor_on_its_digital_input() {
    if !ready() {
        return;
    }
    let scene =
        "[bin]\nfull_input = 3\n[[fault]]\nkind = \"bin_full\"\nat_s = 6.0\nduration_s = 1.0\n";
    let server = on_stock_ports(share(world(scene)), ServerConfig::default());
    let seen = script("ur_rtde_inputs.py", &[&host(&server), "3"]);
    // Low, high while the bin is full, low once it is emptied.
    assert_eq!(numbers(&seen, "levels"), [0.0, 1.0, 0.0], "{seen}");
}
