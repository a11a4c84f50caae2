//! Shared by the integration tests: the real data's location and a ray-cast tabletop scene
//! (ground truth from mOSD labels and the matching are the library's `score`).

#![allow(dead_code)]

pub mod raycast;

use std::path::PathBuf;

/// `../shared/data` beside the checkout (or `TWINPICK_DATA`).
pub fn data_dir() -> PathBuf {
    std::env::var_os("TWINPICK_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"),
        PathBuf::from,
    )
}
