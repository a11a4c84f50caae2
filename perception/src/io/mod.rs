//! File formats: PCD, PLY and RGB-D PNG pairs.

mod lines;
pub mod lzf;
pub mod pcd;
pub mod ply;
pub mod rgbd;

use crate::cloud::PointCloud;
use crate::error::{FormatError, Location, Result};
use std::path::Path;

/// Reads a `.pcd` or `.ply` cloud, chosen by extension.
pub fn read_cloud(path: &Path) -> Result<PointCloud> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("pcd") => pcd::read(path),
        Some("ply") => ply::read(path),
        _ => Err(FormatError::new(
            path,
            Location::File,
            "unknown cloud format: expected a .pcd or .ply file",
        )
        .into()),
    }
}
