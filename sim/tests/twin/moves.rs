//! Moves as URScript programs send them. Given a blend radius, the tool cuts the corner within
//! the radius instead of stopping at it, keeps moving through it, and the path takes less time
//! than the same moves unblended; `stopj` and `stopl` brake at the deceleration they are
//! given. Timed by the controller's clock from every snapshot, so a loaded machine does not
//! change what is measured.

use crate::support::world;
use std::io::Write;
use std::net::{SocketAddr, TcpStream};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};
use twinpick_sim::server::controller::Snapshot;
use twinpick_sim::server::{ServerConfig, TwinServer};
use twinpick_sim::world::share;

fn serve() -> TwinServer {
    let config = ServerConfig {
        port_offset: None,
        speed: None,
        powered_on: true,
        ..ServerConfig::default()
    };
    TwinServer::start(share(world("")), &config).expect("the twin serves")
}

/// Sends `program` to the secondary port.
fn send(server: &TwinServer, program: &str) {
    let mut s = TcpStream::connect(SocketAddr::new(server.listen, server.ports.secondary))
        .expect("connects");
    s.write_all(program.as_bytes()).expect("writes");
    // The connection stays open while the program runs: closing it would stop the program.
    std::mem::forget(s);
}

/// The snapshots from now until standard output `pin` goes high (the program's end).
fn until_output(snapshots: &Receiver<Snapshot>, pin: u32) -> Vec<Snapshot> {
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut out = Vec::new();
    while Instant::now() < deadline {
        let Ok(s) = snapshots.recv_timeout(Duration::from_secs(1)) else {
            continue;
        };
        let done = s.digital_outputs >> pin & 1 == 1;
        out.push(s);
        if done {
            return out;
        }
    }
    panic!("the program did not end within 300 s of wall time");
}

/// Down 10 cm to a corner, then 10 cm along x, with blend radius `r` at the corner; output
/// `pin` when done.
fn corner_program(r: f64, pin: u32) -> String {
    format!(
        "def corner():\n\
         \x20 start = get_actual_tcp_pose()\n\
         \x20 corner = pose_add(start, p[0, 0, -0.1, 0, 0, 0])\n\
         \x20 goal = pose_add(corner, p[0.1, 0, 0, 0, 0, 0])\n\
         \x20 movel(corner, a=1.2, v=0.2, r={r})\n\
         \x20 movel(goal, a=1.2, v=0.2)\n\
         \x20 set_standard_digital_out({pin}, True)\n\
         end\n"
    )
}

/// Runs `program` on a fresh twin: every snapshot until it sets standard output `pin`.
fn run_until_output(program: &str, pin: u32) -> Vec<Snapshot> {
    let server = serve();
    let snapshots = server.snapshots();
    send(&server, program);
    until_output(&snapshots, pin)
}

fn position(s: &Snapshot) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(s.tcp[0], s.tcp[1], s.tcp[2])
}

/// The run's duration from the first motion, its closest pass at the corner, and the
/// slowest the tool went within 3 cm of it.
fn measure(run: &[Snapshot]) -> (f64, f64, f64) {
    let start = position(&run[0]);
    let corner = start + nalgebra::Vector3::new(0.0, 0.0, -0.1);
    let moving = run
        .iter()
        .position(|s| (position(s) - start).norm() > 1e-4)
        .expect("the tool moved");
    let duration = run[run.len() - 1].time_s - run[moving].time_s;
    let closest = run
        .iter()
        .map(|s| (position(s) - corner).norm())
        .fold(f64::INFINITY, f64::min);
    let slowest = run
        .windows(2)
        .filter(|w| (position(&w[0]) - corner).norm() < 0.03)
        .map(|w| (position(&w[1]) - position(&w[0])).norm() / (w[1].time_s - w[0].time_s))
        .fold(f64::INFINITY, f64::min);
    (duration, closest, slowest)
}

