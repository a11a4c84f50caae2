//! The shipped assets: the UR10 and gripper descriptions, the object families, the scenes and
//! the classifier, in `assets/` at the top of the checkout.

use std::path::PathBuf;

/// The `assets/` folder.
pub fn dir() -> PathBuf {
    twinpick_sim::scene::assets_dir()
}

/// The classifier the cell uses unless told otherwise.
pub fn shipped_model_dir() -> PathBuf {
    dir().join("models/twinpick")
}
