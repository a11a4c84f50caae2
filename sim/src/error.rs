//! The crate's error type: a bad scene, object file or robot description names the file, the
//! field and what was expected.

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
    /// A file that parsed but says something impossible, or did not parse: `field` is the
    /// dotted path of the offending value (`object[2].pose.xyz_m`), empty when unknown.
    #[error("{path}: {field}{sep}{reason}", sep = if field.is_empty() { "" } else { ": " })]
    Format {
        path: PathBuf,
        field: String,
        reason: String,
    },
    /// A robot description the twin cannot build (missing link, unsupported joint).
    #[error("robot description {path}: {reason}")]
    Robot { path: PathBuf, reason: String },
    /// A scene that refers to something that does not exist (an unknown family or instance).
    #[error("{0}")]
    Reference(String),
    #[error("physics: {0}")]
    Physics(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn format(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Error::Format {
            path: path.into(),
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

/// Reads a whole text file, naming it on failure.
pub(crate) fn read_text(path: &std::path::Path, action: &'static str) -> Result<String> {
    std::fs::read_to_string(path).map_err(|cause| Error::io(action, path, cause))
}

/// Parses TOML into `T`, turning serde's message into one that names the file and the key.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    text: &str,
) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let reason = e.message().to_string();
        let field = match e.span() {
            Some(span) => {
                let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                format!("line {line}")
            }
            None => String::new(),
        };
        Error::format(path, field, reason)
    })
}
