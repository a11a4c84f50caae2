//! twinpick's perception: an RGB-D frame (or a stored cloud) in, located objects out.
//!
//! ```text
//! RgbdFrame ─back_project─► PointCloud ─roi─► ─voxel─► VoxelCloud ─ransac─► PlaneFit
//!      │                                                                     │ outliers
//!      │                 Euclidean (KD-tree) or separating clustering ◄──────┘
//!      │                                   │ clusters of voxel points
//!      │                                   ▼
//!      │        objects: centroid, extents, principal axes, image region, support centre
//!      └────────────────────────► crop: 64x64 RGB + depth arrays for the classifier
//! ```
//! [`pipeline`] writes that order once and times each stage. Each stage has its `XxxConfig`
//! (serde, `Default` with the spec's values) and a function from typed input to typed output.
//! [`io`] reads and writes PCD, PLY and RGB-D PNG pairs; every malformed input is an [`Error`]
//! naming the file and where it went wrong.

#![forbid(unsafe_code)]

pub mod classifier;
pub mod cloud;
mod disjoint;
pub mod error;
pub mod floor;
pub mod fragments;
pub mod frame;
pub mod geometry;
pub mod instance_metrics;
pub mod io;
pub mod kdtree;
pub mod plane_choice;
pub mod ransac;
pub mod rims;
pub use twinpick_rng as rng;
pub mod roi;
pub mod score;
pub mod voxel;
pub mod waist;

pub use cloud::{ImageSize, PointCloud};
pub use error::{Error, Result};
pub use frame::{Camera, CameraError, CameraIntrinsics, DepthImage, RgbImage, RgbdFrame};
pub mod cluster;
pub mod crop;
pub mod dataset;
pub mod normals;
pub mod objects;
pub mod pipeline;
pub mod search;
pub mod support;
#[cfg(test)]
mod test_shapes;

pub use pipeline::{DetectedObject, Perception, Pipeline, PipelineConfig, StageClouds};
