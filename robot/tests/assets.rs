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
            panic!("{name}: {e} (regenerate with TWINPICK_WRITE_MESHES=1 cargo test --test assets)")
        });
        assert!(
            committed == text,
            "{name} differs from the generator's output"
        );
    }
}

#[test]
fn every_mesh_the_urdf_names_exists() {
    let urdf = assets().join("ur10/ur10.urdf");
    let robot = urdf_rs::read_file(&urdf).expect("parses");
    let mut named = 0;
    for link in &robot.links {
        for visual in &link.visual {
            if let urdf_rs::Geometry::Mesh { filename, .. } = &visual.geometry {
                assert!(assets().join("ur10").join(filename).exists(), "{filename}");
                named += 1;
            }
        }
    }
    assert_eq!(named, 7, "one mesh per moving link and the base");
}
