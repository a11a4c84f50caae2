//! Physical grasps: one instance of every family picked from the belt by the scripted pick
//! (ground-truth pose, the robot crate's moves, a force-limited close), held by friction alone
//! through lift and transfer, and released into the bin.

use crate::support::{object, world};
use twinpick_sim::objects::Catalog;
use twinpick_sim::scripted::{ScriptedPickConfig, pick_all};
use twinpick_sim::world::share;
use twinpick_sim::{EventKind, ObjectState};

#[test]
fn one_of_every_family_is_picked_into_the_bin() {
    let catalog = Catalog::load(&Catalog::default_dir()).expect("families");
    let mut failures = Vec::new();
    for family in &catalog.families {
        let instance = &family.spec.instances[0].name;
        let w = share(world(&object(family.name(), instance, [0.7, 0.0], 30.0)));
        w.lock().expect("world").run_for(0.5);
        let outcome = pick_all(&w, &ScriptedPickConfig::default()).remove(0);
        let w = w.lock().expect("world");
        let held = w.events().iter().any(|e| {
            matches!(
                e.kind,
                EventKind::StateChanged {
                    to: ObjectState::Held,
                    ..
                }
            )
        });
        if !(outcome.reached && outcome.grasped && outcome.lifted && outcome.in_bin && held) {
            failures.push(format!("{instance}: {outcome:?}"));
        }
        // Friction holds it: while held it rose with the TCP and nothing joined it to the
        // gripper (a joint would have left the object's state Held after the release).
        assert_ne!(w.object_state(0), Some(ObjectState::Held), "{instance}");
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn closing_on_nothing_reports_closed_and_opening_reaches_the_open_limit() {
    use twinpick_robot::{Gripper, GripperState};
    let shared = share(world(""));
    let mut gripper = twinpick_sim::SimGripper::new(shared.clone());
    assert_eq!(
        gripper.close(6.0, 3.0).expect("closes"),
        GripperState::Closed
    );
    assert_eq!(gripper.open(3.0).expect("opens"), GripperState::Open);
    let limits = shared.lock().expect("world").finger_limits();
    let q = shared.lock().expect("world").finger_positions();
    for (q, (open, _)) in q.iter().zip(limits) {
        assert!((q - open).abs() < 0.01, "{q} vs {open}");
    }
}
