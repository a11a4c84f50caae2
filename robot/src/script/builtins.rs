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
pub fn arity(name: &str) -> Option<(usize, usize)> {
    BUILTINS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|&(_, lo, hi)| (lo, hi))
}

/// Every call in `program` names a function it defines (anywhere, as a controller compiles the
/// whole program first) or a built-in, with a number of arguments it takes.
pub fn check_calls(program: &Program) -> Result<(), ScriptError> {
    let mut own: HashMap<String, (usize, usize)> = HashMap::new();
    collect_functions(&program.body, &mut own);
    let mut threads = Vec::new();
    collect_threads(&program.body, &mut threads);
    check_block(&program.body, &own, &threads)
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

fn check_block(
    body: &[Statement],
    own: &HashMap<String, (usize, usize)>,
    threads: &[String],
) -> Result<(), ScriptError> {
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
            check_expr(e, s.line, own, threads)?;
        }
        for b in blocks(&s.kind) {
            check_block(b, own, threads)?;
        }
    }
    Ok(())
}

fn check_expr(
    e: &Expr,
    line: usize,
    own: &HashMap<String, (usize, usize)>,
    threads: &[String],
) -> Result<(), ScriptError> {
    match e {
        Expr::Call { name, args } => {
            let Some((lo, hi)) = own.get(name).copied().or_else(|| arity(name)) else {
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
                check_expr(&a.value, line, own, threads)?;
            }
        }
        Expr::Run(name) => {
            if !threads.contains(name) {
                return Err(ScriptError::at(
                    line,
                    format!("`run {name}()`: no thread of that name"),
                ));
            }
        }
        Expr::List(items) => {
            for i in items {
                check_expr(i, line, own, threads)?;
            }
        }
        Expr::Pose(items) => {
            for i in items.iter() {
                check_expr(i, line, own, threads)?;
            }
        }
        Expr::Index { of, at } => {
            check_expr(of, line, own, threads)?;
            check_expr(at, line, own, threads)?;
        }
        Expr::Unary(_, x) => check_expr(x, line, own, threads)?,
        Expr::Binary(_, a, b) => {
            check_expr(a, line, own, threads)?;
            check_expr(b, line, own, threads)?;
        }
        Expr::Int(_) | Expr::Float(_) | Expr::Bool(_) | Expr::Str(_) | Expr::Name(_) => {}
    }
    Ok(())
}
