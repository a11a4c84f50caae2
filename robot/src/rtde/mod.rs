//! UR's Real-Time Data Exchange protocol (port 30004, protocol version 2) as bytes: the packet
//! header, every command's payload in both directions, the field types and the table of output
//! names a CB3 controller knows, and data packages packed and unpacked by a recipe. Both the
//! client that drives a real controller and the twin that serves the protocol use this one
//! codec; it never panics on what the network gives it.
//!
//! - `mod.rs`: packets and their framing;
//! - `fields.rs`: field types, values, the name table and recipes;
//! - `client.rs`: the handshake and the state stream over TCP, as the UR backend reads them.

pub mod client;
mod fields;

pub use client::{ClientConfig, ClientError, Incoming, RtdeClient};
pub use fields::{FieldType, Recipe, Value, output_type};

/// The largest packet either side sends (a CB3's full output list is about 1.2 kB); a header
/// claiming more is a broken or hostile peer, not a packet to wait for.
pub const MAX_PACKET: usize = 8192;
const HEADER: usize = 3;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RtdeError {
    #[error("a packet's size field says {size} bytes, less than its 3-byte header")]
    Undersized { size: usize },
    #[error("a packet's size field says {size} bytes, more than the {max} any RTDE peer sends")]
    Oversized { size: usize, max: usize },
    #[error("unknown RTDE command byte {0:#04x}")]
    UnknownCommand(u8),
    #[error("{command:?} payload: {reason}")]
    Payload { command: Command, reason: String },
}

/// The command byte of a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    RequestProtocolVersion,
    GetUrcontrolVersion,
    TextMessage,
    DataPackage,
    SetupOutputs,
    SetupInputs,
    Start,
    Pause,
}

impl Command {
    pub fn byte(self) -> u8 {
        match self {
            Command::RequestProtocolVersion => b'V',
            Command::GetUrcontrolVersion => b'v',
            Command::TextMessage => b'M',
            Command::DataPackage => b'U',
            Command::SetupOutputs => b'O',
            Command::SetupInputs => b'I',
            Command::Start => b'S',
            Command::Pause => b'P',
        }
    }

    pub fn from_byte(b: u8) -> Result<Command, RtdeError> {
        Ok(match b {
            b'V' => Command::RequestProtocolVersion,
            b'v' => Command::GetUrcontrolVersion,
            b'M' => Command::TextMessage,
            b'U' => Command::DataPackage,
            b'O' => Command::SetupOutputs,
            b'I' => Command::SetupInputs,
            b'S' => Command::Start,
            b'P' => Command::Pause,
            other => return Err(RtdeError::UnknownCommand(other)),
        })
    }
}

/// One whole packet, as it lies in a buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet<'a> {
    pub command: Command,
    pub payload: &'a [u8],
    /// Bytes it takes, header included.
    pub length: usize,
}

/// The whole packet at the front of `buf`; `None` while more bytes are needed.
pub fn split_packet(buf: &[u8]) -> Result<Option<Packet<'_>>, RtdeError> {
    if buf.len() < HEADER {
        return Ok(None);
    }
    let size = usize::from(u16::from_be_bytes([buf[0], buf[1]]));
    if size < HEADER {
        return Err(RtdeError::Undersized { size });
    }
    if size > MAX_PACKET {
        return Err(RtdeError::Oversized {
            size,
            max: MAX_PACKET,
        });
    }
    let command = Command::from_byte(buf[2])?;
    if buf.len() < size {
        return Ok(None);
    }
    Ok(Some(Packet {
        command,
        payload: &buf[HEADER..size],
        length: size,
    }))
}

/// `payload` behind its header.
pub fn frame(command: Command, payload: &[u8]) -> Result<Vec<u8>, RtdeError> {
    let size = payload.len() + HEADER;
    if size > MAX_PACKET {
        return Err(RtdeError::Oversized {
            size,
            max: MAX_PACKET,
        });
    }
    let mut out = Vec::with_capacity(size);
    out.extend_from_slice(&(size as u16).to_be_bytes());
    out.push(command.byte());
    out.extend_from_slice(payload);
    Ok(out)
}

/// What a client sends.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    ProtocolVersion(u16),
    UrcontrolVersion,
    /// Output names at a frequency, Hz.
    SetupOutputs {
        frequency_hz: f64,
        names: Vec<String>,
    },
    SetupInputs {
        names: Vec<String>,
    },
    Start,
    Pause,
    /// Inputs, packed by the input recipe.
    Data {
        recipe_id: u8,
        payload: Vec<u8>,
    },
}

