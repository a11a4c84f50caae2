//! The client side of RTDE over TCP: the handshake a CB3 expects (protocol 2, the controller's
//! version, the output recipe, start), then the controller's state as it streams it. What the
//! UR backend reads the arm's joints, TCP and modes from.

use super::{Command, Recipe, Reply, Request, RtdeError, Value, split_packet};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("RTDE at {addr}: cannot {action}: {source}")]
    Io {
        addr: SocketAddr,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("RTDE at {addr}: {source}")]
    Protocol {
        addr: SocketAddr,
        #[source]
        source: RtdeError,
    },
    #[error("RTDE at {addr}: {reason}")]
    Refused { addr: SocketAddr, reason: String },
    #[error("RTDE at {addr}: the controller closed the connection")]
    Closed { addr: SocketAddr },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClientConfig {
    /// How often the controller should send its state, Hz (a CB3 streams at most 125).
    pub frequency_hz: f64,
    /// How long a connect or a read may wait before the link counts as lost.
    pub timeout: Duration,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            frequency_hz: 125.0,
            timeout: Duration::from_millis(500),
        }
    }
}

/// What the controller sent once streaming.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// The outputs, in the recipe's order.
    State(Vec<Value>),
    /// A text message (level 0 exception, 1 error, 2 warning, 3 info).
    Text { message: String, level: u8 },
}

#[derive(Debug)]
pub struct RtdeClient {
    addr: SocketAddr,
    stream: TcpStream,
    buf: Vec<u8>,
    /// The controller's version: major, minor, bugfix, build.
    pub version: [u32; 4],
    pub recipe: Recipe,
}

