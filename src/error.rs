//! The cell library's error type: whatever the crates below report, and a run's own settings
//! that are out of range.

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error(transparent)]
    Sim(#[from] twinpick_sim::Error),
    #[error(transparent)]
    Perception(#[from] twinpick_perception::Error),
    #[error(transparent)]
    Robot(#[from] twinpick_robot::Error),
    #[error(transparent)]
    Io(#[from] twinpick_files::IoError),
    #[error(transparent)]
    Format(#[from] twinpick_files::FormatError),
    #[error(transparent)]
    Cell(#[from] crate::cell::CellError),
    #[error(transparent)]
    Calibration(#[from] crate::cell::calibrate::CalibrationError),
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    #[error(transparent)]
    Sweep(#[from] crate::sweep::SweepError),
    #[error(transparent)]
    Synth(#[from] crate::synth::SynthError),
    /// The twin could not be served as a controller (a port taken, no renderer).
    #[error("twin server: {0}")]
    Served(String),
    #[error(transparent)]
    Recording(#[from] crate::hardware::recorded::RecordingError),
    /// A report's plot that could not be drawn.
    #[error("{}: {source}", path.display())]
    Plot {
        path: std::path::PathBuf,
        source: crate::report::PlotError,
    },
    /// A setting of a run that cannot be used: `what` names it, `expected` says what would do.
    #[error("{what}: expected {expected}, got {got}")]
    Setting {
        what: &'static str,
        expected: &'static str,
        got: String,
    },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
