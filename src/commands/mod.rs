//! One file per command: each parses its arguments and calls the libraries.

pub mod calibrate;
pub mod calibrate_twin;
pub mod cell;
pub mod classify;
pub mod dataset;
pub mod eval;
pub mod model;
pub mod perceive;
mod progress;
pub mod record;
pub mod render;
pub mod run;
pub mod score_segmentation;
pub mod sim;
pub mod sweep;
pub mod train;
pub mod twin;

/// Writes a report to stdout; a reader that went away (`| head`) is not an error.
fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
