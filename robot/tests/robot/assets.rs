//! The committed robot assets are what the code generates and what the URDF names.

use std::path::PathBuf;

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

/// A mesh file's name and its OBJ text.
type MeshFile = (String, String);

/// Each arm the assets ship: its folder, its URDF and its meshes' generator.
fn arms() -> [(&'static str, &'static str, Vec<MeshFile>); 2] {
    [
        ("ur10", "ur10.urdf", twinpick_robot::mesh::ur10_meshes()),
        ("ur10e", "ur10e.urdf", twinpick_robot::mesh::ur10e_meshes()),
    ]
}

#[test]
fn committed_meshes_are_the_generators_output() {
    for (arm, _, meshes) in arms() {
        let dir = assets().join(arm).join("meshes");
        if std::env::var_os("TWINPICK_WRITE_MESHES").is_some() {
            std::fs::create_dir_all(&dir).expect("mesh folder");
            for (name, text) in &meshes {
                std::fs::write(dir.join(name), text).expect("writes");
            }
        }
        for (name, text) in meshes {
            let committed = std::fs::read_to_string(dir.join(&name)).unwrap_or_else(|e| {
                panic!("{arm}/{name}: {e} (regenerate with TWINPICK_WRITE_MESHES=1 cargo test -p twinpick-robot --test robot assets)")
            });
            assert!(
                committed == text,
                "{arm}/{name} differs from the generator's output"
            );
        }
    }
}

#[test]
fn every_mesh_the_urdf_names_exists() {
    use twinpick_robot::description::{Geometry, RobotDescription};
    for (arm, urdf, _) in arms() {
        let robot = RobotDescription::from_file(&assets().join(arm).join(urdf)).expect("reads");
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
        assert_eq!(
            meshes.len(),
            7,
            "{arm}: one mesh per moving link and the base"
        );
    }
}

#[test]
fn each_arm_s_urdf_is_its_controller_s_kinematics() {
    use twinpick_robot::chain::SerialChain;
    use twinpick_robot::ur::{UrParameters, forward};
    for (arm, urdf, params) in [
        ("ur10", "ur10.urdf", UrParameters::UR10),
        ("ur10e", "ur10e.urdf", UrParameters::UR10E),
    ] {
        let chain = SerialChain::from_urdf_file(&assets().join(arm).join(urdf), "base", "tool0")
            .expect("chain");
        for q in [
            [0.0; 6],
            [0.3, -1.4, 1.6, -1.8, -1.57, 0.2],
            [-2.0, -0.5, 2.5, 0.4, 1.0, -3.0],
        ] {
            let from_urdf = chain.forward(&q).expect("six joints");
            let from_dh = forward(&params, &q);
            let d = (from_urdf.translation.vector - from_dh.translation.vector).norm();
            let r = from_urdf.rotation.angle_to(&from_dh.rotation);
            assert!(d < 1e-9 && r < 1e-9, "{arm} at {q:?}: {d} m, {r} rad apart");
        }
    }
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
