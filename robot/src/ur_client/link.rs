//! One connection to a UR controller, shared by the arm and the gripper: the RTDE state stream
//! (read on its own thread), the secondary interface the programs go to (its robot messages
//! read on another), and the dashboard server, asked one line at a time. When any of them
//! drops, the link says so with the reason, and the next call connects again.

use super::config::UrConfig;
use crate::dashboard::{self, Command as DashboardCommand};
use crate::rtde::{ClientConfig, Incoming, RtdeClient, Value};
use crate::secondary::{Message, split_message};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The outputs the client asks RTDE for, in this order.
pub const OUTPUTS: [&str; 9] = [
    "timestamp",
    "actual_q",
    "actual_qd",
    "actual_TCP_pose",
    "robot_mode",
    "safety_mode",
    "runtime_state",
    "actual_digital_input_bits",
    "actual_digital_output_bits",
];

/// RTDE's `runtime_state` while a program runs.
pub const PLAYING: u32 = 2;

/// The controller's state as one RTDE package gave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Controller time, seconds since it started.
    pub timestamp_s: f64,
    pub q: [f64; 6],
    pub qd: [f64; 6],
    /// `p[x, y, z, rx, ry, rz]` of the controller's TCP in the base frame.
    pub tcp: [f64; 6],
    pub robot_mode: i32,
    pub safety_mode: i32,
    pub runtime_state: u32,
    pub digital_inputs: u64,
    pub digital_outputs: u64,
}

impl RobotState {
    fn from_values(v: &[Value]) -> Option<RobotState> {
        let double = |k: usize| match v.get(k) {
            Some(Value::Double(x)) => Some(*x),
            _ => None,
        };
        let six = |k: usize| match v.get(k) {
            Some(Value::Vector6d(x)) => Some(*x),
            _ => None,
        };
        let int = |k: usize| match v.get(k) {
            Some(Value::Int32(x)) => Some(*x),
            _ => None,
        };
        let bits = |k: usize| match v.get(k) {
            Some(Value::Uint64(x)) => Some(*x),
            _ => None,
        };
        Some(RobotState {
            timestamp_s: double(0)?,
            q: six(1)?,
            qd: six(2)?,
            tcp: six(3)?,
            robot_mode: int(4)?,
            safety_mode: int(5)?,
            runtime_state: match v.get(6) {
                Some(Value::Uint32(x)) => *x,
                _ => return None,
            },
            digital_inputs: bits(7)?,
            digital_outputs: bits(8)?,
        })
    }
}

/// Why the link is down, or a part of it could not be reached.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct LinkError(pub String);

#[derive(Debug, Default)]
struct Shared {
    latest: Option<(RobotState, Instant)>,
    /// Counts every state received, so a waiter can tell a new one from the last.
    received: u64,
    /// Runtime exceptions the controller reported, numbered from 1.
    exceptions: Vec<String>,
    /// Why the stream or the script connection ended, if it did.
    lost: Option<String>,
    /// Bumped on every (re)connection: a reader thread of an older one stops writing.
    generation: u64,
}

/// What the reader threads and the callers share: the latest state and what went wrong.
#[derive(Debug, Default)]
struct Signals {
    shared: Mutex<Shared>,
    changed: Condvar,
}

