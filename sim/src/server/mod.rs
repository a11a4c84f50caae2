//! The twin as a UR controller on the network: the primary and secondary interfaces (URScript
//! programs), the real-time interface (its state packet at 125 Hz, URScript), RTDE (state at
//! 125 Hz, inputs), the read-only variants of the first three, and the dashboard server over
//! the simulated UR10, and the twin's Xtion on a port of its own, so that a cell in another process, or any client written for a
//! real CB3, drives the twin as it would the robot. Each connection is served on its own
//! thread; a client that sends what cannot be read loses its connection, the others go on.

pub mod camera;
pub mod controller;
pub mod dashboard;
mod incoming;
pub mod realtime;
pub mod registers;
pub mod rtde;
pub mod script_host;
pub mod secondary;

use crate::camera::XtionSim;
use crate::world::SharedWorld;
use controller::{Controller, Shared};
use serde::{Deserialize, Serialize};
use std::net::{IpAddr, Ipv4Addr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
use twinpick_robot::controller_model::ControllerModel;
use twinpick_robot::ur_client::GripperIo;

/// Where the twin listens and how it runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServerConfig {
    /// Loopback unless told otherwise: the twin takes programs from anyone who can reach it.
    pub listen: IpAddr,
    /// Added to every port (30001-30004, 30011-30013, 29999 and the camera's 30100), so that
    /// several twins can share a machine; `None` picks free ports.
    pub port_offset: Option<u16>,
    /// Sim seconds per wall second (1: real time, as a controller); `None`: as fast as the
    /// world steps.
    pub speed: Option<f64>,
    /// Whether the arm starts powered on with its brakes released (a real one boots off).
    pub powered_on: bool,
    /// Which I/O the gripper is wired to: the client's defaults.
    pub gripper: GripperIo,
    /// The folder the dashboard's `load` reads URScript programs from (`load pick.urp` finds
    /// `pick.urp` or `pick.script` there); none: `load` finds nothing.
    pub programs: Option<std::path::PathBuf>,
    /// What the dashboard's `get serial number` answers (digits, as a controller's).
    pub serial_number: String,
    /// The controller the twin stands for (a CB3 3.15 with a UR10, or an e-Series 5.11 with a
    /// UR10e): the world's arm must be that arm.
    pub controller: ControllerModel,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            listen: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port_offset: Some(0),
            speed: Some(1.0),
            powered_on: true,
            gripper: GripperIo::default(),
            programs: None,
            serial_number: "20183000001".into(),
            controller: ControllerModel::Cb3,
        }
    }
}

/// Refuses a world whose arm is not the controller's: its TCP must be where that arm's
/// kinematics put it, or every pose a client sends would be reached somewhere else.
fn check_arm(world: &SharedWorld, model: ControllerModel) -> Result<(), ServerError> {
    let w = crate::world::lock(world);
    let q = w.joint_positions();
    let expected = twinpick_robot::ur::forward(&model.motion_model().params, &q)
        * crate::backend::tool0_from_tcp(&w);
    let off = (expected.translation.vector - w.tcp_pose().translation.vector).norm();
    if off > 1e-4 {
        return Err(ServerError::Setting {
            field: "controller",
            reason: format!(
                "the world's arm is not the {} a {} controller drives: its TCP is {:.1} mm from where that arm's kinematics put it (give the scene that arm's URDF, or serve the other controller)",
                model.robot_model(),
                model.name(),
                off * 1e3,
            ),
        });
    }
    Ok(())
}

/// `scene` as the twin of `model` serves it: the shipped UR10 becomes the shipped UR10e for an
/// e-Series, and the physics steps at the controller's own period when the scene keeps the
/// default step (1/240 s; an e-Series' 2 ms), so that every control period has a step.
pub fn scene_for(mut scene: crate::scene::Scene, model: ControllerModel) -> crate::scene::Scene {
    let shipped_ur10 = crate::scene::assets_dir().join("ur10/ur10.urdf");
    if model == ControllerModel::ESeries {
        if scene.robot.urdf == shipped_ur10 {
            scene.robot.urdf = crate::scene::assets_dir().join("ur10e/ur10e.urdf");
        }
        if scene.world.time_step_s == crate::scene::WorldConfig::default().time_step_s {
            scene.world.time_step_s = model.control_period_s();
        }
    }
    scene
}

