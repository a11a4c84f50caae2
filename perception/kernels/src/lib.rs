//! The hand-written CPU kernels the classifier runs, on plain `f32` slices: no tensors, no
//! burn, no images. With the OpenNI2 binding (`twinpick-openni2`) it is the only crate of the
//! workspace allowed `unsafe`: every block of it says, in a `SAFETY` comment, why it holds.
//!
//! Inference (batch norm already folded into the weights), channels-last maps:
//! - [`conv`]: a convolution with its shift, ReLU and 2x2 pooling, one `gemm` product per tile
//!   of im2col patches; it hands the first layers (3 or 1 input channels) to a direct AVX-512
//!   kernel;
//! - [`amx`]: the same layer on Intel AMX tiles, in split bf16 with f32 sums, where the CPU
//!   has them (asked at run time) and the layer's shape suits them;
//! - [`dense`]: the fully connected layers as streams over blocked f32 or f16 weights;
//! - [`shape`]: a layer's shape and its cut into tiles and bands, which all of them size by.
//!
//! Training (the ops behind the classifier's burn autodiff extension):
//! - [`train_conv`]: the valid convolution and its weight and input gradients, with the
//!   output's batch [`moments`] taken tile by tile;
//! - [`train_norm`]: batch norm with the batch's statistics, ReLU, pooling and dropout in one
//!   pass forward and two back;
//! - [`train_dense`]: the FC with its ReLU and its gradients.
//!
//! Beside them: [`reuse_freed_buffers`], the allocator policy a binary that runs these kernels
//! sets once at start. Dropout draws from `twinpick-rng`, the project's seeded generator.

pub mod amx;
pub mod conv;
pub mod dense;
mod direct;
mod matmul;
mod memory;
pub mod moments;
pub mod shape;
pub mod train_conv;
pub mod train_dense;
pub mod train_norm;

pub use memory::reuse_freed_buffers;