/// The connection to one controller.
#[derive(Debug)]
pub struct UrLink {
    pub config: UrConfig,
    signals: Arc<Signals>,
    /// The secondary interface, the programs' way in.
    script: Mutex<Option<TcpStream>>,
    /// The streams to shut down when the link is dropped or reconnected.
    streams: Mutex<Vec<TcpStream>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl UrLink {
    /// Connects to RTDE and the secondary interface and waits for the first state.
    pub fn connect(config: UrConfig) -> Result<Arc<UrLink>, LinkError> {
        config
            .validate()
            .map_err(|e| LinkError(format!("UR connection settings: {e}")))?;
        let link = Arc::new(UrLink {
            config,
            signals: Arc::default(),
            script: Mutex::new(None),
            streams: Mutex::new(Vec::new()),
        });
        link.open()?;
        Ok(link)
    }

    fn addr(&self, port: u16) -> Result<SocketAddr, LinkError> {
        (self.config.host.as_str(), port)
            .to_socket_addrs()
            .map_err(|e| LinkError(format!("cannot resolve {}: {e}", self.config.host)))?
            .next()
            .ok_or_else(|| LinkError(format!("{} resolves to no address", self.config.host)))
    }

    fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.config.connect_timeout_s)
    }

    /// Opens both connections and starts their readers.
    fn open(&self) -> Result<(), LinkError> {
        self.close_streams();
        let rtde_addr = self.addr(self.config.rtde_port)?;
        let script_addr = self.addr(self.config.secondary_port)?;
        let mut rtde = RtdeClient::connect(
            rtde_addr,
            &OUTPUTS,
            ClientConfig {
                frequency_hz: 125.0,
                timeout: self.timeout(),
            },
        )
        .map_err(|e| LinkError(e.to_string()))?;
        let script = TcpStream::connect_timeout(&script_addr, self.timeout())
            .map_err(|e| LinkError(format!("secondary interface at {script_addr}: {e}")))?;
        let _ = script.set_nodelay(true);
        let io =
            |e: std::io::Error| LinkError(format!("secondary interface at {script_addr}: {e}"));
        let script_reader = script.try_clone().map_err(io)?;
        {
            let mut streams = lock(&self.streams);
            streams.push(script.try_clone().map_err(io)?);
            if let Ok(s) = rtde.stream_handle() {
                streams.push(s);
            }
        }
        let generation = {
            let mut shared = lock(&self.signals.shared);
            shared.generation += 1;
            shared.lost = None;
            shared.latest = None;
            shared.generation
        };
        *lock(&self.script) = Some(script);
        let signals = Arc::clone(&self.signals);
        std::thread::Builder::new()
            .name("ur-rtde".into())
            .spawn(move || read_states(&signals, &mut rtde, generation))
            .map_err(|e| LinkError(format!("cannot start the RTDE reader: {e}")))?;
        let signals = Arc::clone(&self.signals);
        std::thread::Builder::new()
            .name("ur-secondary".into())
            .spawn(move || read_messages(&signals, script_reader, generation))
            .map_err(|e| LinkError(format!("cannot start the secondary reader: {e}")))?;
        self.wait_for_state(self.timeout())?;
        Ok(())
    }

    fn close_streams(&self) {
        for s in lock(&self.streams).drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
        *lock(&self.script) = None;
    }

    /// Waits for a state newer than any so far, at most `timeout` of wall time.
    fn wait_for_state(&self, timeout: Duration) -> Result<RobotState, LinkError> {
        let deadline = Instant::now() + timeout;
        let mut shared = lock(&self.signals.shared);
        let seen = shared.received;
        loop {
            if let Some(why) = &shared.lost {
                return Err(LinkError(why.clone()));
            }
            if shared.received > seen
                && let Some((state, _)) = shared.latest
            {
                return Ok(state);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(LinkError(format!(
                    "no robot state for {:.2} s",
                    timeout.as_secs_f64()
                )));
            }
            shared = self
                .signals
                .changed
                .wait_timeout(shared, left)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }

    /// The next state the controller streams; a silence longer than the configured one, or a
    /// dropped stream, is a lost link.
    pub fn next_state(&self) -> Result<RobotState, LinkError> {
        self.wait_for_state(Duration::from_secs_f64(self.config.state_silence_s))
    }

    /// The latest state, connecting again first if the link was lost.
    pub fn state(&self) -> Result<RobotState, LinkError> {
        self.ensure_connected()?;
        let shared = lock(&self.signals.shared);
        match shared.latest {
            Some((state, at))
                if at.elapsed().as_secs_f64() <= self.config.state_silence_s.max(0.05) =>
            {
                Ok(state)
            }
            _ => {
                drop(shared);
                self.next_state()
            }
        }
    }

    /// Why the link is down, if it is.
    pub fn lost(&self) -> Option<String> {
        lock(&self.signals.shared).lost.clone()
    }

    /// How many runtime exceptions the controller has reported so far.
    pub fn exceptions_seen(&self) -> usize {
        lock(&self.signals.shared).exceptions.len()
    }

    /// The first runtime exception after the first `seen`.
    pub fn exception_since(&self, seen: usize) -> Option<String> {
        lock(&self.signals.shared).exceptions.get(seen).cloned()
    }

    /// Connects again if the link was lost, trying as often as configured.
    pub fn ensure_connected(&self) -> Result<(), LinkError> {
        let Some(mut why) = self.lost() else {
            return Ok(());
        };
        for attempt in 0..self.config.reconnect_attempts {
            if attempt > 0 {
                std::thread::sleep(Duration::from_secs_f64(self.config.reconnect_interval_s));
            }
            match self.open() {
                Ok(()) => return Ok(()),
                Err(e) => why = e.0,
            }
        }
        Err(LinkError(format!(
            "{why} (and {} tries to connect again failed)",
            self.config.reconnect_attempts
        )))
    }

    /// Sends a script to the secondary interface.
    pub fn send_script(&self, script: &str) -> Result<(), LinkError> {
        let mut guard = lock(&self.script);
        let Some(stream) = guard.as_mut() else {
            return Err(LinkError("the secondary interface is not connected".into()));
        };
        stream
            .write_all(script.as_bytes())
            .and_then(|()| stream.flush())
            .map_err(|e| {
                let why = format!("cannot send the program: {e}");
                lock(&self.signals.shared).lost.get_or_insert(why.clone());
                LinkError(why)
            })
    }

    /// Sends one dashboard command on a connection of its own and returns the reply line.
    pub fn dashboard(&self, command: DashboardCommand) -> Result<String, LinkError> {
        let addr = self.addr(self.config.dashboard_port)?;
        let io = |e: std::io::Error| LinkError(format!("dashboard server at {addr}: {e}"));
        let stream = TcpStream::connect_timeout(&addr, self.timeout()).map_err(io)?;
        stream.set_read_timeout(Some(self.timeout())).map_err(io)?;
        let mut writer = stream.try_clone().map_err(io)?;
        let mut reader = BufReader::new(stream);
        let mut greeting = String::new();
        reader.read_line(&mut greeting).map_err(io)?;
        if !greeting.starts_with(dashboard::GREETING) {
            return Err(LinkError(format!(
                "dashboard server at {addr} greeted with {:?}, expected {:?}",
                greeting.trim_end(),
                dashboard::GREETING
            )));
        }
        writer.write_all(command.line().as_bytes()).map_err(io)?;
        let mut reply = String::new();
        reader.read_line(&mut reply).map_err(io)?;
        if reply.is_empty() {
            return Err(LinkError(format!(
                "dashboard server at {addr} closed the connection before replying"
            )));
        }
        let _ = writer.write_all(DashboardCommand::Quit.line().as_bytes());
        Ok(reply.trim_end().to_string())
    }
}