/// The ports a stock controller uses, and the camera's.
pub const PRIMARY_PORT: u16 = 30001;
pub const SECONDARY_PORT: u16 = 30002;
pub const REALTIME_PORT: u16 = 30003;
pub const RTDE_PORT: u16 = 30004;
/// The read-only variants of the primary, secondary and real-time interfaces.
pub const PRIMARY_READ_ONLY_PORT: u16 = 30011;
pub const SECONDARY_READ_ONLY_PORT: u16 = 30012;
pub const REALTIME_READ_ONLY_PORT: u16 = 30013;
pub const DASHBOARD_PORT: u16 = 29999;
pub const CAMERA_PORT: u16 = 30100;

/// Every port the twin listens on (before the offset).
pub const ALL_PORTS: [u16; 9] = [
    PRIMARY_PORT,
    SECONDARY_PORT,
    REALTIME_PORT,
    RTDE_PORT,
    PRIMARY_READ_ONLY_PORT,
    SECONDARY_READ_ONLY_PORT,
    REALTIME_READ_ONLY_PORT,
    DASHBOARD_PORT,
    CAMERA_PORT,
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ports {
    pub primary: u16,
    pub secondary: u16,
    pub realtime: u16,
    pub rtde: u16,
    pub primary_read_only: u16,
    pub secondary_read_only: u16,
    pub realtime_read_only: u16,
    pub dashboard: u16,
    pub camera: u16,
}

#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        addr: SocketAddr,
        #[source]
        source: std::io::Error,
    },
    #[error("server setting {field}: {reason}")]
    Setting { field: &'static str, reason: String },
    #[error("the twin's camera: {0}")]
    Camera(String),
}

#[derive(Clone, Copy)]
enum Interface {
    /// The primary and secondary interfaces, which the twin serves alike; whether scripts run.
    Messages {
        runs_scripts: bool,
    },
    Realtime {
        runs_scripts: bool,
    },
    Rtde,
    Dashboard,
    Camera,
}

/// A running twin server; dropping it stops it.
#[derive(Debug)]
pub struct TwinServer {
    shared: Arc<Shared>,
    pub ports: Ports,
    pub listen: IpAddr,
    threads: Vec<JoinHandle<()>>,
    /// Every connection open now, to cut them (a fault test, or stopping).
    connections: Arc<Mutex<Vec<(u64, TcpStream)>>>,
}

