//! The twin's controller as the URScript runtime's host: the built-ins that read or move the
//! robot, its I/O and registers, and let the controller's time pass, over the simulated arm.
//! A built-in that takes time answers with a [`Wait`] the controller polls every step: a move
//! until the arm has arrived, `sleep` until its time, `sync` until the next control period.

use super::controller::{
    Controller, Corner, MOVEJ_DEFAULT_A, MOVEJ_DEFAULT_V, MOVEL_DEFAULT_A, MOVEL_DEFAULT_V,
    TOOL_OUTPUT_BIT, Watchdog, WatchdogAction,
};
use crate::backend::{ARRIVED_RAD, ARRIVED_RAD_PER_S};
use crate::world::{ArmPath, World};
use twinpick_robot::blend::tool_speed;
use twinpick_robot::script::pure::{Args, isometry, pose_of};
use twinpick_robot::script::{Host, HostReply, ThreadId, Value};
use twinpick_robot::ur::{forward, inverse_nearest};
use twinpick_robot::urscript::{Instruction, Target};

#[derive(Debug, Clone, PartialEq)]
pub enum Wait {
    /// Until the arm is at `goal` and still.
    Motion { goal: [f64; 6] },
    /// Until the TCP is within `radius_m` of `corner` (where the next move may blend out of
    /// this one), or the arm has arrived at `goal`.
    Blend {
        goal: [f64; 6],
        corner: nalgebra::Vector3<f64>,
        radius_m: f64,
    },
    /// Until the world's clock reads this, s.
    Until(f64),
}

/// A running program's view of the controller for one step.
#[derive(Debug)]
pub struct ScriptHost<'a> {
    pub controller: &'a mut Controller,
    pub world: &'a mut World,
    /// A `sec` program: no motion, no time passing.
    pub secondary: bool,
}

/// Each built-in's parameters, in order, for keyword arguments (the script manual's names).
fn params(name: &str) -> &'static [&'static str] {
    match name {
        "movej" | "movel" | "movep" => &["q", "a", "v", "t", "r"],
        "servoc" => &["pose", "a", "v", "r"],
        "servoj" => &["q", "a", "v", "t", "lookahead_time", "gain"],
        "speedj" => &["qd", "a", "t"],
        "speedl" => &["xd", "a", "t", "aRot"],
        "stopj" => &["a"],
        "stopl" => &["a", "aRot"],
        "sleep" => &["t"],
        "textmsg" => &["s1", "s2"],
        "popup" => &["s", "title", "warning", "error", "blocking"],
        "set_payload" => &["m", "cog"],
        "set_target_payload" => &["m", "cog", "inertia", "transition_time"],
        "get_actual_joint_positions_history" => &["steps"],
        "tool_contact" => &["direction"],
        "freedrive_mode" => &["freeAxes", "feature"],
        "ft_rtde_input_enable" => &[
            "enable",
            "sensor_mass",
            "sensor_measuring_offset",
            "sensor_cog",
        ],
        "get_forward_kin" => &["q", "tcp"],
        "get_inverse_kin" | "get_inverse_kin_has_solution" => &[
            "x",
            "qnear",
            "maxPositionError",
            "maxOrientationError",
            "tcp",
        ],
        "rtde_set_watchdog" => &["variable_name", "min_frequency", "action"],
        "set_standard_digital_out"
        | "set_configurable_digital_out"
        | "set_tool_digital_out"
        | "set_digital_out" => &["n", "b"],
        "set_standard_analog_out" | "set_analog_out" => &["n", "f"],
        "write_output_boolean_register"
        | "write_output_integer_register"
        | "write_output_float_register" => &["address", "value"],
        _ => &["x"],
    }
}

/// Built-ins the twin accepts and does not model: settings of parts it does not simulate. They
/// are logged once a program, and change nothing.
pub const NOT_MODELLED: [&str; 11] = [
    "force_mode_set_damping",
    "force_mode_set_gain_scaling",
    "freedrive_mode",
    "end_freedrive_mode",
    "ft_rtde_input_enable",
    "set_gravity",
    "zero_ftsensor",
    "enable_external_ft_sensor",
    "teach_mode",
    "end_teach_mode",
    "end_force_mode",
];

