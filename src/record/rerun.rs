//! The rerun names the recorder uses, from the SDK's own crates: `re_sdk` (the recording
//! stream, its file sink and its gRPC client for `--rerun-connect`) and `re_sdk_types` (the
//! archetypes). The `rerun` crate on top of them adds a viewer launcher, a data-platform client,
//! an entity store and two TLS crypto back ends, none of which writing a recording needs
//! (what they cost a cold build: docs/performance.md#builds).

pub use re_sdk::{AsComponents, RecordingStream, RecordingStreamBuilder, RecordingStreamError};
pub use re_sdk_types::archetypes::{
    Boxes3D, Clear, DepthImage, Image, LineStrips3D, Mesh3D, Pinhole, Points3D, Scalars, TextLog,
    Transform3D, TransformAxes3D, ViewCoordinates,
};
pub use re_sdk_types::components::{Color, FillMode, TextLogLevel};
pub use re_sdk_types::datatypes::{Quaternion, Rgba32};