impl TwinServer {
    /// Serves `world` as configured; returns once every port listens.
    pub fn start(world: SharedWorld, config: &ServerConfig) -> Result<TwinServer, ServerError> {
        if let Some(s) = config.speed
            && !(s.is_finite() && s > 0.0)
        {
            return Err(ServerError::Setting {
                field: "speed",
                reason: format!("expected sim seconds per wall second above 0, got {s}"),
            });
        }
        let camera =
            XtionSim::new(world.clone()).map_err(|e| ServerError::Camera(e.to_string()))?;
        if !config.serial_number.bytes().all(|b| b.is_ascii_digit())
            || config.serial_number.is_empty()
        {
            return Err(ServerError::Setting {
                field: "serial_number",
                reason: format!(
                    "expected digits, as a controller's (clients check), got {:?}",
                    config.serial_number
                ),
            });
        }
        if let Some(dir) = &config.programs
            && !dir.is_dir()
        {
            return Err(ServerError::Setting {
                field: "programs",
                reason: format!("{} is not a folder", dir.display()),
            });
        }
        check_arm(&world, config.controller)?;
        let mut controller = Controller::new(
            world,
            config.gripper.clone(),
            config.powered_on,
            config.controller,
        );
        controller.programs_dir = config.programs.clone();
        let shared = Arc::new(Shared {
            snapshot: Mutex::new(controller.snapshot()),
            controller: Mutex::new(controller),
            stepped: Condvar::new(),
            stopping: AtomicBool::new(false),
            taps: Mutex::new(Vec::new()),
            rtde_inputs: Mutex::new(std::collections::HashMap::new()),
            serial_number: config.serial_number.clone(),
            controller_model: config.controller,
        });
        let bind = |port: u16| -> Result<TcpListener, ServerError> {
            let port = match config.port_offset {
                Some(offset) => port.checked_add(offset).ok_or(ServerError::Setting {
                    field: "port_offset",
                    reason: format!("{port} + {offset} is past the last port"),
                })?,
                None => 0,
            };
            let addr = SocketAddr::new(config.listen, port);
            let listener =
                TcpListener::bind(addr).map_err(|source| ServerError::Listen { addr, source })?;
            listener
                .set_nonblocking(true)
                .map_err(|source| ServerError::Listen { addr, source })?;
            Ok(listener)
        };
        let runs = Interface::Messages { runs_scripts: true };
        let reads = Interface::Messages {
            runs_scripts: false,
        };
        let listeners = [
            (runs, bind(PRIMARY_PORT)?),
            (runs, bind(SECONDARY_PORT)?),
            (
                Interface::Realtime { runs_scripts: true },
                bind(REALTIME_PORT)?,
            ),
            (Interface::Rtde, bind(RTDE_PORT)?),
            (reads, bind(PRIMARY_READ_ONLY_PORT)?),
            (reads, bind(SECONDARY_READ_ONLY_PORT)?),
            (
                Interface::Realtime {
                    runs_scripts: false,
                },
                bind(REALTIME_READ_ONLY_PORT)?,
            ),
            (Interface::Dashboard, bind(DASHBOARD_PORT)?),
            (Interface::Camera, bind(CAMERA_PORT)?),
        ];
        let port = |k: usize| listeners[k].1.local_addr().map_or(0, |a| a.port());
        let ports = Ports {
            primary: port(0),
            secondary: port(1),
            realtime: port(2),
            rtde: port(3),
            primary_read_only: port(4),
            secondary_read_only: port(5),
            realtime_read_only: port(6),
            dashboard: port(7),
            camera: port(8),
        };
        let camera = Arc::new(Mutex::new(camera));
        let connections = Arc::new(Mutex::new(Vec::new()));
        let next_client = Arc::new(AtomicU64::new(1));
        let mut threads = Vec::new();
        {
            let shared = shared.clone();
            let speed = config.speed;
            threads.push(std::thread::spawn(move || controller::run(shared, speed)));
        }
        for (interface, listener) in listeners {
            let (shared, camera, connections, next_client) = (
                shared.clone(),
                camera.clone(),
                connections.clone(),
                next_client.clone(),
            );
            threads.push(std::thread::spawn(move || {
                accept(
                    &listener,
                    interface,
                    &shared,
                    &camera,
                    &connections,
                    &next_client,
                );
            }));
        }
        Ok(TwinServer {
            shared,
            ports,
            listen: config.listen,
            threads,
            connections,
        })
    }

    pub fn world(&self) -> SharedWorld {
        self.shared.controller().world().clone()
    }

    /// The last scripts clients sent (up to [`controller::RECEIVED_KEPT`]), oldest first.
    pub fn received_scripts(&self) -> Vec<controller::ReceivedScript> {
        self.shared.controller().received.iter().cloned().collect()
    }

    /// The controller's log: every `textmsg`, runtime error and protective stop so far.
    pub fn log(&self) -> Vec<String> {
        self.shared.controller().log.clone()
    }

    /// Cuts every open connection at one instant, as a network failure would; the server
    /// keeps listening, and the programs the cut connections sent run on, as on a controller.
    /// The sockets close one after the other, so a client that notices the first may write to
    /// another before it closes (a stop, say); the connections are marked cut first, and a
    /// program their threads read after that is dropped, however the threads and the client
    /// interleave.
    pub fn disconnect_all(&self) {
        if let Ok(mut c) = self.connections.lock() {
            {
                let mut controller = self.shared.controller();
                for (client, _) in c.iter() {
                    controller.cut(*client);
                }
            }
            for (_, s) in c.drain(..) {
                let _ = s.shutdown(Shutdown::Both);
            }
        }
    }

    /// Every snapshot the controller takes from now on (one per physics step), the state
    /// RTDE's packages are made of, with the controller time they carry.
    pub fn snapshots(&self) -> std::sync::mpsc::Receiver<controller::Snapshot> {
        self.shared.tap()
    }

    /// The safety input trips: the arm stops as in a protective stop.
    pub fn trip_protective_stop(&self, cause: &str) {
        let c = self.shared.controller();
        crate::world::lock(c.world()).trip_protective_stop(cause);
    }

