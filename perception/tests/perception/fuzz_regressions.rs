//! Inputs the fuzzers (fuzz/) found, each once a failure: they must now read without a panic,
//! and whatever reads must write and read back to the same cloud.

use std::path::{Path, PathBuf};
use twinpick_perception::io::{pcd, ply};

fn cases(ext: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("regression folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files
}

#[test]
fn pcd_regressions_round_trip() {
    let files = cases("pcd");
    assert!(!files.is_empty());
    for path in files {
        let bytes = std::fs::read(&path).expect("reads");
        if let Ok(cloud) = pcd::parse(&bytes, &path) {
            assert!(
                cloud.points.iter().flatten().all(|v| v.is_finite()),
                "{}",
                path.display()
            );
            let again = pcd::encode(&cloud, pcd::PcdEncoding::Binary).expect("encodes");
            let back = pcd::parse(&again, &path).expect("reads back");
            assert_eq!(back, cloud, "{}", path.display());
        }
    }
}

#[test]
fn ply_regressions_round_trip() {
    let files = cases("ply");
    assert!(!files.is_empty());
    for path in files {
        let bytes = std::fs::read(&path).expect("reads");
        if let Ok(cloud) = ply::parse(&bytes, &path) {
            assert!(
                cloud.points.iter().flatten().all(|v| v.is_finite()),
                "{}",
                path.display()
            );
            let again = ply::encode(&cloud, ply::PlyEncoding::BinaryLittleEndian);
            assert_eq!(
                ply::parse(&again, &path).expect("reads back"),
                cloud,
                "{}",
                path.display()
            );
        }
    }
}