/// Built-ins the reader accepts that are runtime errors naming themselves: what the twin does
/// not run yet.
pub const NOT_YET: [&str; 1] = ["force_mode"];

/// Every built-in this host runs; with [`NOT_MODELLED`], [`NOT_YET`] and the pure ones, every
/// built-in the reader accepts.
pub const HOSTED: [&str; 66] = [
    "tool_contact",
    "get_steptime",
    "get_actual_joint_positions_history",
    "get_target_waypoint",
    "set_target_payload",
    "get_target_payload",
    "get_target_payload_cog",
    "get_target_payload_inertia",
    "get_freedrive_status",
    "rtde_set_watchdog",
    "servoc",
    "movej",
    "movel",
    "movep",
    "servoj",
    "speedj",
    "speedl",
    "stopj",
    "stopl",
    "protective_stop",
    "set_tcp",
    "set_payload",
    "is_steady",
    "is_within_safety_limits",
    "get_actual_joint_positions",
    "get_target_joint_positions",
    "get_actual_joint_speeds",
    "get_actual_tcp_pose",
    "get_target_tcp_pose",
    "get_actual_tcp_speed",
    "get_target_tcp_speed",
    "get_actual_tool_flange_pose",
    "get_tcp_offset",
    "get_tcp_force",
    "get_joint_torques",
    "get_forward_kin",
    "get_inverse_kin",
    "get_inverse_kin_has_solution",
    "set_standard_digital_out",
    "set_configurable_digital_out",
    "set_tool_digital_out",
    "set_digital_out",
    "set_standard_analog_out",
    "set_analog_out",
    "get_standard_digital_in",
    "get_standard_digital_out",
    "get_configurable_digital_in",
    "get_configurable_digital_out",
    "get_tool_digital_in",
    "get_tool_digital_out",
    "get_digital_in",
    "get_digital_out",
    "read_input_boolean_register",
    "read_input_integer_register",
    "read_input_float_register",
    "read_output_boolean_register",
    "read_output_integer_register",
    "read_output_float_register",
    "write_output_boolean_register",
    "write_output_integer_register",
    "write_output_float_register",
    "sync",
    "sleep",
    "textmsg",
    "popup",
    "get_controller_temp",
];

fn joints(q: &[f64; 6]) -> Value {
    Value::list_of(q)
}

fn tcp_pose(c: &Controller, q: &[f64; 6]) -> Value {
    pose_of(&(forward(&c.model.params, q) * c.tool0_from_tcp))
}

/// A register's index, within the bank's size.
fn register(a: &Args, size: usize) -> Result<usize, String> {
    let k = a.int(0, "address")?;
    usize::try_from(k)
        .ok()
        .filter(|&k| k < size)
        .ok_or_else(|| format!("register {k} out of 0..{}", size - 1))
}

/// The register bank a `read_input_*` or `read_output_*` call reads.
fn bank_of<'c>(c: &'c Controller, name: &str) -> &'c super::registers::Bank {
    if name.contains("input") {
        &c.registers.input
    } else {
        &c.registers.output
    }
}

