//! The same scene and seed give bit-identical trajectories: every body's pose and velocity,
//! every joint, every event.

use crate::support::{object, world};
use twinpick_sim::scripted::{ScriptedPickConfig, pick_all};
use twinpick_sim::world::share;

fn run() -> (Vec<Vec<u32>>, Vec<u64>, String) {
    let scene = format!(
        "[conveyor]\nspeed_mps = 0.05\n{}[[random]]\nfamilies = [\"ball\", \"lemon\", \"soda_can\"]\ncount = 3\nregion_min_m = [0.55, -0.9]\nregion_max_m = [0.85, -0.6]\nseed = 11\nstart_s = 0.5\ninterval_s = 1.0\n",
        object("coffee_mug", "coffee_mug_2", [0.7, -0.1], 40.0)
    );
    let shared = share(world(&scene));
    let mut snapshots = Vec::new();
    {
        let mut w = shared.lock().expect("world");
        for _ in 0..4 {
            w.run_for(0.25);
            snapshots.push(w.state_bits());
        }
    }
    let outcomes = pick_all(&shared, &ScriptedPickConfig::default());
    let w = shared.lock().expect("world");
    snapshots.push(w.state_bits());
    let joints = w.joint_positions().iter().map(|q| q.to_bits()).collect();
    (snapshots, joints, format!("{outcomes:?}{:?}", w.events()))
}

#[test]
fn a_pick_run_twice_is_bit_identical() {
    let (a, qa, ea) = run();
    let (b, qb, eb) = run();
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(x == y, "snapshot {k} differs");
    }
    assert_eq!(qa, qb);
    assert_eq!(ea, eb);
    assert!(ea.contains("in_bin: true"), "the pick did something: {ea}");
}
