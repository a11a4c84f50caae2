//! The crate's error type. A bad scene, object file or mesh is an [`IoError`] or a
//! [`FormatError`], shared with the other crates: the field or line first, what was expected,
//! then the path. A robot description's problems come from the robot crate, which reads it.

pub use twinpick_files::{FormatError, IoError, Location};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error(transparent)]
    Io(#[from] IoError),
    /// A file that did not parse, or parsed but says something impossible; its location is
    /// the dotted path of the offending value (`object[2].xy_m`) or a line.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// A robot description the twin cannot build (missing link, unsupported joint).
    #[error(transparent)]
    Robot(#[from] twinpick_robot::Error),
    /// A scene that refers to something that does not exist (an unknown family or instance).
    #[error("{0}")]
    Reference(String),
    #[error("physics: {0}")]
    Physics(String),
    /// A rendered or received frame whose images and intrinsics do not hold together.
    #[error(transparent)]
    Frame(#[from] twinpick_frame::FrameError),
    /// The synthetic camera's renderer could not start or read a frame back.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// What the synthetic camera's renderer can fail at.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no GPU adapter ({0}): install a Vulkan driver; without a GPU, Mesa's software driver \
         (Debian: apt-get install mesa-vulkan-drivers)"
    )]
    NoAdapter(String),
    #[error("GPU device: {0}")]
    Device(String),
    #[error("reading the frame back: {0}")]
    Readback(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `path`'s value at `field` is not what it must be.
pub(crate) fn bad_field(
    path: &std::path::Path,
    field: impl Into<String>,
    reason: impl Into<String>,
) -> Error {
    FormatError::new(path, Location::Field(field.into()), reason).into()
}
