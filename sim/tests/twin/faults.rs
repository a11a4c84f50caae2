//! A scene's faults as the world injects them: the camera's stream down for a while, holes in
//! its depth over the objects, a close command lost once, a grip that gives mid-transfer, an
//! object pushed from under the tool, the belt's speed changed; each told as an event when it
//! takes effect.

use crate::support::{object, world};
use twinpick_frame::{Camera, CameraError};
use twinpick_robot::{Arm, ArmError, Gripper, GripperState, MoveSpeed, SafetyMode};
use twinpick_sim::scene::faults::FaultKind;
use twinpick_sim::scripted::{ScriptedPickConfig, pick_all};
use twinpick_sim::world::share;
use twinpick_sim::{EventKind, ObjectState, SimArm, SimGripper, World, XtionSim};

fn fault_times(w: &World, kind: FaultKind) -> Vec<f64> {
    w.events()
        .iter()
        .filter(|e| matches!(&e.kind, EventKind::Fault { fault, .. } if *fault == kind))
        .map(|e| e.time_s)
        .collect()
}

#[test]
fn the_camera_sends_nothing_while_its_stream_is_down_and_frames_after() {
    let shared = share(world(
        "[[fault]]\nkind = \"camera_dropout\"\nat_s = 0.5\nduration_s = 1.0\n",
    ));
    let mut camera = XtionSim::new(shared.clone()).expect("camera");
    camera.capture().expect("a frame before the dropout");
    shared.lock().expect("world").run_for(0.6);
    let err = camera.capture().expect_err("no frame in the dropout");
    assert!(matches!(err, CameraError::Disconnected(_)), "{err}");
    shared.lock().expect("world").run_for(1.0);
    camera.capture().expect("frames again after it");
    let w = shared.lock().expect("world");
    let at = fault_times(&w, FaultKind::CameraDropout);
    assert_eq!(at.len(), 1);
    assert!((at[0] - 0.5).abs() < 0.01, "{at:?}");
}

#[test]
fn a_lost_close_leaves_the_fingers_open_once() {
    let shared = share(world(
        "[[fault]]\nkind = \"gripper_no_close\"\nat_s = 0.2\n",
    ));
    let mut gripper = SimGripper::new(shared.clone());
    // Before the fault's time a close works.
    assert_eq!(
        gripper.close(6.0, 2.0).expect("closes"),
        GripperState::Closed
    );
    gripper.open(2.0).expect("opens");
    assert!(shared.lock().expect("world").time_s() > 0.2);
    assert_eq!(
        gripper.close(6.0, 2.0).expect("answers"),
        GripperState::Open
    );
    assert_eq!(
        gripper.close(6.0, 2.0).expect("closes"),
        GripperState::Closed
    );
    let w = shared.lock().expect("world");
    assert_eq!(fault_times(&w, FaultKind::GripperNoClose).len(), 1);
    assert_eq!(w.faults_due(), 0);
}

#[test]
fn two_gripper_faults_lose_two_closes() {
    let shared = share(world(
        "[[fault]]\nkind = \"gripper_no_close\"\nat_s = 0.0\n\
         [[fault]]\nkind = \"gripper_no_close\"\nbetween_s = [0.0, 0.01]\n",
    ));
    shared.lock().expect("world").run_for(0.05);
    let mut gripper = SimGripper::new(shared.clone());
    for expected in [GripperState::Open, GripperState::Open, GripperState::Closed] {
        assert_eq!(gripper.close(6.0, 2.0).expect("answers"), expected);
    }
}

#[test]
fn a_belt_fault_stops_the_belt_and_what_rides_it() {
    let mut w = world(&format!(
        "[conveyor]\nspeed_mps = 0.2\n{}[[fault]]\nkind = \"belt_speed\"\nbetween_s = [1.0, 2.0]\nseed = 9\nspeed_mps = 0.0\n",
        object("soda_can", "soda_can_1", [0.7, -0.8], 0.0)
    ));
    w.run_for(3.0);
    let at = fault_times(&w, FaultKind::BeltSpeed);
    assert_eq!(at.len(), 1);
    assert!((1.0..2.0).contains(&at[0]), "{at:?}");
    assert_eq!(w.belt_speed(), 0.0);
    let y = w.object_pose(0).expect("can").translation.y;
    w.run_for(1.0);
    let later = w.object_pose(0).expect("can").translation.y;
    assert!((later - y).abs() < 1e-3, "the can rode on {} m", later - y);
}

