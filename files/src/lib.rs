//! What the file readers of every twinpick crate share, so that a bad input reads the same
//! wherever it is met: the place in the file first, then what was wrong or expected, then the
//! file's path, last.
//!
//! - [`IoError`]: a file that could not be read, written or created (`cannot read scene: No
//!   such file or directory (os error 2): cell.toml`);
//! - [`FormatError`]: a file whose content is not what its format expects, at a [`Location`]
//!   (`line 12: expected a number: cloud.pcd`, `conveyor.width_m: expected a positive number,
//!   got -1: cell.toml`);
//! - [`read_text`], [`read_bytes`], [`write()`], [`create_dir`]: the standard library's calls
//!   with the error naming the file and what was being done with it;
//! - [`parse_toml`], [`parse_json`], [`read_toml`], [`read_json`]: typed values out of TOML and
//!   JSON, with the line of the first problem; the readers fail as the caller's own error type.
//!
//! Each crate's own error type carries these two as variants (`Error::Io`, `Error::Format`)
//! beside what only it can get wrong.

#![forbid(unsafe_code)]

use serde::de::DeserializeOwned;
use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a file a problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Location {
    /// 1-based line of a text file or a text header.
    Line(usize),
    /// Byte offset into a binary file.
    Byte(usize),
    /// A point (or vertex) index in a cloud's data.
    Point(usize),
    /// The dotted path of a value in a structured file (`object[2].xy_m`).
    Field(String),
    /// A value's dotted path and the line it is written on.
    FieldAt { line: usize, field: String },
    /// The file as a whole.
    File,
}

impl Location {
    /// The dotted path of a value.
    pub fn field(path: impl Into<String>) -> Self {
        Location::Field(path.into())
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Byte(n) => write!(f, "byte {n}"),
            Location::Point(n) => write!(f, "point {n}"),
            Location::Field(path) => f.write_str(path),
            Location::FieldAt { line, field } => write!(f, "line {line}: {field}"),
            Location::File => Ok(()),
        }
    }
}

/// A file that could not be read, written or created. The OS error is part of the message and
/// not an error `source`, so it is said once however the error is printed.
#[derive(Debug, thiserror::Error)]
#[error("cannot {action}: {cause}: {}", path.display())]
pub struct IoError {
    /// What was being done, as a verb phrase: `read scene`, `write point cloud`.
    pub action: &'static str,
    pub path: PathBuf,
    pub cause: std::io::Error,
}

impl IoError {
    pub fn new(action: &'static str, path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        IoError {
            action,
            path: path.into(),
            cause,
        }
    }
}

/// A file whose content does not follow its format, or says something impossible.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct FormatError {
    pub path: PathBuf,
    pub at: Location,
    /// What is wrong, usually as what was expected and what was found.
    pub reason: String,
}

impl FormatError {
    pub fn new(path: impl Into<PathBuf>, at: Location, reason: impl Into<String>) -> Self {
        FormatError {
            path: path.into(),
            at,
            reason: reason.into(),
        }
    }
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.at != Location::File {
            write!(f, "{}: ", self.at)?;
        }
        write!(f, "{}: {}", self.reason, self.path.display())
    }
}

/// The whole file as text.
pub fn read_text(path: &Path, action: &'static str) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|cause| IoError::new(action, path, cause))
}

/// The whole file as bytes.
pub fn read_bytes(path: &Path, action: &'static str) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|cause| IoError::new(action, path, cause))
}

/// Writes `contents` as the whole file, replacing it.
pub fn write(path: &Path, action: &'static str, contents: impl AsRef<[u8]>) -> Result<(), IoError> {
    std::fs::write(path, contents).map_err(|cause| IoError::new(action, path, cause))
}

/// Creates the folder and its parents where missing.
pub fn create_dir(path: &Path, action: &'static str) -> Result<(), IoError> {
    std::fs::create_dir_all(path).map_err(|cause| IoError::new(action, path, cause))
}

