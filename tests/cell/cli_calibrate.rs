//! `twinpick calibrate` end to end: a known transform comes back, and bad files are named.

use crate::common::twinpick;

#[test]
fn recovers_a_translation_and_writes_the_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let points = dir.path().join("points.toml");
    // base = camera + (0.5, -0.25, 0.1): identity rotation.
    let corners = [
        [0.1, 0.0, 1.0],
        [-0.2, 0.1, 1.1],
        [0.0, -0.25, 0.9],
        [0.05, 0.05, 1.3],
    ];
    let mut text = String::new();
    for c in corners {
        text.push_str(&format!(
            "[[pair]]\ncamera = [{}, {}, {}]\nbase = [{}, {}, {}]\n",
            c[0],
            c[1],
            c[2],
            c[0] + 0.5,
            c[1] - 0.25,
            c[2] + 0.1
        ));
    }
    std::fs::write(&points, text).expect("writes");
    let out = dir.path().join("cal.toml");
    for method in ["least-squares", "four-point"] {
        let (code, stdout, stderr) = twinpick(&[
            "calibrate",
            points.to_str().expect("utf8"),
            "--method",
            method,
            "--out",
            out.to_str().expect("utf8"),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(
            stdout.contains("p[0.500000, -0.250000, 0.100000, 0.000000, 0.000000, 0.000000]"),
            "{stdout}"
        );
        assert!(stdout.contains("RMS residual 0.00 mm"), "{stdout}");
        let cal = twinpick_robot::Calibration::load(&out).expect("the cell can read it");
        assert!((cal.base_from_camera.translation.vector.x - 0.5).abs() < 1e-9);
    }
}

#[test]
fn bad_point_files_are_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let points = dir.path().join("points.toml");
    std::fs::write(&points, "[[pair]]\ncamera = [0, 0]\nbase = [0, 0, 0]\n").expect("writes");
    let (code, _, stderr) = twinpick(&["calibrate", points.to_str().expect("utf8")]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("points.toml") && stderr.contains("camera"),
        "{stderr}"
    );
    std::fs::write(&points, "[[pair]]\ncamera = [0, 0, 1]\nbase = [0, 0, 0]\n[[pair]]\ncamera = [0, 0, 1]\nbase = [0, 0, 0]\n[[pair]]\ncamera = [0, 0, 1]\nbase = [0, 0, 0]\n").expect("writes");
    let (code, _, stderr) = twinpick(&["calibrate", points.to_str().expect("utf8")]);
    assert_eq!(code, 2);
    assert!(stderr.contains("degenerate"), "{stderr}");
}