impl ScriptHost<'_> {
    /// The joints of a `movej`/`movel` target: joints as given, a pose through the inverse
    /// kinematics nearest where the arm is.
    fn target(a: &Args) -> Result<Target, String> {
        match a.get(0) {
            Value::Pose(p) => Ok(Target::Pose(*p)),
            v => v
                .as_six()
                .map(Target::Joints)
                .ok_or_else(|| format!("expected six joints or a pose, got {}", v.type_name())),
        }
    }

    /// Starts a move (blended out of the last one if that had a radius and the arm is still
    /// within it); with a blend radius `r` the program goes on once the TCP is within `r` of
    /// the target.
    fn start_move(&mut self, instruction: &Instruction, r: f64) -> Result<HostReply<Wait>, String> {
        let corner = self.controller.blend_corner(self.world);
        let (path, scaling) = self
            .controller
            .plan(self.world, instruction, corner.as_ref())
            .map_err(|e| e.to_string())?;
        self.controller.speed_scaling = scaling;
        let goal = path.end();
        self.world.follow(path);
        if !(r > 0.0 && r.is_finite()) {
            return Ok(HostReply::Wait(Wait::Motion { goal }));
        }
        let tool0 = forward(&self.controller.model.params, &goal);
        self.controller.corner = Some(Corner {
            tool0,
            joints: goal,
            radius_m: r,
        });
        Ok(HostReply::Wait(Wait::Blend {
            goal,
            corner: self.controller.tcp_of(&tool0),
            radius_m: r,
        }))
    }

    fn run(&mut self, name: &str, a: &Args) -> Result<HostReply<Wait>, String> {
        let value = |v: Value| Ok(HostReply::Value(v));
        let c = &mut *self.controller;
        let w = &mut *self.world;
        let q = w.joint_positions();
        // What `sync()` waits for, and the shortest `t` a servo or speed command takes.
        let period = c.controller_model.control_period_s();
        match name {
            "movej" | "movel" | "movep" => {
                if self.secondary {
                    return Err(format!("{name}: a secondary program cannot move the arm"));
                }
                let target = Self::target(a)?;
                let (a_default, v_default) = if name == "movej" {
                    (MOVEJ_DEFAULT_A, MOVEJ_DEFAULT_V)
                } else {
                    (MOVEL_DEFAULT_A, MOVEL_DEFAULT_V)
                };
                let (acc, vel) = (
                    a.number_or(1, "a", a_default)?,
                    a.number_or(2, "v", v_default)?,
                );
                let (t, r) = (a.number_or(3, "t", 0.0)?, a.number_or(4, "r", 0.0)?);
                let instruction = if name == "movej" {
                    Instruction::MoveJ {
                        target,
                        a: acc,
                        v: vel,
                        t,
                        r,
                    }
                } else {
                    Instruction::MoveL {
                        target,
                        a: acc,
                        v: vel,
                        t,
                        r,
                    }
                };
                self.start_move(&instruction, r)
            }
            // A tool-space move to the pose given, blending into the next by `r`: what a
            // stream of servoc waypoints is, a path through them at the tool speed.
            "servoc" => {
                if self.secondary {
                    return Err(format!("{name}: a secondary program cannot move the arm"));
                }
                let r = a.number_or(3, "r", 0.0)?;
                let instruction = Instruction::MoveL {
                    target: Target::Pose(a.six(0, "pose")?),
                    a: a.number_or(1, "a", MOVEL_DEFAULT_A)?,
                    v: a.number_or(2, "v", MOVEL_DEFAULT_V)?,
                    t: 0.0,
                    r,
                };
                self.start_move(&instruction, r)
            }
            "servoj" | "speedj" => {
                if self.secondary {
                    return Err(format!("{name}: a secondary program cannot move the arm"));
                }
                let given = a.six(0, if name == "servoj" { "q" } else { "qd" })?;
                let t_index = if name == "servoj" { 3 } else { 2 };
                let t = a.number_or(t_index, "t", period)?.max(period);
                // servoj: to the joints given in t; speedj: at the speeds given for t.
                let goal: [f64; 6] = if name == "servoj" {
                    given
                } else {
                    std::array::from_fn(|k| q[k] + given[k] * t)
                };
                for (j, &value) in goal.iter().enumerate() {
                    let (lo, hi) = (c.model.limits.lower[j], c.model.limits.upper[j]);
                    if !(lo..=hi).contains(&value) {
                        return Err(format!(
                            "{name}: joint {} would go to {value:.4} rad, outside [{lo:.4}, {hi:.4}]",
                            j + 1
                        ));
                    }
                }
                c.corner = None;
                c.speed_scaling = 1.0;
                w.follow(ArmPath::Samples(vec![(0.0, q), (t, goal)]));
                Ok(HostReply::Wait(Wait::Until(w.time_s() + t)))
            }
            "speedl" => {
                if self.secondary {
                    return Err(format!("{name}: a secondary program cannot move the arm"));
                }
                let xd = a.six(0, "xd")?;
                let t = a.number_or(2, "t", period)?.max(period);
                // The TCP carried at the twist given (base frame) for t, and the joints that
                // put it there, nearest where the arm is.
                let tcp = forward(&c.model.params, &q) * c.tool0_from_tcp;
                let turn = nalgebra::UnitQuaternion::from_scaled_axis(
                    nalgebra::Vector3::new(xd[3], xd[4], xd[5]) * t,
                );
                let moved = nalgebra::Isometry3::from_parts(
                    (tcp.translation.vector + nalgebra::Vector3::new(xd[0], xd[1], xd[2]) * t)
                        .into(),
                    turn * tcp.rotation,
                );
                let goal = inverse_nearest(
                    &c.model.params,
                    &c.model.limits,
                    &(moved * c.tool0_from_tcp.inverse()),
                    &q,
                )
                .map_err(|e| format!("the tool cannot go on at that speed: {e}"))?;
                for j in 0..6 {
                    let rate = (goal[j] - q[j]).abs() / t;
                    if rate > c.model.dynamics.max_velocity[j] {
                        return Err(format!(
                            "joint {} would turn at {rate:.2} rad/s, above its {:.2} rad/s (near a singularity?)",
                            j + 1,
                            c.model.dynamics.max_velocity[j]
                        ));
                    }
                }
                c.corner = None;
                c.speed_scaling = 1.0;
                w.follow(ArmPath::Samples(vec![(0.0, q), (t, goal)]));
                Ok(HostReply::Wait(Wait::Until(w.time_s() + t)))
            }
            "stopj" | "stopl" => {
                let decel = a.number(0, "a")?;
                if !(decel > 0.0 && decel.is_finite()) {
                    return Err(format!("a = {decel}: expected a deceleration above 0"));
                }
                c.corner = None;
                c.speed_scaling = 1.0;
                // Every joint slows at the same fraction of its speed, so that all stop
                // together and the arm stays on the way it was going: the leading joint at
                // `a` rad/s² (stopj), or the tool at `a` m/s² (stopl).
                let qd = w.joint_velocities();
                let leading = if name == "stopj" {
                    qd.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
                } else {
                    tool_speed(&c.model.params, &q, &qd)
                };
                let stop_s = leading / decel;
                if stop_s < period {
                    w.hold();
                    return value(Value::None);
                }
                let steps = (stop_s / period).ceil() as usize;
                let samples = (0..=steps)
                    .map(|k| {
                        let t = stop_s * k as f64 / steps as f64;
                        let along = t - 0.5 * t * t / stop_s;
                        (t, std::array::from_fn(|j| q[j] + qd[j] * along))
                    })
                    .collect();
                w.follow(ArmPath::Samples(samples));
                Ok(HostReply::Wait(Wait::Until(w.time_s() + stop_s)))
            }
            "rtde_set_watchdog" => {
                let variable = match a.get(0) {
                    Value::Str(s) => s.clone(),
                    v => {
                        return Err(format!(
                            "variable_name: expected a string, got {}",
                            v.type_name()
                        ));
                    }
                };
                if super::rtde::input_type(&variable).is_none() {
                    return Err(format!("{variable:?} is not an RTDE input"));
                }
                let frequency = a.number(1, "min_frequency")?;
                let action = match a.get(2) {
                    Value::None => WatchdogAction::Pause,
                    Value::Str(s) => match s.to_ascii_lowercase().as_str() {
                        "ignore" => WatchdogAction::Ignore,
                        "pause" => WatchdogAction::Pause,
                        "stop" => WatchdogAction::Stop,
                        other => {
                            return Err(format!(
                                "action: expected \"ignore\", \"pause\" or \"stop\", got {other:?}"
                            ));
                        }
                    },
                    v => return Err(format!("action: expected a string, got {}", v.type_name())),
                };
                c.watchdogs.retain(|d| d.variable != variable);
                // A frequency of 0 asks for no deadline.
                if frequency > 0.0 && frequency.is_finite() {
                    c.watchdogs.push(Watchdog {
                        variable,
                        period_s: 1.0 / frequency,
                        action,
                        last_update_s: w.time_s(),
                    });
                }
                value(Value::None)
            }
            "protective_stop" => {
                w.trip_protective_stop("protective_stop() in a program");
                value(Value::None)
            }
            "set_tcp" => {
                c.tool0_from_tcp = a.pose(0, "pose")?;
                value(Value::None)
            }
            "set_payload" | "set_target_payload" => {
                let m = a.number(0, "m")?;
                if !(m >= 0.0 && m.is_finite()) {
                    return Err(format!("m = {m}: expected a mass of 0 kg or more"));
                }
                let cog = if a.given(1) {
                    let v = a.get(1);
                    v.as_three().ok_or_else(|| {
                        format!("cog: expected three numbers, got {}", v.type_name())
                    })?
                } else {
                    c.payload.1
                };
                let inertia = if a.given(2) {
                    a.six(2, "inertia")?
                } else {
                    [0.0; 6]
                };
                c.payload = (m, cog, inertia);
                c.log.push(format!("payload set to {m} kg at {cog:?}"));
                value(Value::None)
            }
            "get_target_payload" => value(Value::Float(c.payload.0)),
            "get_target_payload_cog" => value(Value::list_of(&c.payload.1)),
            "get_target_payload_inertia" => value(Value::list_of(&c.payload.2)),
            "get_steptime" => value(Value::Float(period)),
            "get_actual_joint_positions_history" => {
                let steps = if a.given(0) { a.int(0, "steps")? } else { 0 };
                let back = usize::try_from(steps)
                    .ok()
                    .filter(|&k| k < c.joint_history.len().max(1))
                    .ok_or_else(|| {
                        format!(
                            "steps = {steps}: the history holds the last {} steps",
                            c.joint_history.len()
                        )
                    })?;
                let q_then = c.joint_history.iter().rev().nth(back).copied().unwrap_or(q);
                value(joints(&q_then))
            }
            "get_target_waypoint" => value(tcp_pose(c, &w.arm_goal())),
            // The twin senses no contact at the tool yet: never a contact.
            "tool_contact" => {
                a.six(0, "direction")?;
                value(Value::Int(0))
            }
            // Freedrive is not modelled: the arm is never near a singularity in it.
            "get_freedrive_status" => value(Value::Int(0)),
            "is_steady" => value(Value::Bool(
                w.path_remaining_s() <= 0.0 && w.joint_velocities().iter().all(|v| v.abs() < 1e-3),
            )),
            "is_within_safety_limits" => {
                let inside = |q: &[f64; 6]| {
                    q.iter().enumerate().all(|(j, v)| {
                        (c.model.limits.lower[j]..=c.model.limits.upper[j]).contains(v)
                    })
                };
                let ok = match a.get(0) {
                    Value::Pose(p) => {
                        let tool0 = isometry(p) * c.tool0_from_tcp.inverse();
                        inverse_nearest(&c.model.params, &c.model.limits, &tool0, &q)
                            .is_ok_and(|s| inside(&s))
                    }
                    v => inside(&v.as_six().ok_or("expected a pose or six joints")?),
                };
                value(Value::Bool(ok))
            }
            "get_actual_joint_positions" => value(joints(&q)),
            "get_target_joint_positions" => value(joints(&w.arm_goal())),
            "get_actual_joint_speeds" => value(joints(&w.joint_velocities())),
            "get_actual_tcp_pose" => value(tcp_pose(c, &q)),
            "get_target_tcp_pose" => value(tcp_pose(c, &w.arm_goal())),
            "get_actual_tcp_speed" | "get_target_tcp_speed" => {
                // From the joints' speeds, by the kinematics over one step.
                let dt = w.dt();
                let qd = w.joint_velocities();
                let ahead: [f64; 6] = std::array::from_fn(|k| q[k] + qd[k] * dt);
                let (now, next) = (
                    forward(&c.model.params, &q) * c.tool0_from_tcp,
                    forward(&c.model.params, &ahead) * c.tool0_from_tcp,
                );
                let v = (next.translation.vector - now.translation.vector) / dt;
                let w_rot = (next.rotation * now.rotation.inverse()).scaled_axis() / dt;
                value(Value::list_of(&[v.x, v.y, v.z, w_rot.x, w_rot.y, w_rot.z]))
            }
            "get_actual_tool_flange_pose" => value(pose_of(&forward(&c.model.params, &q))),
            "get_tcp_offset" => value(pose_of(&c.tool0_from_tcp)),
            // The twin has no force-torque sensing or joint torque model yet.
            "get_tcp_force" | "get_joint_torques" => value(Value::list_of(&[0.0; 6])),
            "get_controller_temp" => value(Value::Float(40.0)),
            "get_forward_kin" => {
                let q = if a.given(0) { a.six(0, "q")? } else { q };
                let tcp = if a.given(1) {
                    a.pose(1, "tcp")?
                } else {
                    c.tool0_from_tcp
                };
                value(pose_of(&(forward(&c.model.params, &q) * tcp)))
            }
            "get_inverse_kin" | "get_inverse_kin_has_solution" => {
                let x = a.pose(0, "x")?;
                let near = if a.given(1) { a.six(1, "qnear")? } else { q };
                let tcp = if a.given(4) {
                    a.pose(4, "tcp")?
                } else {
                    c.tool0_from_tcp
                };
                let solved = inverse_nearest(
                    &c.model.params,
                    &c.model.limits,
                    &(x * tcp.inverse()),
                    &near,
                );
                if name == "get_inverse_kin_has_solution" {
                    return value(Value::Bool(solved.is_ok()));
                }
                value(joints(
                    &solved.map_err(|e| format!("get_inverse_kin: {e}"))?,
                ))
            }
            "set_standard_digital_out"
            | "set_configurable_digital_out"
            | "set_tool_digital_out"
            | "set_digital_out" => {
                let n = a.int(0, "n")?;
                let on = a.get(1).truth()?;
                let (first, pins) = match name {
                    "set_standard_digital_out" => (0, 8),
                    "set_configurable_digital_out" => (8, 8),
                    "set_tool_digital_out" => (TOOL_OUTPUT_BIT, 2),
                    // The deprecated call: 8 and 9 are the tool's.
                    _ => (0, 10),
                };
                let n = u32::try_from(n)
                    .ok()
                    .filter(|&n| n < pins)
                    .ok_or_else(|| format!("{name}: output {n} out of 0..{}", pins - 1))?;
                let bit = if name == "set_digital_out" && n >= 8 {
                    TOOL_OUTPUT_BIT + n - 8
                } else {
                    first + n
                };
                c.set_output_bit(w, bit, on);
                value(Value::None)
            }
            "set_standard_analog_out" | "set_analog_out" => {
                let n = a.int(0, "n")?;
                let f = a.number(1, "f")?;
                let pin = usize::try_from(n)
                    .ok()
                    .filter(|&n| n < 2)
                    .ok_or_else(|| format!("{name}: output {n} out of 0..1"))?;
                c.analog_outputs[pin] = f.clamp(0.0, 1.0);
                value(Value::None)
            }
            "get_standard_digital_in"
            | "get_configurable_digital_in"
            | "get_tool_digital_in"
            | "get_digital_in"
            | "get_standard_digital_out"
            | "get_configurable_digital_out"
            | "get_tool_digital_out"
            | "get_digital_out" => {
                let n = a.int(0, "n")?;
                let first = if name.contains("configurable") {
                    8
                } else if name.contains("tool") {
                    i64::from(TOOL_OUTPUT_BIT)
                } else {
                    0
                };
                let bits = if name.ends_with("_in") {
                    c.snapshot().digital_inputs
                } else {
                    c.digital_outputs
                };
                let bit = u32::try_from(first + n)
                    .ok()
                    .filter(|&b| b < 64)
                    .ok_or_else(|| format!("{name}: {n} is no I/O"))?;
                value(Value::Bool(bits >> bit & 1 == 1))
            }
            "read_input_boolean_register" | "read_output_boolean_register" => {
                let k = register(a, 128)?;
                let bank = bank_of(c, name);
                value(Value::Bool(bank.bits >> k & 1 == 1))
            }
            "read_input_integer_register" | "read_output_integer_register" => {
                let k = register(a, 48)?;
                let bank = bank_of(c, name);
                value(Value::Int(i64::from(bank.int[k])))
            }
            "read_input_float_register" | "read_output_float_register" => {
                let k = register(a, 48)?;
                let bank = bank_of(c, name);
                value(Value::Float(bank.double[k]))
            }
            "write_output_boolean_register" => {
                let k = register(a, 128)?;
                let on = a.get(1).truth()?;
                let bits = &mut c.registers.output.bits;
                *bits = (*bits & !(1 << k)) | (u128::from(on) << k);
                value(Value::None)
            }
            "write_output_integer_register" => {
                let k = register(a, 48)?;
                let v = a.int(1, "value")?;
                c.registers.output.int[k] =
                    i32::try_from(v).map_err(|_| format!("{v} does not fit a 32-bit register"))?;
                value(Value::None)
            }
            "write_output_float_register" => {
                let k = register(a, 48)?;
                c.registers.output.double[k] = a.number(1, "value")?;
                value(Value::None)
            }
            "sync" => {
                if self.secondary {
                    return Err("sync: a secondary program cannot let time pass".into());
                }
                // The start of the next control period of the controller's clock.
                let now = w.time_s();
                let next = ((now / period).floor() + 1.0) * period;
                Ok(HostReply::Wait(Wait::Until(next - 1e-9)))
            }
            "sleep" => {
                if self.secondary {
                    return Err("sleep: a secondary program cannot let time pass".into());
                }
                let t = a.number(0, "t")?;
                if !(t >= 0.0 && t.is_finite()) {
                    return Err(format!("sleep({t})"));
                }
                Ok(HostReply::Wait(Wait::Until(w.time_s() + t)))
            }
            "textmsg" => {
                let mut text = a.get(0).to_string();
                if a.given(1) {
                    text.push_str(&a.get(1).to_string());
                }
                c.log.push(text);
                value(Value::None)
            }
            "popup" => {
                c.log.push(format!("popup: {}", a.get(0)));
                value(Value::None)
            }
            n if NOT_MODELLED.contains(&n) => {
                c.log
                    .push(format!("{n}: accepted, not modelled by the twin"));
                value(Value::None)
            }
            other => Err(format!("`{other}` is not run by the twin yet")),
        }
    }
}

