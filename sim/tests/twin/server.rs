//! The twin served as a UR controller, driven by the robot crate's UR client over loopback:
//! moves arrive, the envelope and the robot's modes are enforced before anything is sent,
//! and the faults a real cell meets (a protective stop, a cut connection, garbage on any port)
//! are reported as such while the server keeps serving.

use crate::support::world;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use twinpick_frame::Camera;
use twinpick_robot::secondary::{Message, split_message};
use twinpick_robot::ur::{UrParameters, forward};
use twinpick_robot::ur_client::{UrConfig, UrRobot};
use twinpick_robot::{Arm, ArmError, Gripper, GripperState, MoveSpeed, PathMove, PathTarget};
use twinpick_sim::server::camera::TwinCamera;
use twinpick_sim::server::controller::PLAYING;
use twinpick_sim::server::{ServerConfig, TwinServer};
use twinpick_sim::world::{lock, share};

fn serve(powered_on: bool) -> TwinServer {
    let config = ServerConfig {
        port_offset: None,
        speed: Some(4.0),
        powered_on,
        ..ServerConfig::default()
    };
    TwinServer::start(share(world("")), &config).expect("the twin serves")
}

fn client_config(server: &TwinServer) -> UrConfig {
    UrConfig {
        secondary_port: server.ports.secondary,
        rtde_port: server.ports.rtde,
        dashboard_port: server.ports.dashboard,
        reconnect_interval_s: 0.1,
        ..UrConfig::default()
    }
}

fn connect(server: &TwinServer) -> UrRobot {
    UrRobot::connect(client_config(server)).expect("the client connects")
}

fn fast() -> MoveSpeed {
    MoveSpeed {
        scale: 0.4,
        ..MoveSpeed::default()
    }
}

fn joints_of(server: &TwinServer) -> [f64; 6] {
    lock(&server.world()).joint_positions()
}

fn near(a: &[f64; 6], b: &[f64; 6], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < tol)
}

#[test]
fn the_client_moves_the_twin_and_reads_back_where_it_went() {
    let server = serve(true);
    // The arm holds under physics and wanders by micro-radians between steps: what the client
    // read is held to the snapshot of the step its RTDE package came from.
    let sent = server.snapshots();
    server.wait_steps(1);
    let robot = connect(&server);
    let mut arm = robot.arm();
    let state = robot.link.state().expect("state");
    let snapshot = sent
        .try_iter()
        .find(|s| s.time_s == state.timestamp_s)
        .expect("the client's package is one the twin sent");
    assert_eq!(state.q, snapshot.q);
    assert_eq!(state.tcp, snapshot.tcp);
    let start = state.q;
    let mut goal = start;
    goal[0] += 0.3;
    goal[2] -= 0.2;
    arm.move_joints(goal, fast(), 10.0).expect("moves");
    assert!(
        near(&joints_of(&server), &goal, 2e-3),
        "{:?}",
        joints_of(&server)
    );
    let mut down = arm.tcp_pose().expect("tcp");
    down.translation.vector.z -= 0.05;
    arm.move_linear(down, fast(), 10.0).expect("moves down");
    let at = lock(&server.world()).tcp_pose();
    let off = (at.translation.vector - down.translation.vector).norm();
    assert!(off < 2e-3, "TCP {off} m off");
    let mut gripper = robot.gripper();
    assert_eq!(
        gripper.close(40.0, 5.0).expect("closes"),
        GripperState::Closed
    );
    assert_eq!(gripper.state().expect("state"), GripperState::Closed);
    assert_eq!(gripper.open(5.0).expect("opens"), GripperState::Open);
    assert!(
        gripper.close(1e4, 5.0).is_err(),
        "more than the gripper's force"
    );
}