#[test]
fn a_protective_stop_fault_waits_for_the_arm_to_move() {
    let shared = share(world("[[fault]]\nkind = \"protective_stop\"\nat_s = 0.1\n"));
    shared.lock().expect("world").run_for(0.5);
    assert_eq!(
        shared.lock().expect("world").protective_stop(),
        None,
        "still arm"
    );
    let mut arm = SimArm::new(shared.clone());
    let mut goal = arm.joint_positions().expect("joints");
    goal[0] += 0.3;
    let speed = MoveSpeed {
        scale: 0.3,
        ..MoveSpeed::default()
    };
    let err = arm.move_joints(goal, speed, 10.0).expect_err("stopped");
    assert!(matches!(err, ArmError::ProtectiveStop(_)), "{err}");
    arm.unlock_protective_stop().expect("unlocks");
    arm.move_joints(goal, speed, 10.0)
        .expect("the same move goes once unlocked");
    let w = shared.lock().expect("world");
    assert_eq!(fault_times(&w, FaultKind::ProtectiveStop).len(), 1);
    assert_eq!(w.faults_due(), 0);
}

/// Of the pixels the render gives to objects, the share with a depth reading; and of the
/// others, the same.
fn depth_read(camera: &mut XtionSim) -> (f64, f64) {
    let (frame, ids) = camera.capture_with_ids().expect("frame");
    let (mut object, mut object_read, mut rest, mut rest_read) = (0, 0, 0, 0);
    for (i, id) in ids.iter().enumerate() {
        let read = frame.depth.metres_at(i).is_some();
        if *id >= twinpick_sim::camera::ID_FIRST_OBJECT {
            object += 1;
            object_read += usize::from(read);
        } else {
            rest += 1;
            rest_read += usize::from(read);
        }
    }
    assert!(object > 500, "the can covers {object} pixels");
    (
        object_read as f64 / object as f64,
        rest_read as f64 / rest as f64,
    )
}

#[test]
fn depth_holes_take_the_share_asked_of_the_objects_depth_and_nothing_else() {
    let shared = share(world(&format!(
        "{}[[fault]]\nkind = \"depth_holes\"\nat_s = 0.5\nduration_s = 1.0\nshare = 0.6\n",
        object("soda_can", "soda_can_1", [0.7, 0.0], 0.0)
    )));
    let mut camera = XtionSim::new(shared.clone()).expect("camera");
    let (can_before, rest_before) = depth_read(&mut camera);
    assert!(can_before > 0.9, "{can_before}");
    shared.lock().expect("world").run_for(0.6);
    let (can_holed, rest_holed) = depth_read(&mut camera);
    // Blocks of 8 pixels, each drawn: about the share asked, give or take the blocks' draw.
    assert!(
        (0.25..0.55).contains(&(can_holed / can_before)),
        "{can_holed} of the can read, {can_before} before"
    );
    assert!(
        (rest_holed - rest_before).abs() < 0.005,
        "{rest_holed} vs {rest_before}"
    );
    shared.lock().expect("world").run_for(1.0);
    let (can_after, _) = depth_read(&mut camera);
    assert!(can_after > 0.9, "{can_after}");
    let w = shared.lock().expect("world");
    assert_eq!(fault_times(&w, FaultKind::DepthHoles).len(), 1);
}

#[test]
fn a_grip_that_gives_mid_transfer_drops_the_object_and_closes_on_nothing() {
    let shared = share(world(&format!(
        "{}[[fault]]\nkind = \"grasp_slip\"\nat_s = 0.0\n",
        object("soda_can", "soda_can_1", [0.7, 0.0], 0.0)
    )));
    shared.lock().expect("world").run_for(0.5);
    let outcome = pick_all(&shared, &ScriptedPickConfig::default()).remove(0);
    assert!(
        outcome.grasped && outcome.slipped && !outcome.in_bin,
        "{outcome:?}"
    );
    let w = shared.lock().expect("world");
    assert_eq!(fault_times(&w, FaultKind::GraspSlip).len(), 1);
    assert_eq!(w.faults_due(), 0);
    // Nothing joined the can to the fingers: it lies where it fell, not in the gripper.
    assert_ne!(w.object_state(0), Some(ObjectState::Held));
}

#[test]
fn a_push_moves_the_object_the_tool_came_over_and_leaves_it_standing() {
    let shared = share(world(&format!(
        "{}[[fault]]\nkind = \"object_pushed\"\nat_s = 0.0\ndistance_m = 0.2\nseed = 4\n",
        object("soda_can", "soda_can_1", [0.7, 0.0], 0.0)
    )));
    shared.lock().expect("world").run_for(0.5);
    let before = shared.lock().expect("world").object_pose(0).expect("can");
    let outcome = pick_all(&shared, &ScriptedPickConfig::default()).remove(0);
    assert!(outcome.reached && !outcome.grasped, "{outcome:?}");
    let w = shared.lock().expect("world");
    let after = w.object_pose(0).expect("can");
    let moved = (after.translation.vector - before.translation.vector)
        .xy()
        .norm();
    assert!((moved - 0.2).abs() < 0.01, "moved {moved} m");
    let up = after.rotation * nalgebra::Vector3::z();
    assert!(up.z > 0.99, "tilted: {up:?}");
    assert_eq!(fault_times(&w, FaultKind::ObjectPushed).len(), 1);
    assert_eq!(w.faults_due(), 0);
}

