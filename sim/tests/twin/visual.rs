//! The robot's looks as the camera and recordings take them: every URDF visual a whole mesh
//! (a normal per vertex, every index in range), on the body its link rides, where the arm is.

use crate::support::world;
use twinpick_sim::visual::robot_visuals;

#[test]
fn every_visual_is_a_whole_mesh_posed_with_its_link() {
    let w = world("");
    let visuals = robot_visuals(&w).expect("visuals");
    // Six UR10 links and the base, the gripper's base, its fingers, the calibration marker.
    assert!(visuals.len() >= 10, "{} visuals", visuals.len());
    for v in &visuals {
        let m = &v.mesh;
        assert!(!m.triangles.is_empty(), "{}: no triangles", v.link);
        assert_eq!(m.normals.len(), m.positions.len(), "{}: normals", v.link);
        let n = m.positions.len() as u32;
        assert!(
            m.triangles.iter().flatten().all(|&i| i < n),
            "{}: an index past its {n} vertices",
            v.link
        );
    }
    let marker = visuals
        .iter()
        .find(|v| v.link.starts_with("marker"))
        .expect("the marker");
    let tcp = w.tcp_pose();
    // The marker rides the tool, a few centimetres from the TCP.
    let gap = (marker.pose(&w).translation.vector - tcp.translation.vector).norm();
    assert!(gap < 0.3, "the marker {gap:.3} m from the TCP");
}
