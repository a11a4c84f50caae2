//! The crate's error type: messages name the file, the field or point, and what was expected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The OS error is part of the message, so it is said once however the error is printed.
    #[error("cannot {action}: {cause}: {path}")]
    Io {
        action: &'static str,
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("{reason}: {path}")]
    Format { path: PathBuf, reason: String },
    /// A pose no joint solution reaches.
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// A pose at a kinematic singularity, where joint angles are not determined.
    #[error("singular pose: {0}")]
    Singular(String),
    /// Solutions exist but none within the joint limits.
    #[error("joint limits: {0}")]
    LimitViolation(String),
    /// Points that cannot determine a transform (too few, repeated, on a line or in a plane).
    #[error("degenerate calibration points: {0}")]
    Degenerate(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
