//! The two-stream RGB-D classifier (spec section 4) on burn: the network, its summary, the
//! model files, inference, stage-wise training and leave-one-instance-out evaluation.

pub mod batch;
pub mod classify;
pub mod device;
pub mod draws;
pub mod eval;
mod flex;
pub mod fused;
pub mod model;
pub mod sgd;
pub mod store;
pub mod summary;
pub mod train;
pub mod train_ops;

pub use classify::{Classifier, ClassifierConfig, Prediction};
pub use model::TwoStream;
