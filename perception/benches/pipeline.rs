//! Speed of each segmentation stage and of the whole pipeline, on the reference harness's
//! inputs (../shared/bench: synthetic 640x480 frames and the real scans, with their ROI boxes),
//! single-threaded and on two threads.
//!
//! `crop_to_centroids` runs the same stages with the same parameters as the PCL harness
//! (crop box, 5 mm voxel grid, RANSAC plane 1 cm / 1000 iterations, Euclidean clusters
//! 1.5 cm / 50..100000 points, centroids), so its time compares one to one with PCL's
//! `total_crop_to_centroids`.
//!
//! Inputs: the manifest `run_all.sh scenes` writes (`$TWINPICK_BENCH_MANIFEST`, default
//! `~/.cache/twinpick-bench/out/results/inputs.txt`); without it, the real scans alone.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::path::{Path, PathBuf};
use std::time::Duration;
use twinpick_perception::cloud::{PointCloud, mean_of};
use twinpick_perception::cluster::{
    ClusteringConfig, ClusteringMode, EuclideanConfig, cluster_objects, euclidean_clusters,
};
use twinpick_perception::frame::{BackProjectConfig, back_project};
use twinpick_perception::io::{read_cloud, rgbd};
use twinpick_perception::plane_choice::PlaneChoice;
use twinpick_perception::ransac::{PlaneConfig, fit_plane};
use twinpick_perception::roi::{RoiConfig, inside_indices};
use twinpick_perception::search::NeighbourIndex;
use twinpick_perception::voxel::{VoxelConfig, downsample_subset};
use twinpick_perception::{CameraIntrinsics, Pipeline, PipelineConfig};

struct Input {
    name: String,
    cloud: PointCloud,
    roi: RoiConfig,
    depth_png: Option<PathBuf>,
}

fn home() -> PathBuf {
    std::env::var_os("HOME").map_or_else(|| PathBuf::from("."), PathBuf::from)
}

fn inputs() -> Vec<Input> {
    let manifest = std::env::var_os("TWINPICK_BENCH_MANIFEST").map_or_else(
        || home().join(".cache/twinpick-bench/out/results/inputs.txt"),
        PathBuf::from,
    );
    let lines: Vec<String> = match std::fs::read_to_string(&manifest) {
        Ok(text) => text.lines().map(str::to_string).collect(),
        Err(_) => {
            eprintln!(
                "no manifest at {}: benching the real scans only",
                manifest.display()
            );
            let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
            [
                (
                    "mug_stereo",
                    "table_scene_mug_stereo_textured.pcd",
                    "-1 -1 0 1 1 1.5",
                ),
                (
                    "milk_kinect",
                    "milk_cartoon_all_small_clorox.pcd",
                    "-1 -1 0 1 1 1.6",
                ),
                ("mOSD_test31", "mOSD/test31.pcd", "-3 -3 0 3 3 3"),
                ("mOSD_test43", "mOSD/test43.pcd", "-3 -3 0 3 3 3"),
                ("mOSD_test55", "mOSD/test55.pcd", "-3 -3 0 3 3 3"),
            ]
            .iter()
            .map(|(n, f, roi)| format!("{n} {} {roi} 0", data.join(f).display()))
            .collect()
        }
    };
    lines
        .iter()
        .filter_map(|line| {
            let t: Vec<&str> = line.split_whitespace().collect();
            let [name, path, rest @ ..] = &t[..] else {
                return None;
            };
            let v: Vec<f64> = rest.iter().take(6).filter_map(|s| s.parse().ok()).collect();
            if v.len() != 6 {
                return None;
            }
            let cloud = read_cloud(Path::new(path)).unwrap_or_else(|e| panic!("{e}"));
            let png = PathBuf::from(path.replace(".pcd", "_depth.png"));
            Some(Input {
                name: name.to_string(),
                cloud,
                roi: RoiConfig::from_corners([v[0], v[1], v[2]], [v[3], v[4], v[5]]),
                depth_png: png.exists().then_some(png),
            })
        })
        .collect()
}

