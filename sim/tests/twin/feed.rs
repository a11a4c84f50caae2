//! A feeder on a running belt: what it drops rides to the belt's end and falls into the reject
//! bin under it, each object counted there once it has landed; what leaves the cell is lost.

use crate::support::world;
use twinpick_sim::ObjectState;

const FED_BELT: &str = "[conveyor]\nspeed_mps = 0.3\n\
                        [reject_bin]\ncentre_m = [0.7, 1.5, -0.45]\nsize_m = [0.6, 0.8, 0.35]\n\
                        [feeder]\nrate_per_min = 15.0\nduration_s = 24.0\nseed = 4\n\
                        tipped_share = 0.3\n";

#[test]
fn what_the_feeder_drops_rides_off_the_end_into_the_reject_bin() {
    let mut w = world(FED_BELT);
    let fed = w.pending();
    assert!(fed >= 3, "{fed} objects to feed");
    // The last drop is at most 24 s in; the ride down the 2.4 m belt at 0.3 m/s takes 8 s.
    w.run_for(24.0 + 12.0);
    assert_eq!(w.pending(), 0, "every object fed");
    assert_eq!(w.object_count(), fed);
    let states: Vec<_> = (0..fed).map(|i| w.object_state(i)).collect();
    assert!(
        states.iter().all(|s| *s == Some(ObjectState::InRejectBin)),
        "{states:?}"
    );
}

#[test]
fn a_reject_bin_is_only_where_the_scene_puts_one() {
    let mut w = world(&FED_BELT.replace("[reject_bin]", "[bin]"));
    w.run_for(24.0 + 12.0);
    let states: Vec<_> = (0..w.object_count()).map(|i| w.object_state(i)).collect();
    assert!(
        states
            .iter()
            .all(|s| !matches!(s, Some(ObjectState::InRejectBin))),
        "{states:?}"
    );
}

#[test]
fn an_object_that_leaves_the_cell_is_lost_and_no_longer_stepped() {
    // Placed beyond the 10 m floor's edge, it falls past the floor.
    let mut w = world(&crate::support::object(
        "soda_can",
        "soda_can_1",
        [6.0, 0.0],
        0.0,
    ));
    w.run_for(2.0);
    assert_eq!(w.object_state(0), Some(ObjectState::Lost));
    let z = w.object_pose(0).expect("still known").translation.z;
    w.run_for(1.0);
    let later = w.object_pose(0).expect("still known").translation.z;
    assert_eq!(z, later, "a lost object is not stepped on");
    assert!(z < w.scene().floor_z_m - 0.5, "lost at z = {z} m");
}
