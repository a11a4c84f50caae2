//! The secondary interface (port 30002) as bytes: the robot messages a controller sends its
//! clients (its version on connect, text, and the runtime exception that ends a program it
//! cannot run), and the script text clients send it, cut into whole programs as the
//! controller reads them (a `def`/`sec` program once its `end` line has come, a bare
//! statement per line).
//!
//! A package is `int32 length` (header included), `uint8 type`, then the body; a robot message
//! (type 20) is `uint64 timestamp`, `int8 source`, `uint8 message type`, then its fields.

/// The largest package a client accepts; a controller's are a few kilobytes.
pub const MAX_PACKAGE: usize = 1 << 16;

/// The longest script the twin buffers before it gives up on ever seeing its `end`.
pub const MAX_SCRIPT: usize = 1 << 20;

const ROBOT_MESSAGE: u8 = 20;
const TEXT: u8 = 0;
const VERSION: u8 = 3;
const SAFETY_MODE: u8 = 5;
const RUNTIME_EXCEPTION: u8 = 10;
/// The message source a controller gives its own messages (URCL's `-2`, the controller).
const SOURCE_CONTROLLER: i8 = -2;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SecondaryError {
    #[error("package of {size} bytes: expected at least the 5-byte header")]
    Undersized { size: usize },
    #[error("package of {size} bytes: more than the {max} a controller sends")]
    Oversized { size: usize, max: usize },
    #[error("robot message: {0}")]
    Body(String),
}

/// What a controller tells its secondary clients.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Version {
        name: String,
        major: u8,
        minor: u8,
        bugfix: i32,
        build: i32,
        date: String,
    },
    Text(String),
    /// The safety mode changed (RTDE's `safety_mode` numbering): the controller's message code
    /// and argument for why (`C207A0`: code 207, argument 0), 0 and 0 where the twin has no
    /// code for it.
    SafetyMode {
        code: i32,
        argument: i32,
        mode: u8,
    },
    /// The running program stopped: where, and why.
    RuntimeException {
        line: i32,
        column: i32,
        text: String,
    },
    /// A package this client does not read (robot state, other message types): its type.
    Other {
        package: u8,
        message: Option<u8>,
    },
}

