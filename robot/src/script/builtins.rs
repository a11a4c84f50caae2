//! The functions a program may call without defining them: the controller's built-ins the twin
//! knows, with how many arguments each takes, and the check that every call in a program names
//! one of them or one of the program's own functions, with an argument count it takes.

use super::ScriptError;
use super::ast::{Expr, Kind, Program, Statement};
use std::collections::HashMap;

/// Name, least and most arguments (keyword arguments count).
pub const BUILTINS: &[(&str, usize, usize)] = &[
    // Motion.
    ("movej", 1, 5),
    ("movel", 1, 5),
    ("movep", 1, 4),
    ("servoj", 1, 6),
    ("servoc", 1, 4),
    ("speedj", 1, 3),
    ("speedl", 1, 4),
    ("stopj", 1, 1),
    ("stopl", 1, 2),
    ("protective_stop", 0, 0),
    ("force_mode", 5, 5),
    ("end_force_mode", 0, 0),
    ("force_mode_set_damping", 1, 1),
    ("teach_mode", 0, 0),
    ("end_teach_mode", 0, 0),
    ("set_tcp", 1, 1),
    ("set_payload", 1, 2),
    ("set_gravity", 1, 1),
    ("is_steady", 0, 0),
    ("is_within_safety_limits", 1, 1),
    // State and kinematics.
    ("get_actual_joint_positions", 0, 0),
    ("get_target_joint_positions", 0, 0),
    ("get_actual_joint_speeds", 0, 0),
    ("get_actual_tcp_pose", 0, 0),
    ("get_target_tcp_pose", 0, 0),
    ("get_actual_tcp_speed", 0, 0),
    ("get_target_tcp_speed", 0, 0),
    ("get_actual_tool_flange_pose", 0, 0),
    ("get_tcp_offset", 0, 0),
    ("get_tcp_force", 0, 0),
    ("get_joint_torques", 0, 0),
    ("get_forward_kin", 0, 2),
    ("get_inverse_kin", 1, 5),
    ("get_inverse_kin_has_solution", 1, 5),
    ("zero_ftsensor", 0, 0),
    ("enable_external_ft_sensor", 1, 4),
    // Poses.
    ("pose_trans", 2, 2),
    ("pose_inv", 1, 1),
    ("pose_add", 2, 2),
    ("pose_sub", 2, 2),
    ("interpolate_pose", 3, 3),
    ("point_dist", 2, 2),
    ("rotvec2rpy", 1, 1),
    ("rpy2rotvec", 1, 1),
    // Inputs, outputs and registers.
    ("set_standard_digital_out", 2, 2),
    ("set_configurable_digital_out", 2, 2),
    ("set_tool_digital_out", 2, 2),
    ("set_digital_out", 2, 2),
    ("set_standard_analog_out", 2, 2),
    ("set_analog_out", 2, 2),
    ("get_standard_digital_in", 1, 1),
    ("get_standard_digital_out", 1, 1),
    ("get_configurable_digital_in", 1, 1),
    ("get_configurable_digital_out", 1, 1),
    ("get_tool_digital_in", 1, 1),
    ("get_tool_digital_out", 1, 1),
    ("get_digital_in", 1, 1),
    ("get_digital_out", 1, 1),
    ("read_input_boolean_register", 1, 1),
    ("read_input_integer_register", 1, 1),
    ("read_input_float_register", 1, 1),
    ("read_output_boolean_register", 1, 1),
    ("read_output_integer_register", 1, 1),
    ("read_output_float_register", 1, 1),
    ("write_output_boolean_register", 2, 2),
    ("write_output_integer_register", 2, 2),
    ("write_output_float_register", 2, 2),
    ("rtde_set_watchdog", 2, 3),
    // Time, messages and the program.
    ("sync", 0, 0),
    ("sleep", 1, 1),
    ("textmsg", 1, 2),
    ("popup", 1, 5),
    ("get_controller_temp", 0, 0),
    // Maths.
    ("sin", 1, 1),
    ("cos", 1, 1),
    ("tan", 1, 1),
    ("asin", 1, 1),
    ("acos", 1, 1),
    ("atan", 1, 1),
    ("atan2", 2, 2),
    ("sqrt", 1, 1),
    ("pow", 2, 2),
    ("log", 2, 2),
    ("floor", 1, 1),
    ("ceil", 1, 1),
    ("round", 1, 1),
    ("norm", 1, 1),
    ("normalize", 1, 1),
    ("length", 1, 1),
    ("d2r", 1, 1),
    ("r2d", 1, 1),
    ("to_num", 1, 1),
    ("to_str", 1, 1),
    ("str_cat", 2, 2),
    ("str_len", 1, 1),
    ("binary_list_to_integer", 1, 1),
    ("integer_to_binary_list", 1, 1),
];

/// The argument counts of `name`, if it is a built-in.
/// The built-ins software 5.x added (the e-Series'), which a CB3 does not have: those
/// ur_rtde's control script calls on a 5.11 controller among them.
pub const E_SERIES_BUILTINS: &[(&str, usize, usize)] = &[
    ("tool_contact", 1, 1),
    ("get_steptime", 0, 0),
    ("get_actual_joint_positions_history", 0, 1),
    ("get_target_waypoint", 0, 0),
    ("set_target_payload", 2, 4),
    ("get_target_payload", 0, 0),
    ("get_target_payload_cog", 0, 0),
    ("get_target_payload_inertia", 0, 0),
    ("force_mode_set_gain_scaling", 1, 1),
    ("freedrive_mode", 0, 2),
    ("end_freedrive_mode", 0, 0),
    ("get_freedrive_status", 0, 0),
    ("ft_rtde_input_enable", 1, 5),
];