#[test]
fn what_the_envelope_or_the_robot_s_mode_refuses_is_never_sent() {
    let server = serve(false);
    let robot = connect(&server);
    let mut arm = robot.arm();
    let start = arm.joint_positions().expect("state");
    let mut goal = start;
    goal[1] += 0.2;
    match arm.move_joints(goal, fast(), 5.0) {
        Err(ArmError::NotReady(why)) => assert!(why.contains("POWER_OFF"), "{why}"),
        other => panic!("a powered-off arm moved: {other:?}"),
    }
    arm.bring_up(5.0)
        .expect("powers on and releases the brakes");
    let mut below = arm.tcp_pose().expect("tcp");
    below.translation.vector.z = -0.5;
    match arm.move_linear(below, fast(), 5.0) {
        Err(ArmError::LimitViolation(why)) => assert!(why.contains("TCP"), "{why}"),
        other => panic!("a move under the floor was not refused: {other:?}"),
    }
    assert!(near(&joints_of(&server), &start, 1e-4), "the arm moved");
    arm.move_joints(goal, fast(), 10.0)
        .expect("moves once running");
}

/// Runs `make_move` while `fault` strikes the server once the arm has started moving: timed by
/// the arm's motion, not by a count of steps, which a loaded machine can spend before the
/// client's program even arrives.
fn mid_move<T>(
    server: &TwinServer,
    fault: impl FnOnce(&TwinServer) + Send,
    make_move: impl FnOnce() -> T,
) -> T {
    let done = AtomicBool::new(false);
    let from = server.controller_time_s();
    std::thread::scope(|s| {
        s.spawn(|| {
            if server.wait_for_motion_after(from, &done) {
                fault(server);
            }
        });
        let result = make_move();
        done.store(true, Ordering::Relaxed);
        result
    })
}

#[test]
fn a_protective_stop_mid_move_is_reported_then_unlocked() {
    let server = serve(true);
    let robot = connect(&server);
    let mut arm = robot.arm();
    let start = arm.joint_positions().expect("state");
    let mut goal = start;
    goal[0] += 1.0;
    let moved = mid_move(
        &server,
        |server| server.trip_protective_stop("light curtain"),
        || arm.move_joints(goal, fast(), 20.0),
    );
    match moved {
        Err(ArmError::ProtectiveStop(_)) => {}
        other => panic!("expected a protective stop, got {other:?}"),
    }
    assert!(!near(&joints_of(&server), &goal, 1e-2), "the arm went on");
    assert!(
        arm.move_joints(goal, fast(), 20.0).is_err(),
        "moved while stopped"
    );
    arm.unlock_protective_stop().expect("unlocks");
    arm.move_joints(goal, fast(), 20.0)
        .expect("moves after the unlock");
    assert!(near(&joints_of(&server), &goal, 2e-3));
}

#[test]
fn a_cut_connection_leaves_the_move_to_the_controller_and_the_client_connects_again() {
    let server = serve(true);
    let robot = connect(&server);
    let mut arm = robot.arm();
    let start = arm.joint_positions().expect("state");
    let mut goal = start;
    goal[0] += 1.2;
    let moved = mid_move(&server, TwinServer::disconnect_all, || {
        arm.move_joints(goal, fast(), 20.0)
    });
    match moved {
        Err(ArmError::ConnectionLost(_)) => {}
        other => panic!("expected a lost connection, got {other:?}"),
    }
    // A controller runs the program it was given whoever is still connected: the move goes
    // on to its end without the client.
    let give_up = std::time::Instant::now() + PATIENCE;
    while !near(&joints_of(&server), &goal, 2e-3) {
        assert!(
            std::time::Instant::now() < give_up,
            "the move stopped with its connection: {:?}",
            joints_of(&server)
        );
        server.wait_steps(24);
    }
    let log = server.log().join("\n");
    assert!(log.contains("the program it sent runs on"), "{log}");
    arm.move_joints(start, fast(), 20.0)
        .expect("connects again and moves");
    assert!(near(&joints_of(&server), &start, 2e-3));
}

/// How long a raw connection waits for what the test expects before calling it missing: long
/// enough for a loaded machine, and only ever waited out when the twin is wrong.
const PATIENCE: Duration = Duration::from_secs(20);

fn raw(server: &TwinServer, port: u16) -> TcpStream {
    let s = TcpStream::connect(SocketAddr::new(server.listen, port)).expect("connects");
    s.set_read_timeout(Some(PATIENCE)).expect("timeout");
    s
}

