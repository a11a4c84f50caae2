//! The crate's one error type. Messages are lowercase, name the field or location that
//! is wrong and what was expected, and put file paths last.

use std::path::PathBuf;

/// Where in a file a problem was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// 1-based line of a text header or ASCII body.
    Line(usize),
    /// Byte offset into the file.
    Byte(usize),
    /// A point (or vertex) index in the data section.
    Point(usize),
    /// The file as a whole (for example, a cloud with no finite point).
    File,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Byte(n) => write!(f, "byte {n}"),
            Location::Point(n) => write!(f, "point {n}"),
            Location::File => write!(f, "file"),
        }
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The OS error is part of the message, not an error `source`, so it is said once
    /// however the error is printed.
    #[error("cannot {action}: {cause}: {path}")]
    Io {
        action: &'static str,
        path: PathBuf,
        cause: std::io::Error,
    },
    /// A file whose content does not follow its format.
    #[error("{location}: {reason}: {path}")]
    Format {
        path: PathBuf,
        location: Location,
        reason: String,
    },
    /// A configuration value outside what the stage accepts.
    #[error("invalid config: `{field}` {reason}")]
    Config { field: String, reason: String },
    /// Inputs that disagree with each other (image sizes, point counts).
    #[error("{what}: {reason}")]
    Mismatch { what: &'static str, reason: String },
    /// A stage that cannot produce a result from valid input (e.g. no plane in the cloud).
    #[error("{stage}: {reason}")]
    Stage { stage: &'static str, reason: String },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn format(
        path: impl Into<PathBuf>,
        location: Location,
        reason: impl Into<String>,
    ) -> Self {
        Error::Format {
            path: path.into(),
            location,
            reason: reason.into(),
        }
    }

    pub(crate) fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Config {
            field: field.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
        cause: std::io::Error,
    ) -> Self {
        Error::Io {
            action,
            path: path.into(),
            cause,
        }
    }
}