pub fn arity(name: &str) -> Option<(usize, usize)> {
    BUILTINS
        .iter()
        .chain(E_SERIES_BUILTINS)
        .find(|(n, _, _)| *n == name)
        .map(|&(_, lo, hi)| (lo, hi))
}

/// Whether `name` is one of 5.x's built-ins.
pub fn is_e_series_only(name: &str) -> bool {
    E_SERIES_BUILTINS.iter().any(|(n, _, _)| *n == name)
}

/// Every call in `program` names a function it defines (anywhere, as a controller compiles the
/// whole program first) or a built-in, with a number of arguments it takes.
pub fn check_calls(program: &Program, e_series: bool) -> Result<(), ScriptError> {
    let mut own: HashMap<String, (usize, usize)> = HashMap::new();
    collect_functions(&program.body, &mut own);
    let mut threads = Vec::new();
    collect_threads(&program.body, &mut threads);
    let known = Known {
        own: &own,
        threads: &threads,
        e_series,
    };
    check_block(&program.body, &known)
}

/// What a program's calls may name.
struct Known<'a> {
    own: &'a HashMap<String, (usize, usize)>,
    threads: &'a [String],
    /// The controller has software 5.x's built-ins.
    e_series: bool,
}

fn collect_functions(body: &[Statement], own: &mut HashMap<String, (usize, usize)>) {
    for s in body {
        if let Kind::Def(f) = &s.kind {
            let required = f.params.iter().filter(|(_, d)| d.is_none()).count();
            own.insert(f.name.clone(), (required, f.params.len()));
            collect_functions(&f.body, own);
        }
        for b in blocks(&s.kind) {
            collect_functions(b, own);
        }
    }
}

fn collect_threads(body: &[Statement], threads: &mut Vec<String>) {
    for s in body {
        if let Kind::Thread(f) = &s.kind {
            threads.push(f.name.clone());
        }
        for b in blocks(&s.kind) {
            collect_threads(b, threads);
        }
    }
}

/// The statement lists inside a statement (a function's body, a branch, a loop's body).
fn blocks(kind: &Kind) -> Vec<&[Statement]> {
    match kind {
        Kind::Def(f) | Kind::Thread(f) => vec![&f.body],
        Kind::If {
            branches,
            otherwise,
        } => branches
            .iter()
            .map(|(_, b)| b.as_slice())
            .chain(std::iter::once(otherwise.as_slice()))
            .collect(),
        Kind::While { body, .. } | Kind::For { body, .. } => vec![body],
        _ => Vec::new(),
    }
}

fn check_block(body: &[Statement], known: &Known) -> Result<(), ScriptError> {
    for s in body {
        let mut exprs: Vec<&Expr> = Vec::new();
        match &s.kind {
            Kind::Assign { place, value, .. } => {
                exprs.push(value);
                exprs.extend(place.indices.iter());
            }
            Kind::Expr(e) | Kind::Kill(e) | Kind::Join(e) => exprs.push(e),
            Kind::If { branches, .. } => exprs.extend(branches.iter().map(|(c, _)| c)),
            Kind::While { condition, .. } => exprs.push(condition),
            Kind::For {
                start, stop, step, ..
            } => exprs.extend([start, stop, step]),
            Kind::Return(Some(e)) => exprs.push(e),
            Kind::Def(f) | Kind::Thread(f) => {
                exprs.extend(f.params.iter().filter_map(|(_, d)| d.as_ref()));
            }
            _ => {}
        }
        for e in exprs {
            check_expr(e, s.line, known)?;
        }
        for b in blocks(&s.kind) {
            check_block(b, known)?;
        }
    }
    Ok(())
}

fn check_expr(e: &Expr, line: usize, known: &Known) -> Result<(), ScriptError> {
    match e {
        Expr::Call { name, args } => {
            let own = known.own.get(name).copied();
            if own.is_none() && !known.e_series && is_e_series_only(name) {
                return Err(ScriptError::at(
                    line,
                    format!(
                        "`{name}` is not defined: a built-in of software 5.x, which a CB3 does not have"
                    ),
                ));
            }
            let Some((lo, hi)) = own.or_else(|| arity(name)) else {
                return Err(ScriptError::at(
                    line,
                    format!(
                        "`{name}` is not defined: neither the program's nor a built-in the twin knows"
                    ),
                ));
            };
            if args.len() < lo || args.len() > hi {
                let takes = if lo == hi {
                    format!("{lo}")
                } else {
                    format!("{lo} to {hi}")
                };
                return Err(ScriptError::at(
                    line,
                    format!("`{name}` takes {takes} arguments, given {}", args.len()),
                ));
            }
            for a in args {
                check_expr(&a.value, line, known)?;
            }
        }
        Expr::Run(name) => {
            if !known.threads.contains(name) {
                return Err(ScriptError::at(
                    line,
                    format!("`run {name}()`: no thread of that name"),
                ));
            }
        }
        Expr::List(items) => {
            for i in items {
                check_expr(i, line, known)?;
            }
        }
        Expr::Pose(items) => {
            for i in items.iter() {
                check_expr(i, line, known)?;
            }
        }
        Expr::Index { of, at } => {
            check_expr(of, line, known)?;
            check_expr(at, line, known)?;
        }
        Expr::Unary(_, x) => check_expr(x, line, known)?,
        Expr::Binary(_, a, b) => {
            check_expr(a, line, known)?;
            check_expr(b, line, known)?;
        }
        Expr::Int(_) | Expr::Float(_) | Expr::Bool(_) | Expr::Str(_) | Expr::Name(_) => {}
    }
    Ok(())
}
