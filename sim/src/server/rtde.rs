//! RTDE (port 30004) as a CB3 serves it: protocol 2, the controller's version, output recipes
//! of any names a CB3 knows (`NOT_FOUND` for the others, the empty token after a trailing
//! comma dropped), input recipes numbered 1, 2, 3 … per connection, start and pause, then the
//! state at the asked frequency (125 Hz at most). A packet it cannot read ends that
//! connection only.

use super::controller::{Shared, Snapshot};
use super::incoming::read_some;
use std::io::Write;
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use twinpick_robot::rtde::{
    Command, FieldType, Recipe, Reply, Request, Value, frame, output_type, split_packet,
};

/// A field's value in `s`, zero for the fields the twin does not model (currents, voltages,
/// registers nobody writes).
pub(super) fn value(name: &str, t: FieldType, s: &Snapshot) -> Value {
    match name {
        "timestamp" => Value::Double(s.time_s),
        "actual_q" => Value::Vector6d(s.q),
        "actual_qd" => Value::Vector6d(s.qd),
        "target_q" => Value::Vector6d(s.target_q),
        "actual_TCP_pose" | "target_TCP_pose" => Value::Vector6d(s.tcp),
        "robot_mode" => Value::Int32(s.robot_mode.code()),
        "safety_mode" => Value::Int32(s.safety_mode.code()),
        // The status adds states the twin does not reach (recovery, violation, fault): in the
        // ones it does, the two agree.
        "safety_status" => Value::Int32(s.safety_mode.code()),
        "runtime_state" => Value::Uint32(s.runtime_state),
        "actual_digital_input_bits" => Value::Uint64(s.digital_inputs),
        "actual_digital_output_bits" => Value::Uint64(s.digital_outputs),
        "standard_analog_output0" => Value::Double(s.analog_outputs[0]),
        "standard_analog_output1" => Value::Double(s.analog_outputs[1]),
        // No safety limit slows the twin: what runs is the slider's fraction.
        "speed_scaling" => Value::Double(s.speed_scaling),
        "target_speed_fraction" => Value::Double(s.speed_slider),
        "robot_status_bits" => {
            // Bit 0 power on, bit 1 program running.
            let on = u32::from(s.robot_mode.code() >= 5);
            Value::Uint32(on | (u32::from(s.runtime_state == 2) << 1))
        }
        "safety_status_bits" => {
            // Bit 0 normal, bit 2 protective stop, bit 7 robot emergency stop (RTDE's table).
            let bit = match s.safety_mode.code() {
                1 => 0,
                3 => 2,
                7 => 7,
                6 => 6,
                _ => 0,
            };
            Value::Uint32(1 << bit)
        }
        "joint_mode" => Value::Vector6Int32([253; 6]),
        "actual_main_voltage" | "actual_robot_voltage" => Value::Double(48.0),
        _ => s.registers.read(name).unwrap_or_else(|| zero(t)),
    }
}

fn zero(t: FieldType) -> Value {
    match t {
        FieldType::Bool => Value::Bool(false),
        FieldType::Uint8 => Value::Uint8(0),
        FieldType::Uint32 => Value::Uint32(0),
        FieldType::Int32 => Value::Int32(0),
        FieldType::Uint64 => Value::Uint64(0),
        FieldType::Double => Value::Double(0.0),
        FieldType::Vector3d => Value::Vector3d([0.0; 3]),
        FieldType::Vector6d => Value::Vector6d([0.0; 6]),
        FieldType::Vector6Int32 => Value::Vector6Int32([0; 6]),
        FieldType::Vector6Uint32 => Value::Vector6Uint32([0; 6]),
    }
}

struct Stream {
    recipe: Recipe,
    period: Duration,
}

/// Serves one client until it leaves, sends what cannot be read, or the server stops.
pub fn serve(shared: Arc<Shared>, stream: TcpStream, client: u64) {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(50)));
    let Ok(writer) = stream.try_clone() else {
        return;
    };
    let writer = Arc::new(Mutex::new(writer));
    let streaming: Arc<Mutex<Option<Stream>>> = Arc::new(Mutex::new(None));
    // Set when the client has gone: a publisher that never started its stream has no failed
    // write to tell it so, and would otherwise wait for a start that cannot come.
    let gone = Arc::new(AtomicBool::new(false));
    let sender = {
        let (shared, writer, streaming, gone) = (
            shared.clone(),
            writer.clone(),
            streaming.clone(),
            gone.clone(),
        );
        std::thread::spawn(move || publish(&shared, &writer, &streaming, &gone))
    };
    let _ = answer(&shared, stream, &writer, &streaming, client);
    gone.store(true, Ordering::Relaxed);
    if let Ok(mut owned) = shared.rtde_inputs.lock() {
        owned.retain(|_, owner| *owner != client);
    }
    if let Ok(w) = writer.lock() {
        let _ = w.shutdown(std::net::Shutdown::Both);
    }
    let _ = sender.join();
}

