//! The dashboard server (port 29999): a greeting, then one reply line per command line. A
//! line it does not know gets the controller's `could not understand` and the connection
//! stays; one longer than any command is refused and the connection closed.

use super::controller::Shared;
use super::incoming::{Line, read_line};
use std::io::{BufReader, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::time::Duration;
use twinpick_robot::dashboard::{Command, GREETING, reply};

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
                let (robot, safety) = (c.robot_mode(), c.safety_mode());
                match command {
                    Command::PowerOn => c.power_on(),
                    Command::PowerOff => c.power_off(),
                    Command::BrakeRelease => c.release_brakes(),
                    Command::UnlockProtectiveStop => {
                        c.unlock_protective_stop();
                    }
                    Command::Stop => c.stop_program(),
                    Command::RobotMode
                    | Command::SafetyMode
                    | Command::CloseSafetyPopup
                    | Command::PolyscopeVersion
                    | Command::Quit => {}
                }
                let answer = reply(command, robot, safety);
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
