//! The dashboard server (port 29999): a greeting, then one reply line per command line. A
//! line it does not know gets the controller's `could not understand` and the connection
//! stays; one longer than any command is refused and the connection closed.

use super::controller::Shared;
use super::incoming::{Line, read_line};
use std::io::{BufReader, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::time::Duration;
use twinpick_robot::dashboard::{Command, GREETING, ServerState, reply};

/// Longer than any dashboard command (`load` takes a path).
const MAX_LINE: usize = 1024;

/// Sends `text` and its end of line in one write: `writeln!` on a socket writes its pieces
/// one by one, and the second then waits for the client's acknowledgement of the first
/// (Nagle), which a client holding its acknowledgements delays by 40 ms a reply.
fn send_line(writer: &mut TcpStream, text: &str) -> std::io::Result<()> {
    writer.write_all(format!("{text}\n").as_bytes())
}

pub fn serve(shared: Arc<Shared>, stream: TcpStream) {
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let _ = stream.set_nodelay(true);
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    if send_line(&mut writer, GREETING).is_err() {
        return;
    }
    let mut reader = BufReader::new(stream);
    while let Some(line) = read_line(&shared.stopping, &mut reader, MAX_LINE) {
        let Line::Text(text) = line else {
            let _ = send_line(
                &mut writer,
                &format!("could not understand: line longer than {MAX_LINE} bytes"),
            );
            return;
        };
        let answer = match Command::parse(&text) {
            Ok(command) => {
                let mut c = shared.controller();
                // The modes as the command found them; the program's state as it left it.
                let before = c.dashboard_state(&shared.serial_number);
                let refused = match &command {
                    Command::Play => c.play().err(),
                    Command::Pause => c.pause().err(),
                    Command::Load(path) => c.load(path).err(),
                    Command::PowerOn => {
                        c.power_on();
                        None
                    }
                    Command::PowerOff => {
                        c.power_off();
                        None
                    }
                    Command::BrakeRelease => {
                        c.release_brakes();
                        None
                    }
                    Command::UnlockProtectiveStop => {
                        c.unlock_protective_stop();
                        None
                    }
                    Command::Stop => {
                        c.stop_program();
                        None
                    }
                    _ => None,
                };
                let after = c.dashboard_state(&shared.serial_number);
                let state = ServerState {
                    program: after.program,
                    loaded: after.loaded,
                    ..before
                };
                let answer = reply(&command, &state, refused);
                if command == Command::Quit {
                    let _ = send_line(&mut writer, &answer);
                    return;
                }
                answer
            }
            Err(not_understood) => not_understood.to_string(),
        };
        if send_line(&mut writer, &answer).is_err() {
            return;
        }
    }
}