fn send(writer: &Mutex<TcpStream>, bytes: &[u8]) -> std::io::Result<()> {
    let mut w = writer
        .lock()
        .map_err(|_| std::io::Error::other("writer poisoned"))?;
    w.write_all(bytes)
}

/// Why the twin closed a client's connection: the socket failed, or the client sent what
/// is not RTDE (told to it in a text message first).
#[derive(Debug, thiserror::Error)]
enum Closed {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Protocol(#[from] twinpick_robot::rtde::RtdeError),
}

/// The request-reply half: reads packets, answers each.
fn answer(
    shared: &Shared,
    mut stream: TcpStream,
    writer: &Mutex<TcpStream>,
    streaming: &Mutex<Option<Stream>>,
    client: u64,
) -> Result<(), Closed> {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    let mut outputs: Option<(Recipe, f64)> = None;
    // By id - 1; `None` for a setup that was refused.
    let mut inputs: Vec<Option<Recipe>> = Vec::new();
    loop {
        match read_some(&shared.stopping, &mut stream, &mut chunk) {
            Ok(Some(n)) => buf.extend_from_slice(&chunk[..n]),
            Ok(None) => return Ok(()),
            Err(e) => return Err(e.into()),
        }
        loop {
            let (command, payload, length) = match split_packet(&buf) {
                Ok(Some(p)) => (p.command, p.payload.to_vec(), p.length),
                Ok(None) => break,
                Err(e) => {
                    let text = Reply::Text {
                        message: format!("{e}: closing the connection"),
                        source: "RTDE".into(),
                        level: 1,
                    };
                    if let Ok(bytes) = text.encode() {
                        let _ = send(writer, &bytes);
                    }
                    return Err(e.into());
                }
            };
            buf.drain(..length);
            let request = match Request::decode(command, &payload) {
                Ok(r) => r,
                Err(e) => {
                    let text = Reply::Text {
                        message: e.to_string(),
                        source: "RTDE".into(),
                        level: 1,
                    };
                    let _ = text.encode().map(|b| send(writer, &b));
                    return Err(e.into());
                }
            };
            let reply = match request {
                Request::ProtocolVersion(v) => Some(Reply::ProtocolVersion {
                    accepted: v == 1 || v == 2,
                }),
                Request::UrcontrolVersion => {
                    let [major, minor, bugfix, build] = shared.controller_model.version();
                    Some(Reply::UrcontrolVersion {
                        major,
                        minor,
                        bugfix,
                        build,
                    })
                }
                Request::SetupOutputs {
                    frequency_hz,
                    names,
                } => {
                    let types: Vec<String> = names
                        .iter()
                        .map(|n| output_type(n).map_or("NOT_FOUND".into(), |t| t.name().into()))
                        .collect();
                    let ok = frequency_hz > 0.0
                        && frequency_hz <= shared.controller_model.max_rtde_hz()
                        && !names.is_empty();
                    let recipe_id = if ok { 1 } else { 0 };
                    if ok && let Ok(recipe) = Recipe::from_reply(recipe_id, &names, &types) {
                        outputs = Some((recipe, frequency_hz));
                    }
                    Some(Reply::Setup { recipe_id, types })
                }
                Request::SetupInputs { names } => {
                    let types = claim_inputs(shared, &names, client);
                    let recipe = Recipe::from_reply(0, &names, &types).ok();
                    inputs.push(recipe);
                    let recipe_id = u8::try_from(inputs.len()).unwrap_or(u8::MAX);
                    if let Some(Some(r)) = inputs.last_mut() {
                        r.id = recipe_id;
                    }
                    Some(Reply::Setup { recipe_id, types })
                }
                Request::Start => {
                    let accepted = outputs.is_some();
                    if let Some((recipe, hz)) = outputs.clone()
                        && let Ok(mut s) = streaming.lock()
                    {
                        *s = Some(Stream {
                            recipe,
                            period: Duration::from_secs_f64(1.0 / hz),
                        });
                    }
                    Some(Reply::Start { accepted })
                }
                Request::Pause => {
                    if let Ok(mut s) = streaming.lock() {
                        *s = None;
                    }
                    Some(Reply::Pause { accepted: true })
                }
                Request::Data { recipe_id, payload } => {
                    let recipe = usize::from(recipe_id)
                        .checked_sub(1)
                        .and_then(|i| inputs.get(i))
                        .and_then(Option::as_ref);
                    let unpacked = match recipe {
                        Some(r) => r.unpack(&payload).map(|values| (r, values)),
                        None => Err(twinpick_robot::rtde::RtdeError::Payload {
                            command: Command::DataPackage,
                            reason: format!(
                                "no input recipe {recipe_id} on this connection ({} set up)",
                                inputs.len()
                            ),
                        }),
                    };
                    match unpacked {
                        Ok((r, values)) => {
                            let fields: Vec<(String, Value)> =
                                r.names.iter().cloned().zip(values).collect();
                            shared.controller().apply_rtde_inputs(&fields);
                        }
                        // Dropped, and logged rather than answered: a text message where a
                        // client expects only data makes ur_rtde drop every connection.
                        Err(e) => shared
                            .controller()
                            .log
                            .push(format!("RTDE connection {client}: {e}: package dropped")),
                    }
                    None
                }
            };
            if let Some(reply) = reply {
                let bytes = reply.encode_as(command_of(&reply, command))?;
                send(writer, &bytes)?;
            }
        }
    }
}

fn command_of(reply: &Reply, asked: Command) -> Command {
    match reply {
        Reply::Setup { .. } => asked,
        other => other.command(),
    }
}

/// The type of each input field asked for, claiming those no other connection owns:
/// `NOT_FOUND` for a name that is not an input, `IN_USE` for one another client set up.
fn claim_inputs(shared: &Shared, names: &[String], client: u64) -> Vec<String> {
    let mut owned = shared
        .rtde_inputs
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    names
        .iter()
        .map(|n| match input_type(n) {
            None => "NOT_FOUND".into(),
            Some(_) if owned.get(n).is_some_and(|owner| *owner != client) => "IN_USE".into(),
            Some(t) => {
                owned.insert(n.clone(), client);
                t.name().to_string()
            }
        })
        .collect()
}

/// What a client may write: the input registers and the standard outputs' mask fields.
pub(super) fn input_type(name: &str) -> Option<FieldType> {
    let input = name.starts_with("input_")
        || name.starts_with("standard_digital_output")
        || name.starts_with("configurable_digital_output")
        || name.starts_with("tool_digital_output")
        || name.starts_with("standard_analog_output")
        || name == "speed_slider_mask"
        || name == "speed_slider_fraction"
        || name == "external_force_torque";
    if !input {
        return None;
    }
    output_type(name).or(match name {
        "speed_slider_fraction" => Some(FieldType::Double),
        "standard_analog_output_mask" | "standard_analog_output_type" => Some(FieldType::Uint8),
        "standard_analog_output_0" | "standard_analog_output_1" => Some(FieldType::Double),
        n if n.starts_with("configurable_digital_output")
            || n.starts_with("tool_digital_output") =>
        {
            Some(FieldType::Uint8)
        }
        _ => None,
    })
}

/// The streaming half, once started: a snapshot every period of the controller's time (so
/// every 8 ms of the world at 125 Hz, however fast the twin is served), or as soon after as
/// the world has stepped.
fn publish(
    shared: &Shared,
    writer: &Mutex<TcpStream>,
    streaming: &Mutex<Option<Stream>>,
    gone: &AtomicBool,
) {
    let mut last_sent: Option<f64> = None;
    while !shared.stopping() && !gone.load(Ordering::Relaxed) {
        let plan = streaming
            .lock()
            .ok()
            .and_then(|s| s.as_ref().map(|s| (s.recipe.clone(), s.period)));
        let Some((recipe, period)) = plan else {
            std::thread::sleep(Duration::from_millis(5));
            last_sent = None;
            continue;
        };
        let period_s = period.as_secs_f64();
        let snapshot = shared.wait_for_time(
            last_sent.map_or(f64::NEG_INFINITY, |t| t + period_s - 1e-9),
            Duration::from_millis(20),
        );
        let Some(snapshot) = snapshot else {
            continue;
        };
        last_sent = Some(match last_sent {
            // Keep to the grid unless the world has run past it (a lagging stream skips on).
            Some(t) if snapshot.time_s < t + 2.0 * period_s => t + period_s,
            _ => snapshot.time_s,
        });
        let values: Vec<Value> = recipe
            .names
            .iter()
            .zip(&recipe.types)
            .map(|(n, t)| value(n, *t, &snapshot))
            .collect();
        let Ok(payload) = recipe.pack(&values) else {
            return;
        };
        let mut body = vec![recipe.id];
        body.extend_from_slice(&payload);
        let Ok(bytes) = frame(Command::DataPackage, &body) else {
            return;
        };
        if send(writer, &bytes).is_err() {
            return;
        }
    }
}
