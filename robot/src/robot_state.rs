//! The robot-state package (type 16) the primary and secondary interfaces send at 10 Hz, as a
//! CB3 3.15 lays it out: sub-packages of `uint32 length`, `uint8 type` and their fields, all
//! big-endian. The twin sends robot mode (0), joint (1), tool (2), masterboard (3), cartesian
//! (4), kinematics (5), configuration (6), force mode (7) and additional info (8) data; a client
//! skips what it does not read by each sub-package's length.

/// What the state packages carry; the twin fills it from its controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    pub timestamp_us: u64,
    pub power_on: bool,
    pub emergency_stopped: bool,
    pub protective_stopped: bool,
    pub program_running: bool,
    pub program_paused: bool,
    /// RTDE's `robot_mode` numbering (7 running).
    pub robot_mode: i8,
    pub target_speed_fraction: f64,
    pub speed_scaling: f64,
    pub q_actual: [f64; 6],
    pub q_target: [f64; 6],
    pub qd_actual: [f64; 6],
    /// Joint mode code (253 running, 239 powered off).
    pub joint_mode: u8,
    pub tcp_pose: [f64; 6],
    pub tcp_offset: [f64; 6],
    pub digital_inputs: u32,
    pub digital_outputs: u32,
    pub analog_outputs: [f64; 2],
    pub safety_mode: u8,
    /// The DH parameters the controller's kinematics use: theta, a, d, alpha.
    pub dh: [[f64; 6]; 4],
    /// Each joint's position limits, rad: lower, upper.
    pub joint_limits: [[f64; 2]; 6],
    /// Each joint's speed and acceleration limits, rad/s and rad/s².
    pub joint_motion_limits: [[f64; 2]; 6],
    /// `movej`'s and `movel`'s default speeds and accelerations (joint rad/s, rad/s², tool m/s,
    /// m/s²), and the radius that turns a tool's rotation into path length, m.
    pub defaults: [f64; 5],
}

pub const ROBOT_STATE: u8 = 16;

fn sub(out: &mut Vec<u8>, kind: u8, body: &[u8]) {
    out.extend_from_slice(&((body.len() + 5) as u32).to_be_bytes());
    out.push(kind);
    out.extend_from_slice(body);
}

fn doubles(b: &mut Vec<u8>, v: &[f64]) {
    for x in v {
        b.extend_from_slice(&x.to_be_bytes());
    }
}

impl RobotState {
    /// The whole package, header included.
    pub fn encode(&self) -> Vec<u8> {
        let mut subs = Vec::with_capacity(1200);
        // 0: robot mode data, 47 bytes on 3.5 and later.
        let mut b = Vec::new();
        b.extend_from_slice(&self.timestamp_us.to_be_bytes());
        // real robot connected, real robot enabled, power on, emergency and protective stop,
        // program running and paused.
        b.extend_from_slice(&[
            1,
            1,
            u8::from(self.power_on),
            u8::from(self.emergency_stopped),
            u8::from(self.protective_stopped),
            u8::from(self.program_running),
            u8::from(self.program_paused),
        ]);
        b.push(self.robot_mode as u8);
        // Control mode: position.
        b.push(0);
        doubles(
            &mut b,
            &[self.target_speed_fraction, self.speed_scaling, 1.0],
        );
        // The byte UR keeps for itself.
        b.push(0);
        sub(&mut subs, 0, &b);
        // 1: joint data, 41 bytes a joint.
        let mut b = Vec::new();
        for j in 0..6 {
            doubles(
                &mut b,
                &[self.q_actual[j], self.q_target[j], self.qd_actual[j]],
            );
            // Current, voltage, motor and micro temperatures.
            for v in [0.0f32, 48.0, 30.0, 30.0] {
                b.extend_from_slice(&v.to_be_bytes());
            }
            b.push(self.joint_mode);
        }
        sub(&mut subs, 1, &b);
        // 4: cartesian info, the TCP and its offset from the flange.
        let mut b = Vec::new();
        doubles(&mut b, &self.tcp_pose);
        doubles(&mut b, &self.tcp_offset);
        sub(&mut subs, 4, &b);
        // 5: kinematics info: checksums, DH parameters, calibration status.
        let mut b = Vec::new();
        for _ in 0..6 {
            b.extend_from_slice(&0u32.to_be_bytes());
        }
        for row in &self.dh {
            doubles(&mut b, row);
        }
        b.extend_from_slice(&0u32.to_be_bytes());
        sub(&mut subs, 5, &b);
        // 6: configuration data: limits, the motion defaults, the DH parameters again (a, d,
        // alpha, theta), and the hardware as urcontrol.conf numbers it (masterboard version,
        // controller box 3 for a CB3, robot type 2 for a UR10, sub-type).
        let mut b = Vec::new();
        for limits in self.joint_limits.iter().chain(&self.joint_motion_limits) {
            doubles(&mut b, limits);
        }
        doubles(&mut b, &self.defaults);
        for row in [1, 2, 3, 0] {
            doubles(&mut b, &self.dh[row]);
        }
        for v in [3i32, 3, 2, 0] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        sub(&mut subs, 6, &b);
        // 3: masterboard data, no Euromap67 interface.
        let mut b = Vec::new();
        b.extend_from_slice(&self.digital_inputs.to_be_bytes());
        b.extend_from_slice(&self.digital_outputs.to_be_bytes());
        // Analog input ranges, inputs, output domains (current), outputs.
        b.extend_from_slice(&[0, 0]);
        doubles(&mut b, &[0.0, 0.0]);
        b.extend_from_slice(&[0, 0]);
        doubles(&mut b, &self.analog_outputs);
        // Board temperature, 48 V, robot current, I/O current.
        for v in [35.0f32, 48.0, 0.0, 0.0] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.push(self.safety_mode);
        // In reduced mode, Euromap67 installed.
        b.extend_from_slice(&[0, 0]);
        b.extend_from_slice(&0u32.to_be_bytes());
        // Operational mode selector, three-position enabling device.
        b.extend_from_slice(&[0, 0]);
        sub(&mut subs, 3, &b);
        // 2: tool data.
        let mut b = vec![0, 0];
        doubles(&mut b, &[0.0, 0.0]);
        b.extend_from_slice(&24.0f32.to_be_bytes());
        b.push(24);
        for v in [0.0f32, 30.0] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        // Tool mode: running.
        b.push(253);
        sub(&mut subs, 2, &b);
        // 8: additional info: teach button pressed, enabled.
        sub(&mut subs, 8, &[0, 1]);
        // 7: force mode data: the TCP wrench and the robot's dexterity.
        let mut b = Vec::new();
        doubles(&mut b, &[0.0; 7]);
        sub(&mut subs, 7, &b);
        let mut out = ((subs.len() + 5) as u32).to_be_bytes().to_vec();
        out.push(ROBOT_STATE);
        out.extend_from_slice(&subs);
        out
    }
}