/// What a controller sends.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    ProtocolVersion {
        accepted: bool,
    },
    UrcontrolVersion {
        major: u32,
        minor: u32,
        bugfix: u32,
        build: u32,
    },
    /// A recipe's id and each field's type name (`NOT_FOUND` for a name it does not know).
    Setup {
        recipe_id: u8,
        types: Vec<String>,
    },
    Start {
        accepted: bool,
    },
    Pause {
        accepted: bool,
    },
    /// Outputs, packed by the output recipe.
    Data {
        recipe_id: u8,
        payload: Vec<u8>,
    },
    Text {
        message: String,
        source: String,
        level: u8,
    },
}

fn bad(command: Command, reason: impl Into<String>) -> RtdeError {
    RtdeError::Payload {
        command,
        reason: reason.into(),
    }
}

/// Comma-separated names, as clients write them: the empty token a trailing comma leaves
/// (ur_rtde ends every list with one) is no name.
pub fn split_names(text: &str) -> Vec<String> {
    text.split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .map(String::from)
        .collect()
}

fn text(command: Command, bytes: &[u8]) -> Result<String, RtdeError> {
    String::from_utf8(bytes.to_vec()).map_err(|_| bad(command, "names that are not UTF-8"))
}

fn one_byte(command: Command, payload: &[u8]) -> Result<u8, RtdeError> {
    match payload {
        [b] => Ok(*b),
        other => Err(bad(
            command,
            format!("expected 1 byte, got {}", other.len()),
        )),
    }
}

impl Request {
    pub fn command(&self) -> Command {
        match self {
            Request::ProtocolVersion(_) => Command::RequestProtocolVersion,
            Request::UrcontrolVersion => Command::GetUrcontrolVersion,
            Request::SetupOutputs { .. } => Command::SetupOutputs,
            Request::SetupInputs { .. } => Command::SetupInputs,
            Request::Start => Command::Start,
            Request::Pause => Command::Pause,
            Request::Data { .. } => Command::DataPackage,
        }
    }

    pub fn encode(&self) -> Result<Vec<u8>, RtdeError> {
        let payload = match self {
            Request::ProtocolVersion(v) => v.to_be_bytes().to_vec(),
            Request::UrcontrolVersion | Request::Start | Request::Pause => Vec::new(),
            Request::SetupOutputs {
                frequency_hz,
                names,
            } => {
                let mut p = frequency_hz.to_be_bytes().to_vec();
                p.extend_from_slice(names.join(",").as_bytes());
                p
            }
            Request::SetupInputs { names } => names.join(",").into_bytes(),
            Request::Data { recipe_id, payload } => {
                let mut p = vec![*recipe_id];
                p.extend_from_slice(payload);
                p
            }
        };
        frame(self.command(), &payload)
    }

    /// A request's payload, as a controller reads it.
    pub fn decode(command: Command, payload: &[u8]) -> Result<Request, RtdeError> {
        Ok(match command {
            Command::RequestProtocolVersion => match payload {
                [a, b] => Request::ProtocolVersion(u16::from_be_bytes([*a, *b])),
                other => {
                    return Err(bad(
                        command,
                        format!("expected 2 bytes, got {}", other.len()),
                    ));
                }
            },
            Command::GetUrcontrolVersion => Request::UrcontrolVersion,
            Command::Start => Request::Start,
            Command::Pause => Request::Pause,
            Command::SetupOutputs => {
                let Some((frequency, names)) = payload.split_first_chunk::<8>() else {
                    return Err(bad(
                        command,
                        "expected a frequency (8 bytes) before the names",
                    ));
                };
                let frequency_hz = f64::from_be_bytes(*frequency);
                if !frequency_hz.is_finite() || frequency_hz <= 0.0 {
                    return Err(bad(command, format!("frequency {frequency_hz} Hz")));
                }
                Request::SetupOutputs {
                    frequency_hz,
                    names: split_names(&text(command, names)?),
                }
            }
            Command::SetupInputs => Request::SetupInputs {
                names: split_names(&text(command, payload)?),
            },
            Command::DataPackage => match payload.split_first() {
                Some((id, rest)) => Request::Data {
                    recipe_id: *id,
                    payload: rest.to_vec(),
                },
                None => return Err(bad(command, "no recipe id")),
            },
            Command::TextMessage => return Err(bad(command, "a client does not send text")),
        })
    }
}

