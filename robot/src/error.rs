//! The crate's error type. A bad file is an [`IoError`] or a [`FormatError`], shared with the
//! other crates: the place in the file, what was expected, then the path. The rest say why a
//! pose or a set of points cannot be used.

pub use twinpick_files::{FormatError, IoError, Location};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error(transparent)]
    Io(#[from] IoError),
    /// A robot description, calibration or point file that does not say what it must.
    #[error(transparent)]
    Format(#[from] FormatError),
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
