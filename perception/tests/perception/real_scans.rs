//! The real scans in ../shared/data: each loads, the table plane is found, and the labelled
//! mOSD objects come out of both clustering modes as the targets say.

use crate::support::data_dir;
use twinpick_perception::cluster::ClusteringMode;
use twinpick_perception::io::read_cloud;
use twinpick_perception::score::{match_centroids, mosd_objects, mosd_segments};
use twinpick_perception::{Pipeline, PipelineConfig};

fn run(file: &str, mode: ClusteringMode) -> (usize, usize, usize) {
    let path = data_dir().join(file);
    let cloud = read_cloud(&path).unwrap_or_else(|e| panic!("{e}"));
    let truth = mosd_objects(&cloud).expect("mOSD clouds carry a label field");
    let mut config = PipelineConfig::default();
    config.clustering.mode = mode;
    let result = Pipeline::new(config)
        .expect("valid")
        .run_cloud(&cloud)
        .expect("runs");
    let found: Vec<[f64; 3]> = result.objects.iter().map(|o| o.shape.centroid_m).collect();
    let m = match_centroids(&truth, &found, 0.05);
    let (matched, extra) = (m.matched, m.clusters - m.matched);
    eprintln!(
        "{file} {mode:?}: {matched} of {} objects, {extra} extra clusters",
        truth.len()
    );
    (truth.len(), matched, extra)
}

#[test]
fn every_real_scan_loads_and_has_its_table_plane() {
    for (file, points, finite, organised) in [
        (
            "table_scene_mug_stereo_textured.pcd",
            307_200,
            209_280,
            true,
        ),
        ("milk_cartoon_all_small_clorox.pcd", 307_200, 241_407, true),
        ("mOSD/test31.pcd", 307_200, 170_909, true),
        ("mOSD/test43.pcd", 170_986, 170_986, false),
        ("mOSD/test55.pcd", 307_200, 175_178, true),
    ] {
        let cloud = read_cloud(&data_dir().join(file)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(cloud.len(), finite, "{file}");
        assert!(cloud.colors.is_some(), "{file} has colour");
        assert_eq!(cloud.image_size.is_some(), organised, "{file}");
        if let Some(size) = cloud.image_size {
            assert_eq!(size.pixel_count(), points, "{file}");
        }
        let result = Pipeline::new(PipelineConfig::default())
            .expect("valid")
            .run_cloud(&cloud)
            .expect("runs");
        // The table is the largest plane: a fifth of the voxels at least, and it faces the camera.
        assert!(
            result.counts.plane_inliers * 5 > result.counts.voxels,
            "{file}: {:?}",
            result.counts
        );
        assert!(
            result.plane.offset > 0.3,
            "{file}: table {:?}",
            result.plane
        );
        assert!(!result.objects.is_empty(), "{file}");
    }
}

#[test]
fn mosd_labels_are_read() {
    let counts: Vec<usize> = ["test31", "test43", "test55"]
        .iter()
        .map(|f| {
            mosd_objects(&read_cloud(&data_dir().join(format!("mOSD/{f}.pcd"))).expect("loads"))
                .expect("labels")
                .len()
        })
        .collect();
    assert_eq!(counts, vec![3, 7, 14]);
}

#[test]
fn euclidean_mode_finds_at_least_what_pcl_finds() {
    // PCL's EuclideanClusterExtraction with the paper's settings: 1 of 3, 3 of 7, 9 of 14.
    for (file, pcl) in [
        ("mOSD/test31.pcd", 1),
        ("mOSD/test43.pcd", 3),
        ("mOSD/test55.pcd", 9),
    ] {
        let (_, matched, _) = run(file, ClusteringMode::Euclidean);
        assert!(matched >= pcl, "{file}: {matched} < PCL's {pcl}");
    }
}

#[test]
fn separating_mode_splits_touching_objects() {
    for (file, need) in [
        ("mOSD/test31.pcd", 3),
        ("mOSD/test43.pcd", 7),
        ("mOSD/test55.pcd", 14),
    ] {
        let (_, matched, extra) = run(file, ClusteringMode::Separate);
        assert!(
            matched >= need,
            "{file}: {matched} objects found, {need} needed"
        );
        assert_eq!(extra, 0, "{file}: {extra} spurious clusters");
    }
}

#[test]
fn the_separating_mode_on_the_mosd_scans_at_3_and_5_cm() {
    use twinpick_perception::score::Score;
    let mut config = PipelineConfig::default();
    config.clustering.mode = ClusteringMode::Separate;
    let pipeline = Pipeline::new(config).expect("valid");
    let (mut at3, mut at5, mut segments) = (Score::default(), Score::default(), Score::default());
    for file in ["mOSD/test31.pcd", "mOSD/test43.pcd", "mOSD/test55.pcd"] {
        let cloud = read_cloud(&data_dir().join(file)).unwrap_or_else(|e| panic!("{e}"));
        let truth = mosd_objects(&cloud).expect("labels");
        let apart = mosd_segments(&cloud).expect("labels");
        let found: Vec<[f64; 3]> = pipeline
            .run_cloud(&cloud)
            .expect("runs")
            .objects
            .iter()
            .map(|o| o.shape.centroid_m)
            .collect();
        let m3 = match_centroids(&truth, &found, 0.03);
        let m5 = match_centroids(&truth, &found, 0.05);
        let far: Vec<String> = m5
            .pairings
            .iter()
            .filter_map(|p| {
                p.distance_m
                    .filter(|d| *d > 0.01)
                    .map(|d| format!("object {}: {:.1} mm", p.object, d * 1e3))
            })
            .collect();
        eprintln!(
            "{file}: {} of {} within 3 cm, {} within 5 cm; beyond 1 cm: {far:?}",
            m3.matched, m3.objects, m5.matched
        );
        at3.add(&m3);
        at5.add(&m5);
        segments.add(&match_centroids(&apart, &found, 0.03));
    }
    eprintln!(
        "3 cm: recall {:.3}, precision {:.3}; 5 cm: recall {:.3}, precision {:.3}",
        at3.recall(),
        at3.precision(),
        at5.recall(),
        at5.precision()
    );
    eprintln!(
        "3 cm, disjoint parts apart: recall {:.3}, precision {:.3}",
        segments.recall(),
        segments.precision()
    );
    // Every object within 3 cm, one cluster each (24 of 24, of 24 clusters). Two bowls,
    // test43's and test55's, come as two pieces each, their outer wall and, beyond the near
    // rim, their inside, 4 and 2 cm apart, which the data set labels as separate segments; the
    // rims join them. Counted as segments, 22 of 26 are within 3 cm.
    assert_eq!(
        (at3.matched, at3.objects, at3.clusters),
        (24, 24, 24),
        "{at3:?}"
    );
    assert_eq!(segments.objects, 26, "{segments:?}");
    assert_eq!(at5.matched, 24, "every object within 5 cm");
}