#[test]
fn a_blended_corner_is_cut_within_its_radius_without_stopping_and_saves_time() {
    let (sharp_s, sharp_closest, sharp_slowest) =
        measure(&run_until_output(&corner_program(0.0, 1), 1));
    // Unblended: the tool stops on the corner.
    assert!(sharp_closest < 1e-3, "{sharp_closest} m");
    assert!(sharp_slowest < 0.03, "{sharp_slowest} m/s");

    let (blended_s, closest, slowest) = measure(&run_until_output(&corner_program(0.03, 2), 2));
    // The curve passes inside the 3 cm radius, about a third of it from the corner (a
    // quadratic Bézier's middle), and the tool never slows to a stop.
    assert!((0.005..0.02).contains(&closest), "closest {closest} m");
    assert!(slowest > 0.05, "slowest {slowest} m/s through the blend");
    assert!(
        blended_s < sharp_s - 0.1,
        "blended {blended_s:.3} s, sharp {sharp_s:.3} s"
    );
    eprintln!(
        "corner at 0.2 m/s: sharp {sharp_s:.3} s, blended (r = 3 cm) {blended_s:.3} s, \
         {:.1} mm from the corner, slowest {slowest:.3} m/s",
        closest * 1e3
    );
}

#[test]
fn joint_moves_blend_too() {
    let program = |r: f64, pin: u32| {
        format!(
            "def corner():\n\
             \x20 q = get_actual_joint_positions()\n\
             \x20 q1 = [q[0] + 0.4, q[1], q[2], q[3], q[4], q[5]]\n\
             \x20 q2 = [q[0] + 0.4, q[1] + 0.3, q[2] - 0.3, q[3], q[4], q[5]]\n\
             \x20 movej(q1, a=1.4, v=0.8, r={r})\n\
             \x20 movej(q2, a=1.4, v=0.8)\n\
             \x20 set_standard_digital_out({pin}, True)\n\
             end\n"
        )
    };
    // The run's duration from the first motion, where it ended, and the slowest its fastest
    // joint went on the way (0 where the arm stopped at the corner).
    let measure = |run: &[Snapshot]| {
        let moving = |s: &Snapshot| s.qd.iter().any(|v| v.abs() > 1e-3);
        let first = run.iter().position(moving).expect("the arm moved");
        let last = run[run.len() - 1];
        let arrived = run
            .iter()
            .rposition(|s| s.q.iter().zip(last.q).any(|(a, b)| (a - b).abs() > 1e-2))
            .expect("the arm came from elsewhere");
        let slowest = run[first + 10..arrived]
            .iter()
            .map(|s| s.qd.iter().fold(0.0_f64, |m, v| m.max(v.abs())))
            .fold(f64::INFINITY, f64::min);
        (last.time_s - run[first].time_s, last.q, slowest)
    };
    let (sharp_s, sharp_end, sharp_slowest) = measure(&run_until_output(&program(0.0, 1), 1));
    assert!(sharp_slowest < 0.01, "{sharp_slowest} rad/s at the corner");
    let (blended_s, blended_end, slowest) = measure(&run_until_output(&program(0.05, 2), 2));
    // Both end at the same joints, the blended way sooner and never stopped on its way.
    for j in 0..6 {
        assert!(
            (sharp_end[j] - blended_end[j]).abs() < 2e-3,
            "joint {j}: {} against {}",
            sharp_end[j],
            blended_end[j]
        );
    }
    assert!(
        blended_s < sharp_s - 0.1,
        "{blended_s} s against {sharp_s} s"
    );
    assert!(slowest > 0.05, "slowest {slowest} rad/s through the blend");
}

/// The snapshots of `motion` run in a thread for `cruise_s`, then killed and `stop` sent, to the
/// stop's end; and the index of the first snapshot after the stop was sent.
fn braked(motion: &str, cruise_s: f64, stop: &str) -> (Vec<Snapshot>, usize) {
    let program = format!(
        "def brake():\n\
         \x20 thread cruise():\n\
         \x20   {motion}\n\
         \x20 end\n\
         \x20 t = run cruise()\n\
         \x20 sleep({cruise_s})\n\
         \x20 kill t\n\
         \x20 set_standard_digital_out(3, True)\n\
         \x20 {stop}\n\
         \x20 set_standard_digital_out(4, True)\n\
         end\n"
    );
    let run = run_until_output(&program, 4);
    let braking = run
        .iter()
        .position(|s| s.digital_outputs >> 3 & 1 == 1)
        .expect("the brake began");
    (run, braking)
}

