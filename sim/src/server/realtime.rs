//! The real-time interface (port 30003): a 1,140-byte packet of the controller's state every
//! 8 ms of its time (a CB3 3.15's), from the first step after a client connects, and
//! URScript in, run as
//! the secondary interface runs it (ur_rtde's control interface sends its script here). The
//! read-only variant (30013) streams the same and runs nothing. A script it cannot read is
//! reported to the secondary clients, as the controller reports runtime errors.

use super::controller::{Shared, Snapshot};
use super::rtde::value;
use super::secondary::read_scripts;
use std::io::Write;
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use twinpick_robot::realtime::{LAYOUT, encode};
use twinpick_robot::rtde::{Value, output_type};
use twinpick_robot::secondary::Message;

pub fn serve(shared: Arc<Shared>, stream: TcpStream, client: u64, runs_scripts: bool) {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let Ok(writer) = stream.try_clone() else {
        return;
    };
    let gone = Arc::new(AtomicBool::new(false));
    let sender = {
        let (shared, gone) = (shared.clone(), gone.clone());
        std::thread::spawn(move || stream_state(&shared, writer, &gone))
    };
    let reply = |line: usize, text: String| {
        shared.controller().broadcast(&Message::RuntimeException {
            line: line as i32,
            column: 0,
            text,
        });
    };
    read_scripts(&shared, stream, client, runs_scripts, reply);
    gone.store(true, Ordering::Relaxed);
    shared.controller().client_gone(client);
    let _ = sender.join();
}

/// The packet of `s`: each field from the RTDE field of the same meaning.
pub fn packet(s: &Snapshot, bytes: usize) -> Vec<u8> {
    let values = LAYOUT.map(|f| {
        let Some(name) = f.rtde else {
            return Vec::new();
        };
        output_type(name).map_or_else(Vec::new, |t| doubles(&value(name, t, s)))
    });
    encode(&values, bytes)
}

fn doubles(v: &Value) -> Vec<f64> {
    match v {
        Value::Bool(b) => vec![f64::from(u8::from(*b))],
        Value::Uint8(x) => vec![f64::from(*x)],
        Value::Uint32(x) => vec![f64::from(*x)],
        Value::Int32(x) => vec![f64::from(*x)],
        // Bit fields: the real-time interface sends them as a double holding the integer.
        Value::Uint64(x) => vec![*x as f64],
        Value::Double(x) => vec![*x],
        Value::Vector3d(x) => x.to_vec(),
        Value::Vector6d(x) => x.to_vec(),
        Value::Vector6Int32(x) => x.iter().map(|&k| f64::from(k)).collect(),
        Value::Vector6Uint32(x) => x.iter().map(|&k| f64::from(k)).collect(),
    }
}

/// Two seconds of world steps: a reader further behind than that misses packets.
const BACKLOG_STEPS: usize = 480;

/// A packet every control period of the world's time until the client leaves (a write fails
/// or the reading half has seen it go) or the server stops: each with the first step at or
/// after its period's start, none skipped however the threads are scheduled.
fn stream_state(shared: &Shared, mut writer: TcpStream, gone: &AtomicBool) {
    let steps = shared.tap_buffered(BACKLOG_STEPS);
    let model = shared.controller_model;
    let period = model.control_period_s();
    let mut due: Option<f64> = None;
    while !shared.stopping() && !gone.load(Ordering::Relaxed) {
        let s = match steps.recv_timeout(Duration::from_millis(50)) {
            Ok(s) => s,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let at = due.unwrap_or(s.time_s);
        if s.time_s < at - 1e-9 {
            continue;
        }
        if writer
            .write_all(&packet(&s, model.realtime_packet_bytes()))
            .is_err()
        {
            break;
        }
        // On to the next period; past any the reader fell too far behind for.
        let mut next = at + period;
        while next <= s.time_s - 1e-9 {
            next += period;
        }
        due = Some(next);
    }
    let _ = writer.shutdown(std::net::Shutdown::Both);
}