impl Message {
    /// As a package, stamped `timestamp_us` (microseconds since the controller started).
    pub fn encode(&self, timestamp_us: u64) -> Vec<u8> {
        let mut body = Vec::new();
        let kind = match self {
            Message::Version {
                name,
                major,
                minor,
                bugfix,
                build,
                date,
            } => {
                let name = &name.as_bytes()[..name.len().min(127)];
                body.push(name.len() as u8);
                body.extend_from_slice(name);
                body.push(*major);
                body.push(*minor);
                body.extend_from_slice(&bugfix.to_be_bytes());
                body.extend_from_slice(&build.to_be_bytes());
                body.extend_from_slice(date.as_bytes());
                VERSION
            }
            Message::Text(text) => {
                body.extend_from_slice(text.as_bytes());
                TEXT
            }
            Message::SafetyMode {
                code,
                argument,
                mode,
            } => {
                body.extend_from_slice(&code.to_be_bytes());
                body.extend_from_slice(&argument.to_be_bytes());
                body.push(*mode);
                // Report data: its type (0, a uint32) and the datum, none here.
                body.extend_from_slice(&0u32.to_be_bytes());
                body.extend_from_slice(&0u32.to_be_bytes());
                SAFETY_MODE
            }
            Message::RuntimeException { line, column, text } => {
                body.extend_from_slice(&line.to_be_bytes());
                body.extend_from_slice(&column.to_be_bytes());
                body.extend_from_slice(text.as_bytes());
                RUNTIME_EXCEPTION
            }
            Message::Other { package, message } => {
                // Only so that every message has bytes: an empty package of its type.
                let mut out = 5u32.to_be_bytes().to_vec();
                out.push(*package);
                if let Some(m) = message {
                    out.push(*m);
                    out[..4].copy_from_slice(&6u32.to_be_bytes());
                }
                return out;
            }
        };
        body.truncate(MAX_PACKAGE - 15);
        let size = 5 + 8 + 1 + 1 + body.len();
        let mut out = Vec::with_capacity(size);
        out.extend_from_slice(&(size as u32).to_be_bytes());
        out.push(ROBOT_MESSAGE);
        out.extend_from_slice(&timestamp_us.to_be_bytes());
        out.push(SOURCE_CONTROLLER as u8);
        out.push(kind);
        out.extend_from_slice(&body);
        out
    }
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The first whole package in `buf`: the message and the bytes it took, `None` until all of it
/// has come. A length outside what a controller sends is an error: the stream is lost.
pub fn split_message(buf: &[u8]) -> Result<Option<(Message, usize)>, SecondaryError> {
    if buf.len() < 5 {
        return Ok(None);
    }
    let size = u32::from_be_bytes([buf[0], buf[1], buf[2], buf[3]]) as usize;
    if size < 5 {
        return Err(SecondaryError::Undersized { size });
    }
    if size > MAX_PACKAGE {
        return Err(SecondaryError::Oversized {
            size,
            max: MAX_PACKAGE,
        });
    }
    if buf.len() < size {
        return Ok(None);
    }
    let package = buf[4];
    let body = &buf[5..size];
    if package != ROBOT_MESSAGE {
        return Ok(Some((
            Message::Other {
                package,
                message: None,
            },
            size,
        )));
    }
    if body.len() < 10 {
        return Err(SecondaryError::Body(format!(
            "{} bytes: expected at least timestamp, source and type (10)",
            body.len()
        )));
    }
    let kind = body[9];
    let rest = &body[10..];
    let message = match kind {
        TEXT => Message::Text(text(rest)),
        SAFETY_MODE => {
            if rest.len() < 17 {
                return Err(SecondaryError::Body(format!(
                    "safety mode message of {} bytes: expected 17 (code, argument, mode, report type and data)",
                    rest.len()
                )));
            }
            Message::SafetyMode {
                code: i32::from_be_bytes([rest[0], rest[1], rest[2], rest[3]]),
                argument: i32::from_be_bytes([rest[4], rest[5], rest[6], rest[7]]),
                mode: rest[8],
            }
        }
        RUNTIME_EXCEPTION => {
            if rest.len() < 8 {
                return Err(SecondaryError::Body(format!(
                    "runtime exception of {} bytes: expected line and column (8) first",
                    rest.len()
                )));
            }
            Message::RuntimeException {
                line: i32::from_be_bytes([rest[0], rest[1], rest[2], rest[3]]),
                column: i32::from_be_bytes([rest[4], rest[5], rest[6], rest[7]]),
                text: text(&rest[8..]),
            }
        }
        VERSION => {
            let bad = || SecondaryError::Body("version message cut short".into());
            let n = *rest.first().ok_or_else(bad)? as usize;
            let fixed = 1 + n + 2 + 8;
            if rest.len() < fixed {
                return Err(bad());
            }
            let at = 1 + n;
            let i32_at =
                |k: usize| i32::from_be_bytes([rest[k], rest[k + 1], rest[k + 2], rest[k + 3]]);
            Message::Version {
                name: text(&rest[1..at]),
                major: rest[at],
                minor: rest[at + 1],
                bugfix: i32_at(at + 2),
                build: i32_at(at + 6),
                date: text(&rest[fixed..]),
            }
        }
        other => Message::Other {
            package,
            message: Some(other),
        },
    };
    Ok(Some((message, size)))
}

/// Why the script a client streams cannot be run: the connection's script is lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ScriptError {
    #[error("script text is not UTF-8")]
    NotUtf8,
    #[error("a program longer than {MAX_SCRIPT} bytes")]
    ProgramTooLong,
    #[error("a line longer than {MAX_SCRIPT} bytes")]
    LineTooLong,
}

