//! Helpers shared by the world tests.
#![allow(dead_code)]

use std::path::Path;
use twinpick_sim::{Scene, World};

/// A scene from its text (relative paths from the crate).
pub fn scene(text: &str) -> Scene {
    Scene::from_toml(text, Path::new("test-scene.toml")).expect("valid scene")
}

/// A world from scene text.
pub fn world(text: &str) -> World {
    World::new(scene(text)).expect("world builds")
}

/// One `[[object]]` table.
pub fn object(family: &str, instance: &str, xy: [f64; 2], yaw_deg: f64) -> String {
    format!(
        "[[object]]\nfamily = \"{family}\"\ninstance = \"{instance}\"\nxy_m = [{}, {}]\nyaw_deg = {yaw_deg}\n",
        xy[0], xy[1]
    )
}
