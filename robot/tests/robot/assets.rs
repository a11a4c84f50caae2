//! The committed robot assets are what the code generates and what the URDF names.

use std::path::PathBuf;

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

#[test]
fn committed_meshes_are_the_generators_output() {
    let dir = assets().join("ur10/meshes");
    if std::env::var_os("TWINPICK_WRITE_MESHES").is_some() {
        std::fs::create_dir_all(&dir).expect("mesh folder");
        for (name, text) in twinpick_robot::mesh::ur10_meshes() {
            std::fs::write(dir.join(name), text).expect("writes");
        }
    }
    for (name, text) in twinpick_robot::mesh::ur10_meshes() {
        let committed = std::fs::read_to_string(dir.join(&name)).unwrap_or_else(|e| {
            panic!("{name}: {e} (regenerate with TWINPICK_WRITE_MESHES=1 cargo test -p twinpick-robot --test robot assets)")
        });
        assert!(
            committed == text,
            "{name} differs from the generator's output"
        );
    }
}

#[test]
fn every_mesh_the_urdf_names_exists() {
    use twinpick_robot::description::{Geometry, RobotDescription};
    let robot = RobotDescription::from_file(&assets().join("ur10/ur10.urdf")).expect("reads");
    let meshes: Vec<_> = robot
        .links
        .iter()
        .flat_map(|link| &link.visuals)
        .filter_map(|visual| match &visual.geometry {
            Geometry::Mesh { path, .. } => Some(path),
            _ => None,
        })
        .collect();
    for path in &meshes {
        assert!(path.exists(), "{}", path.display());
    }
    assert_eq!(meshes.len(), 7, "one mesh per moving link and the base");
}

#[test]
fn the_gripper_closes_its_three_fingers_onto_the_axis() {
    use twinpick_robot::chain::SerialChain;
    let urdf = assets().join("gripper/three_finger.urdf");
    let tcp = SerialChain::from_urdf_file(&urdf, "gripper_base", "gripper_tcp").expect("chain");
    assert_eq!(tcp.dof(), 0);
    let tcp_z = tcp.forward(&[]).expect("no joints").translation.vector.z;
    assert!((tcp_z - 0.16).abs() < 1e-12);
    for i in 0..3 {
        let finger = SerialChain::from_urdf_file(&urdf, "gripper_base", &format!("finger_{i}_tip"))
            .expect("chain");
        assert_eq!(finger.dof(), 1);
        let joint = finger.movable().next().expect("one joint");
        assert_eq!((joint.lower, joint.max_effort), (-0.7, 1.5));
        let open = finger
            .forward(&[0.0])
            .expect("one value")
            .translation
            .vector;
        let wide = finger
            .forward(&[joint.lower])
            .expect("one value")
            .translation
            .vector;
        assert!(
            (wide.xy().norm() - (0.06 + 0.1 * 0.7f64.sin())).abs() < 1e-9,
            "{wide}"
        );
        let closed = finger
            .forward(&[joint.upper])
            .expect("one value")
            .translation
            .vector;
        assert!(
            (open.xy().norm() - 0.06).abs() < 1e-9 && (open.z - 0.16).abs() < 1e-9,
            "{open}"
        );
        // Closed on nothing, the tips meet on the axis (within a tenth of a millimetre).
        assert!(closed.xy().norm() < 1e-4, "finger {i}: {closed}");
    }
}