/// The joints with the base turned `by_rad` from where the arm is, and how long the twin's
/// plan of that move takes at speed `scale`.
fn base_turn(arm: &SimArm, by_rad: f64, scale: f64) -> ([f64; 6], f64) {
    let start = arm.joint_positions().expect("joints");
    let mut goal = start;
    goal[0] += by_rad;
    let planned = arm.model.joint_move(start, goal, scale).expect("plans");
    (goal, planned.duration_secs)
}

#[test]
fn a_person_in_the_protective_field_holds_the_arm_on_its_path_until_they_leave() {
    let shared = share(world(
        "[[fault]]\nkind = \"person_enters\"\nat_s = 0.0\nclosest_m = 1.0\nduration_s = 3.0\n",
    ));
    let mut arm = SimArm::new(shared.clone());
    let (goal, planned) = base_turn(&arm, 1.0, 0.1);
    let speed = MoveSpeed {
        scale: 0.1,
        ..MoveSpeed::default()
    };
    // A timeout a second past the plan: the time the scanner held the arm is not the move's.
    arm.move_joints(goal, speed, planned + 1.0)
        .expect("the move goes on when the person leaves, and arrives");
    let reading = arm.safety().expect("reads");
    assert_eq!(reading.worst, SafetyMode::SafeguardStop);
    assert_ne!(reading.now, SafetyMode::SafeguardStop);
    let w = shared.lock().expect("world");
    // From the reduced field in, to the protective field, and back out through both.
    let modes: Vec<String> = w
        .events()
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::SafetyMode { mode, .. } => Some(mode.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(
        modes[..3],
        ["REDUCED", "SAFEGUARD_STOP", "REDUCED"].map(String::from),
        "{modes:?}"
    );
    // Held at least as long as the person stood in the protective field.
    assert!(w.slowed_s() > 3.0, "held back {} s", w.slowed_s());
    assert!(
        w.time_s() > planned + 3.0,
        "{} s for a {planned} s move",
        w.time_s()
    );
    assert!(w.protective_stop().is_none(), "{:?}", w.protective_stop());
}

#[test]
fn a_person_who_keeps_to_the_warning_field_only_slows_the_arm() {
    let shared = share(world(
        "[[fault]]\nkind = \"person_enters\"\nat_s = 0.0\nclosest_m = 2.0\nduration_s = 20.0\n",
    ));
    shared.lock().expect("world").run_for(3.0);
    let mut arm = SimArm::new(shared.clone());
    assert_eq!(arm.safety().expect("reads").now, SafetyMode::Reduced);
    let (goal, planned) = base_turn(&arm, 0.5, 0.3);
    let before = shared.lock().expect("world").time_s();
    arm.move_joints(goal, MoveSpeed::default(), planned + 1.0)
        .expect("arrives, slowly");
    let took = shared.lock().expect("world").time_s() - before;
    // At the scanner's 30 % the move takes about three times its plan.
    assert!(
        (2.8 * planned..3.8 * planned).contains(&took),
        "{took} s for a {planned} s move"
    );
}

#[test]
fn a_full_bin_breaks_its_sensor_beam_until_it_is_emptied() {
    let mut w = world(
        "[bin]\nfull_input = 2\n[[fault]]\nkind = \"bin_full\"\nat_s = 0.5\nduration_s = 1.0\n",
    );
    assert!(!w.bin_full() && w.digital_inputs() == 0);
    w.run_for(0.6);
    assert!(w.bin_full());
    assert_eq!(w.digital_inputs(), 1 << 2);
    w.run_for(1.0);
    assert!(!w.bin_full() && w.digital_inputs() == 0);
    assert_eq!(fault_times(&w, FaultKind::BinFull).len(), 1);
}

#[test]
fn an_object_reaching_the_beam_inside_the_bin_breaks_it_and_others_do_not() {
    // A bin laid round a stretch of the belt, so that objects stand in it as they are
    // placed: a standing can is 0.12 m tall, the beam runs along the rim.
    // Its floor 7 cm under the belt's surface, its rim as high as asked.
    let bin = |rim_z: f64| {
        format!(
            "[bin]\ncentre_m = [0.7, -0.6, -0.07]\nsize_m = [0.3, 0.3, {}]\n",
            rim_z + 0.07
        )
    };
    let can = |xy: [f64; 2]| object("soda_can", "soda_can_1", xy, 0.0);
    let settled = |text: String| {
        let mut w = world(&text);
        w.run_for(0.5);
        w
    };
    // The beam at 0.08 m crosses the can.
    assert!(settled(format!("{}{}", bin(0.08), can([0.7, -0.6]))).bin_full());
    // The beam at 0.23 m passes over it.
    assert!(!settled(format!("{}{}", bin(0.23), can([0.7, -0.6]))).bin_full());
    // A can beside the bin is not in it.
    assert!(!settled(format!("{}{}", bin(0.08), can([0.7, 0.3]))).bin_full());
}