impl Reply {
    pub fn command(&self) -> Command {
        match self {
            Reply::ProtocolVersion { .. } => Command::RequestProtocolVersion,
            Reply::UrcontrolVersion { .. } => Command::GetUrcontrolVersion,
            // The reply to an input setup is framed as one, and the same shape as an output's.
            Reply::Setup { .. } => Command::SetupOutputs,
            Reply::Start { .. } => Command::Start,
            Reply::Pause { .. } => Command::Pause,
            Reply::Data { .. } => Command::DataPackage,
            Reply::Text { .. } => Command::TextMessage,
        }
    }

    /// Framed under `command` (a setup reply answers 'O' or 'I').
    pub fn encode_as(&self, command: Command) -> Result<Vec<u8>, RtdeError> {
        let payload = match self {
            Reply::ProtocolVersion { accepted }
            | Reply::Start { accepted }
            | Reply::Pause { accepted } => vec![u8::from(*accepted)],
            Reply::UrcontrolVersion {
                major,
                minor,
                bugfix,
                build,
            } => [major, minor, bugfix, build]
                .iter()
                .flat_map(|v| v.to_be_bytes())
                .collect(),
            Reply::Setup { recipe_id, types } => {
                let mut p = vec![*recipe_id];
                p.extend_from_slice(types.join(",").as_bytes());
                p
            }
            Reply::Data { recipe_id, payload } => {
                let mut p = vec![*recipe_id];
                p.extend_from_slice(payload);
                p
            }
            Reply::Text {
                message,
                source,
                level,
            } => {
                let clip =
                    |s: &str| -> Vec<u8> { s.as_bytes().iter().take(255).copied().collect() };
                let (m, s) = (clip(message), clip(source));
                let mut p = vec![m.len() as u8];
                p.extend_from_slice(&m);
                p.push(s.len() as u8);
                p.extend_from_slice(&s);
                p.push(*level);
                p
            }
        };
        frame(command, &payload)
    }

    pub fn encode(&self) -> Result<Vec<u8>, RtdeError> {
        self.encode_as(self.command())
    }

    /// A reply's payload, as a client reads it.
    pub fn decode(command: Command, payload: &[u8]) -> Result<Reply, RtdeError> {
        Ok(match command {
            Command::RequestProtocolVersion => Reply::ProtocolVersion {
                accepted: one_byte(command, payload)? != 0,
            },
            Command::Start => Reply::Start {
                accepted: one_byte(command, payload)? != 0,
            },
            Command::Pause => Reply::Pause {
                accepted: one_byte(command, payload)? != 0,
            },
            Command::GetUrcontrolVersion => {
                if payload.len() != 16 {
                    return Err(bad(
                        command,
                        format!("expected 16 bytes, got {}", payload.len()),
                    ));
                }
                let word = |k: usize| {
                    u32::from_be_bytes([
                        payload[4 * k],
                        payload[4 * k + 1],
                        payload[4 * k + 2],
                        payload[4 * k + 3],
                    ])
                };
                Reply::UrcontrolVersion {
                    major: word(0),
                    minor: word(1),
                    bugfix: word(2),
                    build: word(3),
                }
            }
            Command::SetupOutputs | Command::SetupInputs => match payload.split_first() {
                Some((id, rest)) => Reply::Setup {
                    recipe_id: *id,
                    types: split_names(&text(command, rest)?),
                },
                None => return Err(bad(command, "no recipe id")),
            },
            Command::DataPackage => match payload.split_first() {
                Some((id, rest)) => Reply::Data {
                    recipe_id: *id,
                    payload: rest.to_vec(),
                },
                None => return Err(bad(command, "no recipe id")),
            },
            Command::TextMessage => {
                let mut at = 0;
                let mut take = |n: usize| -> Result<&[u8], RtdeError> {
                    let part = payload
                        .get(at..at + n)
                        .ok_or_else(|| bad(command, "shorter than its lengths say"))?;
                    at += n;
                    Ok(part)
                };
                let m_len = usize::from(take(1)?[0]);
                let message = String::from_utf8_lossy(take(m_len)?).into_owned();
                let s_len = usize::from(take(1)?[0]);
                let source = String::from_utf8_lossy(take(s_len)?).into_owned();
                let level = take(1)?[0];
                Reply::Text {
                    message,
                    source,
                    level,
                }
            }
        })
    }
}

#[cfg(test)]
mod tests;