/// Each sub-package in a robot-state package: its type and body.
pub fn sub_packages(package: &[u8]) -> Option<Vec<(u8, &[u8])>> {
    if package.len() < 5 || package[4] != ROBOT_STATE {
        return None;
    }
    let mut at = 5;
    let mut out = Vec::new();
    while at < package.len() {
        let len = u32::from_be_bytes(package.get(at..at + 4)?.try_into().ok()?) as usize;
        if len < 5 || at + len > package.len() {
            return None;
        }
        out.push((package[at + 4], &package[at + 5..at + len]));
        at += len;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sub_packages_have_a_cb3_s_sizes_and_tile_the_package() {
        let s = RobotState {
            timestamp_us: 1,
            power_on: true,
            emergency_stopped: false,
            protective_stopped: false,
            program_running: true,
            program_paused: false,
            robot_mode: 7,
            target_speed_fraction: 1.0,
            speed_scaling: 1.0,
            q_actual: [0.1; 6],
            q_target: [0.2; 6],
            qd_actual: [0.0; 6],
            joint_mode: 253,
            tcp_pose: [0.3; 6],
            tcp_offset: [0.0; 6],
            digital_inputs: 0,
            digital_outputs: 4,
            analog_outputs: [0.0; 2],
            safety_mode: 1,
            dh: [[0.0; 6]; 4],
            joint_limits: [[-6.5, 6.5]; 6],
            joint_motion_limits: [[3.0, 40.0]; 6],
            defaults: [1.05, 1.4, 0.25, 1.2, 0.1],
        };
        let package = s.encode();
        let subs = sub_packages(&package).expect("tiles");
        let sizes: Vec<(u8, usize)> = subs.iter().map(|(k, b)| (*k, b.len() + 5)).collect();
        assert_eq!(
            sizes,
            [
                (0, 47),
                (1, 251),
                (4, 101),
                (5, 225),
                (6, 445),
                (3, 74),
                (2, 37),
                (8, 7),
                (7, 61)
            ]
        );
        assert_eq!(
            u32::from_be_bytes(package[..4].try_into().expect("four")) as usize,
            package.len()
        );
        // Configuration: the fields where a reader of the primary protocol looks for them.
        let (_, config) = subs.iter().find(|(k, _)| *k == 6).expect("configuration");
        let double = |at: usize| f64::from_be_bytes(config[at..at + 8].try_into().expect("eight"));
        assert_eq!((double(0), double(8)), (-6.5, 6.5));
        assert_eq!((double(96), double(104)), (3.0, 40.0));
        assert_eq!(double(192), 1.05);
        assert_eq!(double(224), 0.1);
        let robot_type = i32::from_be_bytes(config[432..436].try_into().expect("four"));
        assert_eq!(robot_type, 2);
    }
}
