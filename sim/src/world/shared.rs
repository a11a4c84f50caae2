//! One world shared by the backends (`SimArm`, `SimGripper`) and the camera: each locks it for
//! the steps it takes, as the real cell's arm, gripper and camera share one physical cell.

use super::World;
use std::sync::{Arc, Mutex, MutexGuard};

pub type SharedWorld = Arc<Mutex<World>>;

pub fn share(world: World) -> SharedWorld {
    Arc::new(Mutex::new(world))
}

/// The world, locked. A panic elsewhere while stepping leaves it as it was after its last whole
/// step, so a poisoned lock is taken over rather than passed on.
pub fn lock(world: &SharedWorld) -> MutexGuard<'_, World> {
    world
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}