/// The PCL harness's stages, in its order, returning each cluster's centroid and size.
fn crop_to_centroids(cloud: &PointCloud, roi: &RoiConfig) -> Vec<([f64; 3], usize)> {
    let inside = inside_indices(cloud, roi);
    let voxels =
        downsample_subset(cloud, Some(&inside), &VoxelConfig::default()).expect("valid leaf");
    let fit = fit_plane(&voxels.cloud, &PlaneConfig::default()).expect("a plane");
    let rest = fit.outlier_points(&voxels.cloud);
    let index = NeighbourIndex::new(&rest);
    euclidean_clusters(&index, &EuclideanConfig::default())
        .iter()
        .filter_map(|c| Some((mean_of(c.iter().map(|&i| &rest[i as usize]))?, c.len())))
        .collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

fn benches(c: &mut Criterion) {
    let inputs = inputs();
    let pools = [(1, pool(1)), (2, pool(2))];
    // The clusters, to hold beside PCL's (`scripts/bench_vs_pcl.sh` reads this line).
    for input in &inputs {
        let sizes: Vec<usize> = crop_to_centroids(&input.cloud, &input.roi)
            .iter()
            .map(|(_, n)| *n)
            .collect();
        eprintln!("clusters {} {sizes:?}", input.name);
    }
    let mut group = c.benchmark_group("crop_to_centroids");
    for (threads, pool) in &pools {
        for input in &inputs {
            group.bench_function(BenchmarkId::new(format!("t{threads}"), &input.name), |b| {
                pool.install(|| b.iter(|| crop_to_centroids(&input.cloud, &input.roi)))
            });
        }
    }
    group.finish();

    // Each stage alone, single-threaded, on the first synthetic frame and on mOSD test55.
    let one = &pools[0].1;
    let mut group = c.benchmark_group("stage");
    for input in inputs
        .iter()
        .filter(|i| i.name == "synth0" || i.name == "mOSD_test55")
    {
        let n = &input.name;
        if let Some(png) = &input.depth_png {
            let frame = rgbd::read_rgbd_pair(
                None,
                png,
                CameraIntrinsics {
                    fx: 570.3,
                    fy: 570.3,
                    ..CameraIntrinsics::XTION
                },
            )
            .expect("depth png");
            group.bench_function(BenchmarkId::new("back_project", n), |b| {
                one.install(|| b.iter(|| back_project(&frame, &BackProjectConfig::default())))
            });
        }
        group.bench_function(BenchmarkId::new("roi", n), |b| {
            one.install(|| b.iter(|| inside_indices(&input.cloud, &input.roi)))
        });
        let inside = inside_indices(&input.cloud, &input.roi);
        group.bench_function(BenchmarkId::new("voxel", n), |b| {
            one.install(|| {
                b.iter(|| downsample_subset(&input.cloud, Some(&inside), &VoxelConfig::default()))
            })
        });
        let voxels =
            downsample_subset(&input.cloud, Some(&inside), &VoxelConfig::default()).expect("valid");
        group.bench_function(BenchmarkId::new("plane", n), |b| {
            one.install(|| b.iter(|| fit_plane(&voxels.cloud, &PlaneConfig::default())))
        });
        let fit = fit_plane(&voxels.cloud, &PlaneConfig::default()).expect("plane");
        let rest = fit.outlier_points(&voxels.cloud);
        group.bench_function(BenchmarkId::new("euclidean", n), |b| {
            one.install(|| {
                b.iter(|| {
                    euclidean_clusters(&NeighbourIndex::new(&rest), &EuclideanConfig::default())
                })
            })
        });
        group.bench_function(BenchmarkId::new("separate", n), |b| {
            one.install(|| {
                // As the pipeline runs the mode: regions, convexity, waists and fragments.
                let config = ClusteringConfig {
                    mode: ClusteringMode::Separate,
                    ..Default::default()
                };
                b.iter(|| cluster_objects(&NeighbourIndex::new(&rest), &fit.plane, 0.005, &config))
            })
        });
    }
    group.finish();

    // The whole pipeline as `twinpick perceive` runs it (with objects: extents, regions,
    // support centres), with each input's ROI.
    let mut group = c.benchmark_group("pipeline");
    for (threads, pool) in &pools {
        for input in &inputs {
            // PCL's plane rule, as the harness beside it runs.
            let mut config = PipelineConfig {
                roi: Some(input.roi),
                ..Default::default()
            };
            config.plane.choice = PlaneChoice::Largest;
            let pipeline = Pipeline::new(config).expect("valid");
            group.bench_function(BenchmarkId::new(format!("t{threads}"), &input.name), |b| {
                pool.install(|| b.iter(|| pipeline.run_cloud(&input.cloud).expect("runs")))
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = pipeline;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = benches
}
criterion_main!(pipeline);