fn read_states(signals: &Signals, rtde: &mut RtdeClient, generation: u64) {
    loop {
        let incoming = rtde.receive_next();
        let mut shared = lock(&signals.shared);
        if shared.generation != generation {
            return;
        }
        match incoming {
            Ok(Incoming::State(values)) => match RobotState::from_values(&values) {
                Some(state) => {
                    shared.latest = Some((state, Instant::now()));
                    shared.received += 1;
                }
                None => {
                    shared.lost = Some("RTDE sent a state without the fields set up".into());
                    signals.changed.notify_all();
                    return;
                }
            },
            Ok(Incoming::Text { .. }) => {}
            Err(e) => {
                shared.lost.get_or_insert(e.to_string());
                signals.changed.notify_all();
                return;
            }
        }
        signals.changed.notify_all();
    }
}

fn read_messages(signals: &Signals, mut stream: TcpStream, generation: u64) {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    let why = loop {
        match stream.read(&mut chunk) {
            Ok(0) => break "the secondary interface closed the connection".to_string(),
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => break format!("secondary interface: {e}"),
        }
        loop {
            match split_message(&buf) {
                Ok(Some((message, used))) => {
                    buf.drain(..used);
                    if let Message::RuntimeException { line, column, text } = message {
                        let mut shared = lock(&signals.shared);
                        if shared.generation != generation {
                            return;
                        }
                        shared
                            .exceptions
                            .push(format!("line {line}:{column}: {text}"));
                        signals.changed.notify_all();
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    let mut shared = lock(&signals.shared);
                    if shared.generation == generation {
                        shared
                            .lost
                            .get_or_insert(format!("secondary interface: {e}"));
                        signals.changed.notify_all();
                    }
                    return;
                }
            }
        }
    };
    let mut shared = lock(&signals.shared);
    if shared.generation == generation {
        shared.lost.get_or_insert(why);
        signals.changed.notify_all();
    }
}

impl Drop for UrLink {
    fn drop(&mut self) {
        lock(&self.signals.shared).generation += 1;
        self.close_streams();
    }
}