/// `text` (the content of `path`) as a `T`: serde's message, at the line where TOML's parser or
/// the type's deserializer stopped.
pub fn parse_toml<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, FormatError> {
    toml::from_str(text).map_err(|e| {
        let at = match e.span() {
            Some(span) => {
                Location::Line(text[..span.start.min(text.len())].matches('\n').count() + 1)
            }
            None => Location::File,
        };
        FormatError::new(path, at, e.message().trim_end())
    })
}

/// `text` (the content of `path`) as a `T`, with serde_json's line.
pub fn parse_json<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, FormatError> {
    serde_json::from_str(text).map_err(|e| {
        // serde_json says where in its message too ("... at line 3 column 7"); keep the cause.
        let reason = e.to_string();
        let reason = match reason.rfind(" at line ") {
            Some(cut) => reason[..cut].to_string(),
            None => reason,
        };
        FormatError::new(path, Location::Line(e.line()), reason)
    })
}

/// Reads `path` as TOML into a `T`, failing as any error type that holds both kinds (each
/// crate's `Error`).
pub fn read_toml<T, E>(path: &Path, action: &'static str) -> Result<T, E>
where
    T: DeserializeOwned,
    E: From<IoError> + From<FormatError>,
{
    Ok(parse_toml(path, &read_text(path, action)?)?)
}

/// Reads `path` as JSON into a `T`, failing as any error type that holds both kinds.
pub fn read_json<T, E>(path: &Path, action: &'static str) -> Result<T, E>
where
    T: DeserializeOwned,
    E: From<IoError> + From<FormatError>,
{
    Ok(parse_json(path, &read_text(path, action)?)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Belt {
        width_m: f64,
        speed_mps: f64,
    }

    #[test]
    fn messages_put_the_place_first_and_the_path_last() {
        let e = FormatError::new(
            "cell.toml",
            Location::field("conveyor.width_m"),
            "expected a positive number, got -1",
        );
        assert_eq!(
            e.to_string(),
            "conveyor.width_m: expected a positive number, got -1: cell.toml"
        );
        let e = FormatError::new("cloud.pcd", Location::Line(12), "expected a number");
        assert_eq!(e.to_string(), "line 12: expected a number: cloud.pcd");
        let e = FormatError::new("cloud.pcd", Location::File, "no finite point");
        assert_eq!(e.to_string(), "no finite point: cloud.pcd");
        let e = IoError::new(
            "read scene",
            "missing.toml",
            std::io::Error::from(std::io::ErrorKind::NotFound),
        );
        assert!(e.to_string().starts_with("cannot read scene: "), "{e}");
        assert!(e.to_string().ends_with(": missing.toml"), "{e}");
    }

    #[test]
    fn toml_and_json_errors_name_the_line() {
        let path = Path::new("belt.toml");
        let e = parse_toml::<Belt>(path, "width_m = 0.6\nspeed_mps = \"fast\"\n").unwrap_err();
        assert_eq!(e.at, Location::Line(2), "{e}");
        assert!(e.reason.contains("invalid type"), "{e}");
        let e =
            parse_toml::<Belt>(path, "width_m = 0.6\nspeed_mps = 0.1\nlength_m = 2\n").unwrap_err();
        assert!(e.reason.contains("unknown field `length_m`"), "{e}");
        let e = parse_json::<Belt>(
            Path::new("belt.json"),
            "{\n  \"width_m\": 0.6,\n  \"speed_mps\": true\n}",
        )
        .unwrap_err();
        assert_eq!(e.at, Location::Line(3), "{e}");
        assert!(!e.reason.contains("at line"), "{e}");
    }

    #[test]
    fn reading_a_missing_file_names_it() -> Result<(), Box<dyn std::error::Error>> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("belt.toml");
        let missing = read_toml::<Belt, Box<dyn std::error::Error>>(&path, "read belt");
        let message = missing.map(|_| ()).unwrap_err().to_string();
        assert!(message.starts_with("cannot read belt: "), "{message}");
        write(&path, "write belt", "width_m = 0.6\nspeed_mps = 0.1\n")?;
        let belt: Belt = read_toml::<_, Box<dyn std::error::Error>>(&path, "read belt")?;
        assert_eq!(belt.width_m, 0.6);
        Ok(())
    }
}