    /// Runs `path` on the arm as a trajectory controller beside the controller's programs
    /// does (the ROS 2 bridge's joint trajectories): refused, with why, while a program runs
    /// or the arm is not running (powered off, brakes on, a protective stop). The path starts
    /// where the arm is; the caller has checked it against the envelope.
    pub fn follow_path(&self, path: crate::world::ArmPath) -> Result<(), String> {
        let c = self.shared.controller();
        if c.program_running() {
            return Err("a program is running on the controller".into());
        }
        let mode = c.robot_mode();
        if mode != twinpick_robot::dashboard::RobotMode::Running {
            return Err(format!("the robot is {mode:?}, not running"));
        }
        let mut w = crate::world::lock(c.world());
        if let Some(cause) = w.protective_stop() {
            return Err(format!("protective stop: {cause}"));
        }
        w.follow(path);
        Ok(())
    }

    /// Stops the arm where it is, as a trajectory controller stops a goal it cancels or aborts.
    pub fn hold_arm(&self) {
        let c = self.shared.controller();
        crate::world::lock(c.world()).hold();
    }

    /// Closes or opens the gripper through its tool output, as `set_tool_digital_out` does.
    pub fn set_gripper_closed(&self, closed: bool) {
        let mut c = self.shared.controller();
        let world = c.world().clone();
        let mut w = crate::world::lock(&world);
        c.set_gripper_output(&mut w, closed);
    }

    /// The controller as of its last step: what RTDE streams.
    pub fn snapshot(&self) -> controller::Snapshot {
        self.shared.snapshot()
    }

    /// The controller's clock as of its last step, seconds.
    pub fn controller_time_s(&self) -> f64 {
        self.shared.snapshot().time_s
    }

    /// Blocks until the controller has stepped `steps` more times.
    pub fn wait_steps(&self, steps: u64) {
        let dt = crate::world::lock(&self.world()).dt();
        let until = self.shared.snapshot().time_s + steps as f64 * dt - 1e-9;
        while self
            .shared
            .wait_for_time(until, Duration::from_millis(100))
            .is_none()
        {
            if self.shared.stopping() {
                return;
            }
        }
    }

    /// Blocks until the arm moves (a joint faster than 0.05 rad/s) at or after controller
    /// time `t_s`; false if `give_up` was set or the server stopped first.
    pub fn wait_for_motion_after(&self, t_s: f64, give_up: &AtomicBool) -> bool {
        loop {
            if give_up.load(Ordering::Relaxed) || self.shared.stopping() {
                return false;
            }
            let s = self.shared.snapshot();
            if s.time_s >= t_s && s.qd.iter().any(|v| v.abs() > 0.05) {
                return true;
            }
            let _ = self
                .shared
                .wait_for_time(s.time_s + 1e-6, Duration::from_millis(50));
        }
    }

    pub fn addr(&self, port: u16) -> SocketAddr {
        SocketAddr::new(self.listen, port)
    }
}

impl Drop for TwinServer {
    fn drop(&mut self) {
        self.shared.stopping.store(true, Ordering::Relaxed);
        self.disconnect_all();
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn accept(
    listener: &TcpListener,
    interface: Interface,
    shared: &Arc<Shared>,
    camera: &Arc<Mutex<XtionSim>>,
    connections: &Arc<Mutex<Vec<(u64, TcpStream)>>>,
    next_client: &AtomicU64,
) {
    let mut served: Vec<JoinHandle<()>> = Vec::new();
    while !shared.stopping() {
        match listener.accept() {
            Ok((stream, _)) => {
                let _ = stream.set_nonblocking(false);
                let client = next_client.fetch_add(1, Ordering::Relaxed);
                if let (Ok(copy), Ok(mut list)) = (stream.try_clone(), connections.lock()) {
                    list.push((client, copy));
                }
                let (shared, camera, connections) =
                    (shared.clone(), camera.clone(), connections.clone());
                served.push(std::thread::spawn(move || {
                    let ended = shared.clone();
                    match interface {
                        Interface::Messages { runs_scripts } => {
                            secondary::serve(shared, stream, client, runs_scripts);
                        }
                        Interface::Realtime { runs_scripts } => {
                            realtime::serve(shared, stream, client, runs_scripts);
                        }
                        Interface::Rtde => rtde::serve(shared, stream, client),
                        Interface::Dashboard => dashboard::serve(shared, stream),
                        Interface::Camera => camera::serve(shared, camera, stream),
                    }
                    if let Ok(mut list) = connections.lock() {
                        list.retain(|(id, _)| *id != client);
                    }
                    ended.controller().connection_ended(client);
                }));
                served.retain(|t| !t.is_finished());
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    for t in served {
        let _ = t.join();
    }
}