#[test]
fn stopj_brakes_at_its_deceleration() {
    // The base cruising at 0.8 rad/s, then stopj(2): 0.4 s and 0.16 rad to a stop.
    let (run, braking) = braked(
        "q = get_actual_joint_positions()\n\
         \x20   movej([q[0] + 2.0, q[1], q[2], q[3], q[4], q[5]], a=4.0, v=0.8)",
        1.0,
        "stopj(2.0)",
    );
    let (from, to) = (run[braking], run[run.len() - 1]);
    assert!(
        (from.qd[0] - 0.8).abs() < 0.02,
        "{} rad/s before",
        from.qd[0]
    );
    let (took, went) = (to.time_s - from.time_s, to.q[0] - from.q[0]);
    assert!((took - 0.4).abs() < 0.02, "stopped in {took} s");
    assert!((went - 0.16).abs() < 0.01, "stopped in {went} rad");
    assert!(to.qd[0].abs() < 0.02, "still turning at {} rad/s", to.qd[0]);
}

#[test]
fn stopl_brakes_the_tool_at_its_deceleration() {
    // The tool cruising down a line at 0.2 m/s, then stopl(1): 0.2 s and 2 cm to a stop, on
    // the line it was going along (ur_rtde's servoStop and speedStop send stopl).
    let (run, braking) = braked(
        "movel(pose_trans(get_actual_tcp_pose(), p[0, 0, 0.3, 0, 0, 0]), a=2.0, v=0.2)",
        0.6,
        "stopl(1.0)",
    );
    let (before, from, to) = (run[braking - 1], run[braking], run[run.len() - 1]);
    let seconds = from.time_s - before.time_s;
    let heading = (position(&from) - position(&before)) / seconds;
    assert!(
        (heading.norm() - 0.2).abs() < 0.01,
        "{} m/s before",
        heading.norm()
    );
    let (took, went) = (to.time_s - from.time_s, position(&to) - position(&from));
    assert!((took - 0.2).abs() < 0.02, "stopped in {took} s");
    assert!(
        (went.norm() - 0.02).abs() < 2e-3,
        "stopped in {} m",
        went.norm()
    );
    let off_line = (went - heading.normalize() * went.dot(&heading.normalize())).norm();
    assert!(off_line < 5e-4, "{off_line} m off the line while braking");
    assert!(
        to.qd.iter().all(|v| v.abs() < 0.02),
        "still moving: {:?}",
        to.qd
    );
}

#[test]
fn a_line_a_joint_cannot_keep_up_with_is_slowed_and_its_scaling_reported() {
    // Turning the tool 1.5 rad about its axis at 1 m/s of path (0.1 m a radian) would spin
    // the last wrist joint at about 10 rad/s: the move runs slower as a whole instead.
    let program = "def spin():\n\
                   \x20 start = get_actual_tcp_pose()\n\
                   \x20 movel(pose_trans(start, p[0, 0, 0, 0, 0, 1.5]), a=5.0, v=1.0)\n\
                   \x20 set_standard_digital_out(5, True)\n\
                   end\n";
    let run = run_until_output(program, 5);
    let scalings: Vec<f64> = run.iter().map(|s| s.speed_scaling).collect();
    let least = scalings.iter().copied().fold(1.0, f64::min);
    assert!(
        (0.05..0.5).contains(&least),
        "speed scaling {least} during the move"
    );
    assert_eq!(scalings[scalings.len() - 1], 1.0, "after the move");
    let fastest = run.iter().map(|s| s.qd[5].abs()).fold(0.0_f64, f64::max);
    assert!(
        fastest <= std::f64::consts::PI * 1.05,
        "the wrist turned at {fastest} rad/s"
    );
    let turned = run[run.len() - 1].q[5] - run[0].q[5];
    assert!((turned.abs() - 1.5).abs() < 2e-3, "turned {turned} rad");
    eprintln!("a spin at 1 m/s of path: scaled to {least:.3}, the wrist at {fastest:.2} rad/s");
}