/// Reads one reply line (or what came before the peer closed or went quiet).
fn read_line(s: &mut TcpStream) -> String {
    let mut out = Vec::new();
    let mut byte = [0u8; 1];
    while !out.ends_with(b"\n") {
        match s.read(&mut byte) {
            Ok(0) | Err(_) => break,
            Ok(_) => out.push(byte[0]),
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Reads until the peer closes or `wanted` bytes have come.
fn read_some(s: &mut TcpStream, wanted: usize) -> Vec<u8> {
    let mut out = Vec::new();
    let mut chunk = [0u8; 4096];
    while out.len() < wanted {
        match s.read(&mut chunk) {
            Ok(0) | Err(_) => break,
            Ok(n) => out.extend_from_slice(&chunk[..n]),
        }
    }
    out
}

fn closed(s: &mut TcpStream) -> bool {
    let mut chunk = [0u8; 64];
    loop {
        match s.read(&mut chunk) {
            Ok(0) => return true,
            Ok(_) => continue,
            Err(e) => return e.kind() != std::io::ErrorKind::WouldBlock,
        }
    }
}

/// The robot messages the secondary port sends, until `enough` says they are all there (or
/// the port goes quiet for [`PATIENCE`]).
fn messages_until(s: &mut TcpStream, enough: impl Fn(&[Message]) -> bool) -> Vec<Message> {
    let mut bytes = Vec::new();
    let mut chunk = [0u8; 4096];
    let mut out = Vec::new();
    let mut at = 0;
    while !enough(&out) {
        match s.read(&mut chunk) {
            Ok(0) | Err(_) => break,
            Ok(n) => bytes.extend_from_slice(&chunk[..n]),
        }
        while let Ok(Some((m, used))) = split_message(&bytes[at..]) {
            out.push(m);
            at += used;
        }
    }
    out
}

fn runtime_errors(got: &[Message]) -> Vec<(i32, String)> {
    got.iter()
        .filter_map(|m| match m {
            Message::RuntimeException { line, text, .. } => Some((*line, text.clone())),
            _ => None,
        })
        .collect()
}

#[test]
fn garbage_on_any_port_ends_that_connection_only() {
    let server = serve(true);
    let robot = connect(&server);
    let mut arm = robot.arm();

    // RTDE: a length under the header's, one over any packet's, and a packet cut short.
    for bytes in [
        &[0u8, 1, b'V'][..],
        &[0xff, 0xff, b'V'],
        &[0, 9, b'V', 0, 2],
    ] {
        let mut s = raw(&server, server.ports.rtde);
        s.write_all(bytes).expect("writes");
        if bytes.len() == 5 {
            s.shutdown(std::net::Shutdown::Write).expect("half-closes");
        }
        assert!(closed(&mut s), "RTDE kept a connection that sent {bytes:?}");
    }

    // Secondary: a script calling what nobody defined, a move outside the joint limits, and
    // bytes that are not text.
    let mut s = raw(&server, server.ports.secondary);
    s.write_all(b"def p():\n  fly_to([0,0,0,0,0,0])\nend\nmovej([9,0,0,0,0,0])\n")
        .expect("writes");
    let both = |errors: &[(i32, String)]| {
        errors.iter().any(|(l, t)| *l == 2 && t.contains("fly_to"))
            && errors.iter().any(|(_, t)| t.contains("joint 1"))
    };
    let got = messages_until(&mut s, |got| both(&runtime_errors(got)));
    assert!(
        matches!(got.first(), Some(Message::Version { .. })),
        "{got:?}"
    );
    let errors = runtime_errors(&got);
    assert!(
        errors.iter().any(|(l, t)| *l == 2 && t.contains("fly_to")),
        "{errors:?}"
    );
    assert!(
        errors.iter().any(|(_, t)| t.contains("joint 1")),
        "{errors:?}"
    );
    let mut s = raw(&server, server.ports.secondary);
    s.write_all(&[0xff, 0xfe, b'\n']).expect("writes");
    assert!(
        closed(&mut s),
        "the secondary port kept a connection sending non-text"
    );

    // Dashboard: an unknown line is answered; a line longer than any command ends it.
    let mut s = raw(&server, server.ports.dashboard);
    let greeting = read_line(&mut s);
    assert!(greeting.contains("Dashboard"), "{greeting}");
    s.write_all(b"fly away\n").expect("writes");
    let reply = read_line(&mut s);
    assert!(
        reply.contains("could not understand: 'fly away'"),
        "{reply}"
    );
    s.write_all(&[b'x'; 5000]).expect("writes");
    assert!(
        closed(&mut s),
        "the dashboard kept a connection sending one endless line"
    );

    // Camera: an unknown request gets an error package.
    let mut s = raw(&server, server.ports.camera);
    s.write_all(b"photograph\n").expect("writes");
    let reply = read_some(&mut s, 12);
    assert_eq!(&reply[..4], b"TPE1");

    // And the first client still drives the twin, and the camera still serves.
    let mut goal = arm.joint_positions().expect("state");
    goal[5] += 0.4;
    arm.move_joints(goal, fast(), 10.0)
        .expect("the first client still moves the arm");
    let mut camera = TwinCamera::connect(server.addr(server.ports.camera), Duration::from_secs(10))
        .expect("camera connects");
    let frame = camera.capture().expect("a frame");
    assert_eq!(frame.intrinsics.width, 640);
    assert!(frame.rgb.is_some());
}

/// A dashboard connection past its greeting: each line asked, its reply.
fn dashboard(server: &TwinServer) -> impl FnMut(&str) -> String {
    let mut s = raw(server, server.ports.dashboard);
    assert!(read_line(&mut s).starts_with("Connected"));
    move |line: &str| {
        s.write_all(format!("{line}\n").as_bytes()).expect("writes");
        read_line(&mut s).trim_end().to_string()
    }
}

/// Waits up to `wall_s` for the controller's outputs to satisfy `want`.
fn outputs_become(server: &TwinServer, want: impl Fn(u64) -> bool, wall_s: f64) -> bool {
    let deadline = std::time::Instant::now() + Duration::from_secs_f64(wall_s);
    while std::time::Instant::now() < deadline {
        if want(server.snapshot().digital_outputs) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

#[test]
fn scripts_run_on_every_interface_that_takes_them_and_on_no_read_only_one() {
    let server = serve(true);
    let p = server.ports;
    for (port, pin) in [(p.primary, 1), (p.secondary, 2), (p.realtime, 3)] {
        let mut s = raw(&server, port);
        s.write_all(format!("set_standard_digital_out({pin}, True)\n").as_bytes())
            .expect("writes");
        assert!(
            outputs_become(&server, |bits| bits >> pin & 1 == 1, 20.0),
            "a statement sent to port {port} did not run"
        );
    }
    for (port, pin) in [
        (p.primary_read_only, 5),
        (p.secondary_read_only, 6),
        (p.realtime_read_only, 7),
    ] {
        let mut s = raw(&server, port);
        s.write_all(format!("set_standard_digital_out({pin}, True)\n").as_bytes())
            .expect("writes");
        // Run past the time a port that runs scripts took above, many times over.
        server.wait_steps(240);
        assert_eq!(
            server.snapshot().digital_outputs >> pin & 1,
            0,
            "read-only port {port} ran a script"
        );
    }
    // The real-time port streams its packet from the first moment, read-only or not.
    for port in [p.realtime, p.realtime_read_only] {
        let mut s = raw(&server, port);
        let mut packet = vec![0u8; twinpick_robot::realtime::PACKET_BYTES];
        s.read_exact(&mut packet).expect("a whole packet");
        let q = twinpick_robot::realtime::read(&packet, "q_actual")
            .expect("a packet of its size")
            .expect("the joints");
        assert!(near(&q.try_into().expect("six"), &joints_of(&server), 1e-2));
    }
}

#[test]
fn the_dashboard_loads_only_readable_programs_from_its_folder() {
    let programs = std::env::temp_dir().join(format!("twinpick-load-{}", std::process::id()));
    std::fs::create_dir_all(programs.join("cells")).expect("a programs folder");
    std::fs::write(
        programs.join("cells/ok.script"),
        "def ok():\n  sleep(100000)\nend\n",
    )
    .expect("writes");
    std::fs::write(programs.join("bad.script"), "def bad():\n  movej(\nend\n").expect("writes");
    std::fs::write(
        programs.join("unknown.script"),
        "def unknown():\n  fly_to([0, 0, 0])\nend\n",
    )
    .expect("writes");
    let config = ServerConfig {
        port_offset: None,
        speed: None,
        programs: Some(programs.clone()),
        ..ServerConfig::default()
    };
    let server = TwinServer::start(share(world("")), &config).expect("the twin serves");
    let mut ask = dashboard(&server);
    assert_eq!(ask("play"), "Failed to execute: play");
    assert_eq!(ask("pause"), "Failed to execute: pause");
    assert_eq!(
        ask("load /programs/cells/ok.urp"),
        "Loading program: /programs/cells/ok.urp"
    );
    assert_eq!(ask("programState"), "STOPPED ok.urp");
    // Nothing outside the folder, whatever the path says.
    assert_eq!(
        ask("load ../../etc/passwd"),
        "File not found: ../../etc/passwd"
    );
    assert_eq!(ask("load bad.urp"), "Error while loading program: bad.urp");
    assert_eq!(
        ask("load unknown.script"),
        "Error while loading program: unknown.script"
    );
    // A refused load keeps the program loaded before it.
    assert_eq!(
        ask("get loaded program"),
        "Loaded program: /programs/cells/ok.urp"
    );
    assert_eq!(ask("play"), "Starting program");
    assert_eq!(ask("running"), "Program running: true");
    let log = server.log().join("\n");
    assert!(
        log.contains("bad.script, line 3: expected an expression"),
        "{log}"
    );
    let _ = std::fs::remove_dir_all(&programs);
}

#[test]
fn the_twin_serves_only_the_arm_its_controller_drives() {
    use twinpick_robot::controller_model::ControllerModel;
    let e_series = ServerConfig {
        port_offset: None,
        speed: None,
        controller: ControllerModel::ESeries,
        ..ServerConfig::default()
    };
    // A UR10's world is no e-Series' arm.
    let refused = TwinServer::start(share(world("")), &e_series).expect_err("refused");
    let why = refused.to_string();
    assert!(why.contains("not the UR10e"), "{why}");
    // The UR10e's world is, and its dashboard has 5.x's commands.
    let scene =
        twinpick_sim::server::scene_for(crate::support::scene(""), ControllerModel::ESeries);
    assert!((scene.world.time_step_s - 0.002).abs() < 1e-12);
    let server = TwinServer::start(
        share(twinpick_sim::World::new(scene).expect("world")),
        &e_series,
    )
    .expect("serves");
    let mut ask = dashboard(&server);
    assert_eq!(ask("safetystatus"), "Safetystatus: NORMAL");
    assert_eq!(ask("get robot model"), "UR10e");
    assert!(ask("PolyscopeVersion").contains("5.11.0"));
    // Its real-time packet is 5.10's, every 2 ms of its clock.
    let mut rt = raw(&server, server.ports.realtime);
    let mut stamps = Vec::new();
    for _ in 0..5 {
        let mut packet = vec![0u8; twinpick_robot::realtime::LONGEST_PACKET_BYTES];
        rt.read_exact(&mut packet).expect("a whole packet");
        let time = twinpick_robot::realtime::read(&packet, "time")
            .expect("a packet of its size")
            .expect("a time");
        stamps.push(time[0]);
    }
    for w in stamps.windows(2) {
        assert!((w[1] - w[0] - 0.002).abs() < 1e-9, "{stamps:?}");
    }
    // A CB3 has no `safetystatus`, and no 5.x built-ins in its programs.
    let cb3 = serve(true);
    let mut s = raw(&cb3, cb3.ports.dashboard);
    assert!(read_line(&mut s).starts_with("Connected"));
    s.write_all(b"safetystatus\n").expect("writes");
    assert_eq!(
        read_line(&mut s).trim_end(),
        "could not understand: 'safetystatus'"
    );
    let mut p = raw(&cb3, cb3.ports.secondary);
    p.write_all(b"def five():\n  textmsg(get_steptime())\nend\n")
        .expect("writes");
    let got = messages_until(&mut p, |m| !runtime_errors(m).is_empty());
    let errors = runtime_errors(&got);
    assert!(
        errors[0].1.contains("a built-in of software 5.x"),
        "{errors:?}"
    );
}

#[test]
fn safety_mode_changes_are_robot_messages() {
    let server = serve(true);
    let mut s = raw(&server, server.ports.secondary);
    let modes = |got: &[Message]| -> Vec<u8> {
        got.iter()
            .filter_map(|m| match m {
                Message::SafetyMode { mode, .. } => Some(*mode),
                _ => None,
            })
            .collect()
    };
    // The version message first, so that the stop comes after the connection is served.
    messages_until(&mut s, |m| {
        m.iter().any(|m| matches!(m, Message::Version { .. }))
    });
    server.trip_protective_stop("light curtain");
    let got = messages_until(&mut s, |m| !modes(m).is_empty());
    assert_eq!(modes(&got), [3], "protective stop");
    let mut d = raw(&server, server.ports.dashboard);
    assert!(read_line(&mut d).starts_with("Connected"));
    d.write_all(b"unlock protective stop\n").expect("writes");
    assert_eq!(read_line(&mut d).trim_end(), "Protective stop releasing");
    let got = messages_until(&mut s, |m| !modes(m).is_empty());
    assert_eq!(modes(&got), [1], "normal again");
}

#[test]
fn a_blended_path_goes_as_one_program_and_arrives_sooner_than_its_moves_one_by_one() {
    let server = serve(true);
    let robot = connect(&server);
    let mut arm = robot.arm();
    let start = robot.link.state().expect("state").q;
    let mut over = start;
    over[0] += 0.4;
    let tool0 = forward(&UrParameters::UR10, &start);
    let tool0_from_tcp = tool0.inverse() * arm.tcp_pose().expect("tcp");
    let mut target = forward(&UrParameters::UR10, &over) * tool0_from_tcp;
    target.translation.vector.z -= 0.15;
    let moves = |blend_m| {
        vec![
            PathMove {
                target: PathTarget::Joints(over),
                blend_m,
            },
            PathMove {
                target: PathTarget::Line {
                    tcp: target,
                    max_speed_mps: 0.5,
                },
                blend_m: 0.0,
            },
        ]
    };
    // Timed and watched by the controller's own clock, from its snapshots while the program
    // plays: what the client's polling adds on a loaded machine does not count.
    let mut took = Vec::new();
    let mut slowest = Vec::new();
    for blend_m in [0.0, 0.05] {
        arm.move_joints(start, fast(), 20.0)
            .expect("back to the start");
        let snapshots = server.snapshots();
        arm.move_path(&moves(blend_m), fast(), 20.0)
            .expect("the path runs");
        let playing: Vec<_> = snapshots
            .try_iter()
            .filter(|s| s.runtime_state == PLAYING)
            .collect();
        let (first, last) = (
            playing.first().expect("played"),
            playing.last().expect("played"),
        );
        took.push(last.time_s - first.time_s);
        let n = playing.len();
        slowest.push(
            playing[n / 5..n * 4 / 5]
                .iter()
                .map(|s| s.qd.iter().fold(0.0_f64, |m, v| m.max(v.abs())))
                .fold(f64::INFINITY, f64::min),
        );
        let at = lock(&server.world()).tcp_pose();
        let off = (at.translation.vector - target.translation.vector).norm();
        assert!(off < 2e-3, "r = {blend_m}: TCP {:.1} mm off", off * 1e3);
    }
    eprintln!("played {took:?} s, slowest joint rates {slowest:?} rad/s");
    assert!(
        took[1] < took[0] - 0.05,
        "blended {:.2} s, stopping at the corner {:.2} s",
        took[1],
        took[0]
    );
    // Stopping at the corner, the joints stand still there; blended, never.
    assert!(slowest[0] < 0.02 && slowest[1] > 0.05, "{slowest:?}");
}

#[test]
fn the_fingers_told_to_close_or_open_go_on_while_the_client_does_something_else() {
    let server = serve(true);
    let robot = connect(&server);
    let mut gripper = robot.gripper();
    gripper.start_close(40.0).expect("told to close");
    // The output is on before the call returns; the fingers are still on their way.
    assert_ne!(gripper.state().expect("state"), GripperState::Open);
    assert_eq!(
        gripper.close(40.0, 5.0).expect("closed"),
        GripperState::Closed
    );
    gripper.start_open().expect("told to open");
    assert_eq!(gripper.state().expect("state"), GripperState::Open);
    assert_eq!(gripper.open(5.0).expect("open"), GripperState::Open);
    assert!(
        gripper.start_close(1e4).is_err(),
        "more than the gripper's force"
    );
}
