//! The primary and secondary interfaces (ports 30001 and 30002): the controller's version
//! message on connect, then script text in, each whole program run as it completes (replacing
//! the running one), and robot messages out: runtime exceptions, for a script it cannot read
//! or a move it cannot make. A program runs on when the connection that sent it closes, as on a controller.
//! The read-only variants (30011, 30012) send the same and run nothing they are sent.

use super::controller::{ReceivedScript, Shared, Verdict};
use super::incoming::read_some;
use std::io::Write;
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;
use twinpick_robot::secondary::{Message, ScriptAssembler};

pub fn serve(shared: Arc<Shared>, stream: TcpStream, client: u64, runs_scripts: bool) {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let Ok(writer) = stream.try_clone() else {
        return;
    };
    let (tx, rx) = channel();
    {
        let mut c = shared.controller();
        let version = shared.controller_model.version();
        let version = Message::Version {
            name: "URControl".into(),
            major: version[0] as u8,
            minor: version[1] as u8,
            bugfix: version[2] as i32,
            build: version[3] as i32,
            date: "twinpick twin".into(),
        };
        let _ = tx.send(version.encode((c.snapshot().time_s * 1e6) as u64));
        c.add_secondary_client(client, tx.clone());
    }
    let sender = std::thread::spawn(move || forward(writer, rx));
    let reply = |line: usize, text: String| {
        let time = shared.snapshot().time_s;
        let _ = tx.send(
            Message::RuntimeException {
                line: line as i32,
                column: 0,
                text,
            }
            .encode((time * 1e6) as u64),
        );
    };
    read_scripts(&shared, stream, client, runs_scripts, reply);
    drop(tx);
    shared.controller().client_gone(client);
    let _ = sender.join();
}

fn forward(mut writer: TcpStream, rx: Receiver<Vec<u8>>) {
    while let Ok(bytes) = rx.recv() {
        if writer.write_all(&bytes).is_err() {
            break;
        }
    }
    let _ = writer.shutdown(std::net::Shutdown::Both);
}

/// Reads script text until the client leaves, running each whole program it sends (or, on a
/// read-only port, reading and dropping it); `reply` tells of a script that cannot be read.
pub(super) fn read_scripts(
    shared: &Shared,
    mut stream: TcpStream,
    client: u64,
    runs_scripts: bool,
    reply: impl Fn(usize, String),
) {
    let mut assembler = ScriptAssembler::default();
    let mut chunk = [0u8; 4096];
    while let Ok(Some(n)) = read_some(&shared.stopping, &mut stream, &mut chunk) {
        if !runs_scripts {
            continue;
        }
        let scripts = match assembler.push(&chunk[..n]) {
            Ok(s) => s,
            Err(why) => {
                reply(0, format!("{why}: closing the connection"));
                return;
            }
        };
        for script in scripts {
            let first_line = script.lines().next().unwrap_or_default().trim().to_string();
            // As a controller does, the whole program is read and checked before any of it
            // runs.
            let verdict = match twinpick_robot::script::read_for(&script, shared.controller_model) {
                Err(e) => Verdict::Invalid {
                    line: e.line,
                    reason: e.reason,
                },
                Ok(program) => {
                    let mut controller = shared.controller();
                    if controller.was_cut(client) {
                        controller.log.push(format!(
                            "connection {client} was cut: a program read after the cut is dropped"
                        ));
                        return;
                    }
                    controller.submit(program, client);
                    Verdict::Running
                }
            };
            if let Verdict::Invalid { line, reason } = &verdict {
                reply(*line, reason.clone());
            }
            shared.controller().received(ReceivedScript {
                client,
                first_line,
                text: script,
                verdict,
            });
        }
    }
}