impl RtdeClient {
    /// Connects, negotiates protocol 2, reads the controller's version, sets up `outputs` and
    /// starts the stream.
    pub fn connect(
        addr: SocketAddr,
        outputs: &[&str],
        config: ClientConfig,
    ) -> Result<RtdeClient, ClientError> {
        let io = |action: &'static str| {
            move |source| ClientError::Io {
                addr,
                action,
                source,
            }
        };
        let stream = TcpStream::connect_timeout(&addr, config.timeout).map_err(io("connect"))?;
        stream.set_nodelay(true).map_err(io("set TCP_NODELAY"))?;
        stream
            .set_read_timeout(Some(config.timeout))
            .map_err(io("set a read timeout"))?;
        let mut client = RtdeClient {
            addr,
            stream,
            buf: Vec::new(),
            version: [0; 4],
            recipe: Recipe {
                id: 0,
                names: Vec::new(),
                types: Vec::new(),
            },
        };
        match client.ask(&Request::ProtocolVersion(2))? {
            Reply::ProtocolVersion { accepted: true } => {}
            other => return Err(client.refused(format!("protocol 2 not accepted: {other:?}"))),
        }
        match client.ask(&Request::UrcontrolVersion)? {
            Reply::UrcontrolVersion {
                major,
                minor,
                bugfix,
                build,
            } => client.version = [major, minor, bugfix, build],
            other => return Err(client.refused(format!("no version: {other:?}"))),
        }
        let names: Vec<String> = outputs.iter().map(|s| s.to_string()).collect();
        let setup = Request::SetupOutputs {
            frequency_hz: config.frequency_hz,
            names: names.clone(),
        };
        client.recipe = match client.ask(&setup)? {
            Reply::Setup { recipe_id, types } => Recipe::from_reply(recipe_id, &names, &types)
                .map_err(|source| ClientError::Protocol { addr, source })?,
            other => return Err(client.refused(format!("no output recipe: {other:?}"))),
        };
        match client.ask(&Request::Start)? {
            Reply::Start { accepted: true } => {}
            other => return Err(client.refused(format!("the stream did not start: {other:?}"))),
        }
        Ok(client)
    }

    fn refused(&self, reason: String) -> ClientError {
        ClientError::Refused {
            addr: self.addr,
            reason,
        }
    }

    fn send(&mut self, request: &Request) -> Result<(), ClientError> {
        let addr = self.addr;
        let bytes = request
            .encode()
            .map_err(|source| ClientError::Protocol { addr, source })?;
        self.stream
            .write_all(&bytes)
            .map_err(|source| ClientError::Io {
                addr,
                action: "send",
                source,
            })
    }

    /// The next whole packet, decoded as a reply.
    fn receive(&mut self) -> Result<Reply, ClientError> {
        let addr = self.addr;
        loop {
            if let Some(packet) =
                split_packet(&self.buf).map_err(|source| ClientError::Protocol { addr, source })?
            {
                let reply = Reply::decode(packet.command, packet.payload)
                    .map_err(|source| ClientError::Protocol { addr, source })?;
                let used = packet.length;
                self.buf.drain(..used);
                return Ok(reply);
            }
            let mut chunk = [0u8; 4096];
            match self.stream.read(&mut chunk) {
                Ok(0) => return Err(ClientError::Closed { addr }),
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
                Err(source) => {
                    return Err(ClientError::Io {
                        addr,
                        action: "read the controller's state",
                        source,
                    });
                }
            }
        }
    }

    /// Sends `request` and reads its reply; text messages before it are passed over, as
    /// controllers send them at any time.
    fn ask(&mut self, request: &Request) -> Result<Reply, ClientError> {
        self.send(request)?;
        let expected = request.command();
        loop {
            let reply = self.receive()?;
            let command = reply.command();
            let matches = command == expected
                || (expected == Command::SetupInputs && command == Command::SetupOutputs);
            match reply {
                Reply::Text { .. } => continue,
                _ if matches => return Ok(reply),
                other => {
                    return Err(
                        self.refused(format!("expected a reply to {expected:?}, got {other:?}"))
                    );
                }
            }
        }
    }

    /// The next state or message the controller streams.
    pub fn receive_next(&mut self) -> Result<Incoming, ClientError> {
        match self.receive()? {
            Reply::Data { recipe_id, payload } if recipe_id == self.recipe.id => self
                .recipe
                .unpack(&payload)
                .map(Incoming::State)
                .map_err(|source| ClientError::Protocol {
                    addr: self.addr,
                    source,
                }),
            Reply::Text { message, level, .. } => Ok(Incoming::Text { message, level }),
            other => Err(self.refused(format!("unexpected while streaming: {other:?}"))),
        }
    }

    /// Another handle on the connection, to shut it down from elsewhere (a reader blocked on
    /// it then returns).
    pub fn stream_handle(&self) -> std::io::Result<TcpStream> {
        self.stream.try_clone()
    }

    /// A field of a state, by its output name.
    pub fn field<'v>(&self, state: &'v [Value], name: &str) -> Option<&'v Value> {
        self.recipe
            .names
            .iter()
            .position(|n| n == name)
            .and_then(|k| state.get(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rtde::{FieldType, output_type};
    use std::net::TcpListener;

    /// A controller of version 3.15 that answers the handshake from the codec, then streams
    /// `states` data packages, with a text message among them, and hangs up.
    fn controller(states: usize, answer_types: fn(&[String]) -> Vec<String>) -> SocketAddr {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
        let addr = listener.local_addr().expect("addr");
        std::thread::spawn(move || {
            let (mut s, _) = listener.accept().expect("accept");
            let mut buf = Vec::new();
            let mut recipe = None;
            loop {
                let mut chunk = [0u8; 1024];
                let n = s.read(&mut chunk).unwrap_or(0);
                if n == 0 {
                    return;
                }
                buf.extend_from_slice(&chunk[..n]);
                while let Ok(Some(p)) = split_packet(&buf) {
                    let (command, used) = (p.command, p.length);
                    let request = Request::decode(command, p.payload).expect("a request");
                    buf.drain(..used);
                    let reply = match request {
                        Request::ProtocolVersion(v) => Reply::ProtocolVersion { accepted: v == 2 },
                        Request::UrcontrolVersion => Reply::UrcontrolVersion {
                            major: 3,
                            minor: 15,
                            bugfix: 7,
                            build: 1,
                        },
                        Request::SetupOutputs { names, .. } => {
                            let types = answer_types(&names);
                            recipe = Recipe::from_reply(1, &names, &types).ok();
                            Reply::Setup {
                                recipe_id: 1,
                                types,
                            }
                        }
                        Request::Start => Reply::Start { accepted: true },
                        _ => return,
                    };
                    let _ = s.write_all(&reply.encode_as(command).expect("encodes"));
                    if command == Command::Start {
                        let recipe = recipe.clone().expect("set up");
                        for k in 0..states {
                            if k == 1 {
                                let text = Reply::Text {
                                    message: "hello".into(),
                                    source: "twin".into(),
                                    level: 3,
                                };
                                let _ = s.write_all(&text.encode().expect("text"));
                            }
                            let values = vec![
                                Value::Double(k as f64 * 0.008),
                                Value::Vector6d([k as f64; 6]),
                                Value::Int32(7),
                            ];
                            let payload = recipe.pack(&values).expect("packs");
                            let data = Reply::Data {
                                recipe_id: 1,
                                payload,
                            };
                            let _ = s.write_all(&data.encode().expect("data"));
                        }
                        return;
                    }
                }
            }
        });
        addr
    }

    fn known(names: &[String]) -> Vec<String> {
        names
            .iter()
            .map(|n| {
                output_type(n)
                    .map_or("NOT_FOUND", FieldType::name)
                    .to_string()
            })
            .collect()
    }

    #[test]
    fn the_state_streams_after_the_handshake_until_the_controller_hangs_up() {
        let addr = controller(3, known);
        let mut client = RtdeClient::connect(
            addr,
            &["timestamp", "actual_q", "robot_mode"],
            ClientConfig::default(),
        )
        .expect("connects");
        assert_eq!(client.version, [3, 15, 7, 1]);
        let mut states = Vec::new();
        let mut texts = 0;
        loop {
            match client.receive_next() {
                Ok(Incoming::State(s)) => states.push(s),
                Ok(Incoming::Text { message, .. }) => {
                    assert_eq!(message, "hello");
                    texts += 1;
                }
                Err(ClientError::Closed { .. }) => break,
                Err(e) => panic!("{e}"),
            }
        }
        assert_eq!((states.len(), texts), (3, 1));
        assert_eq!(
            client.field(&states[2], "actual_q"),
            Some(&Value::Vector6d([2.0; 6]))
        );
        assert_eq!(
            client.field(&states[0], "robot_mode"),
            Some(&Value::Int32(7))
        );
    }

    #[test]
    fn an_output_the_controller_lacks_is_refused_by_name() {
        let addr = controller(0, known);
        let err = RtdeClient::connect(
            addr,
            &["timestamp", "actual_wishes", "robot_mode"],
            ClientConfig::default(),
        )
        .expect_err("refused");
        assert!(err.to_string().contains("actual_wishes"), "{err}");
    }

    #[test]
    fn a_silent_controller_times_out_instead_of_hanging() {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
        let addr = listener.local_addr().expect("addr");
        // The controller accepts and says nothing until the client has given up: held by the
        // client's answer, not by a pause a loaded machine could outlast before it connects.
        let (given_up, wait_for_it) = std::sync::mpsc::channel::<()>();
        let hold = std::thread::spawn(move || {
            let accepted = listener.accept();
            let _ = wait_for_it.recv();
            drop(accepted);
        });
        let config = ClientConfig {
            timeout: Duration::from_millis(100),
            ..ClientConfig::default()
        };
        let err = RtdeClient::connect(addr, &["timestamp"], config).expect_err("times out");
        let _ = given_up.send(());
        assert!(matches!(err, ClientError::Io { .. }), "{err}");
        let _ = hold.join();
    }
}
