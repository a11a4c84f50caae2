//! URScript as a controller reads it: the whole language (`def`/`sec`/`thread`, `run`,
//! `join`, `kill`, `global`/`local`, `if`/`elif`/`else`, `while`, `for`, `return`, lists,
//! poses, keyword arguments) into a typed program, checked before anything runs: a syntax error
//! or a call to a function that is neither the program's own nor one the twin's controller
//! knows is refused with its line, as the controller refuses a program it cannot compile.
//!
//! [`crate::urscript`] is the subset the cell writes; this is what the twin reads.

pub mod ast;
pub mod builtins;
mod eval;
pub mod lexer;
pub mod machine;
pub mod parser;
pub mod pure;
pub mod value;

pub use ast::Program;
pub use eval::Stop;
pub use machine::{Ended, Host, HostReply, Machine, ThreadId};
pub use value::Value;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct ScriptError {
    pub line: usize,
    pub reason: String,
}

impl ScriptError {
    pub fn at(line: usize, reason: impl Into<String>) -> ScriptError {
        ScriptError {
            line,
            reason: reason.into(),
        }
    }
}

/// Reads `text` and checks every call in it.
pub fn read(text: &str) -> Result<Program, ScriptError> {
    read_for(text, crate::controller_model::ControllerModel::Cb3)
}

/// As [`read`], for the controller `model`: an e-Series also knows the built-ins of 5.x.
pub fn read_for(
    text: &str,
    model: crate::controller_model::ControllerModel,
) -> Result<Program, ScriptError> {
    let program = parser::parse_program(text)?;
    builtins::check_calls(&program, model.is_e_series())?;
    Ok(program)
}

#[cfg(test)]
mod machine_tests;
#[cfg(test)]
mod tests;