/// Cuts the script text a client streams into what the controller runs: a `def` or `sec`
/// program once its `end` line (in column 1) has come, or one bare statement per line.
#[derive(Debug, Default)]
pub struct ScriptAssembler {
    pending: Vec<u8>,
    program: Option<String>,
}

impl ScriptAssembler {
    /// Takes more bytes; returns every script they complete, in order. Text that is not UTF-8,
    /// or a program longer than [`MAX_SCRIPT`], is an error (the connection's script is lost).
    pub fn push(&mut self, bytes: &[u8]) -> Result<Vec<String>, ScriptError> {
        self.pending.extend_from_slice(bytes);
        let mut scripts = Vec::new();
        while let Some(end) = self.pending.iter().position(|&b| b == b'\n') {
            let line: Vec<u8> = self.pending.drain(..=end).collect();
            let line = String::from_utf8(line).map_err(|_| ScriptError::NotUtf8)?;
            let line = line.trim_end_matches(['\n', '\r']);
            match &mut self.program {
                Some(program) => {
                    program.push_str(line);
                    program.push('\n');
                    if program.len() > MAX_SCRIPT {
                        self.program = None;
                        return Err(ScriptError::ProgramTooLong);
                    }
                    if line.trim_end() == "end" && !line.starts_with([' ', '\t']) {
                        scripts.extend(self.program.take());
                    }
                }
                None if line.starts_with("def ") || line.starts_with("sec ") => {
                    self.program = Some(format!("{line}\n"));
                }
                None if line.trim().is_empty() => {}
                None => scripts.push(line.to_string()),
            }
        }
        if self.pending.len() > MAX_SCRIPT {
            self.pending.clear();
            return Err(ScriptError::LineTooLong);
        }
        Ok(scripts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn messages_read_back_as_written() {
        let messages = [
            Message::Version {
                name: "URControl".into(),
                major: 3,
                minor: 15,
                bugfix: 8,
                build: 106339,
                date: "23-06-2023, 09:12:03".into(),
            },
            Message::Text("picked".into()),
            Message::RuntimeException {
                line: 3,
                column: 2,
                text: "unknown function servoj".into(),
            },
            Message::SafetyMode {
                code: 207,
                argument: 0,
                mode: 3,
            },
        ];
        let mut stream = Vec::new();
        for m in &messages {
            stream.extend(m.encode(12_345));
        }
        let mut at = 0;
        for m in &messages {
            let (got, used) = split_message(&stream[at..]).unwrap().expect("whole");
            assert_eq!(&got, m);
            at += used;
        }
        assert_eq!(at, stream.len());
        assert_eq!(split_message(&stream[..7]).unwrap(), None);
    }

    #[test]
    fn lengths_no_controller_sends_are_refused() {
        assert_eq!(
            split_message(&[0, 0, 0, 2, 20]),
            Err(SecondaryError::Undersized { size: 2 })
        );
        assert!(matches!(
            split_message(&[0x7f, 0, 0, 0, 20]),
            Err(SecondaryError::Oversized { .. })
        ));
        assert!(split_message(&[0, 0, 0, 8, 20, 1, 2, 3]).is_err());
    }

    #[test]
    fn scripts_are_cut_where_a_controller_runs_them() {
        let mut a = ScriptAssembler::default();
        assert_eq!(
            a.push(b"def p():\n  movej([0,0,0,0,0,0])\n").unwrap().len(),
            0
        );
        let got = a.push(b"  end_marker = 1\nend\nstopj(2)\n\n").unwrap();
        assert_eq!(got.len(), 2);
        assert!(got[0].starts_with("def p():") && got[0].ends_with("end\n"));
        assert_eq!(got[1], "stopj(2)");
        assert!(a.push(&[0xff, b'\n']).is_err());
    }

    proptest! {
        #[test]
        fn no_bytes_panic_the_readers(b in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = split_message(&b);
            let _ = ScriptAssembler::default().push(&b);
        }
    }
}