impl Host for ScriptHost<'_> {
    type Wait = Wait;

    fn call(
        &mut self,
        _thread: ThreadId,
        name: &str,
        args: Vec<(Option<String>, Value)>,
        _line: usize,
    ) -> HostReply<Wait> {
        let reply = Args::resolve(args, params(name)).and_then(|a| self.run(name, &a));
        reply.unwrap_or_else(|e| HostReply::Error(format!("{name}: {e}")))
    }

    fn poll(&mut self, _thread: ThreadId, wait: &Wait) -> Option<Value> {
        let arrived = |w: &World, goal: &[f64; 6]| {
            let near = w
                .joint_positions()
                .iter()
                .zip(goal)
                .all(|(a, b)| (a - b).abs() < ARRIVED_RAD);
            let still = w
                .joint_velocities()
                .iter()
                .all(|v| v.abs() < ARRIVED_RAD_PER_S);
            w.path_remaining_s() <= 0.0 && near && still
        };
        let done = match wait {
            Wait::Until(t) => self.world.time_s() >= *t,
            Wait::Motion { goal } => arrived(self.world, goal),
            Wait::Blend {
                goal,
                corner,
                radius_m,
            } => {
                let here = forward(&self.controller.model.params, &self.world.joint_positions());
                (self.controller.tcp_of(&here) - corner).norm() < *radius_m
                    || arrived(self.world, goal)
            }
        };
        done.then_some(Value::None)
    }

    fn abandon(&mut self, _thread: ThreadId, wait: Wait) {
        if let Wait::Motion { .. } | Wait::Blend { .. } = wait {
            self.world.hold();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinpick_robot::script::builtins::{BUILTINS, E_SERIES_BUILTINS, arity};
    use twinpick_robot::script::pure::is_pure;

    #[test]
    fn every_built_in_the_reader_accepts_has_a_place_to_run() {
        for (name, _, _) in BUILTINS.iter().chain(E_SERIES_BUILTINS) {
            assert!(
                is_pure(name)
                    || HOSTED.contains(name)
                    || NOT_MODELLED.contains(name)
                    || NOT_YET.contains(name),
                "{name}: the reader accepts it and nothing runs it"
            );
        }
        for name in HOSTED.iter().chain(&NOT_MODELLED).chain(&NOT_YET) {
            assert!(
                arity(name).is_some(),
                "{name}: run here, refused by the reader"
            );
        }
    }
}
