//! The crate's one error type. A bad file is an [`IoError`] or a [`FormatError`], shared with
//! the other crates: the place in the file, what was expected, then the path. The rest name the
//! setting or the inputs that are wrong.

pub use twinpick_files::{FormatError, IoError, Location};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error(transparent)]
    Io(#[from] IoError),
    /// A file whose content does not follow its format.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// A frame whose images and intrinsics do not hold together.
    #[error(transparent)]
    Frame(#[from] twinpick_frame::FrameError),
    /// A configuration value outside what the stage accepts.
    #[error("invalid config: `{field}` {reason}")]
    Config { field: String, reason: String },
    /// Inputs that disagree with each other (image sizes, point counts).
    #[error("{what}: {reason}")]
    Mismatch { what: &'static str, reason: String },
    /// A stage that cannot produce a result from valid input (e.g. no plane in the cloud).
    #[error("{stage}: {reason}")]
    Stage { stage: &'static str, reason: String },
    /// Too few points for the stage to work on: a frame that sees nothing in the region of
    /// interest (an empty view, the camera covered), which a caller may take as nothing
    /// there, where [`Error::Stage`] is a cloud the stage should have handled and did not.
    #[error("{stage}: {reason}")]
    TooFewPoints { stage: &'static str, reason: String },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Config {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
