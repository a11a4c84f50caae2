//! Our KD-tree against kiddo's immutable tree on the query Euclidean clustering makes: every
//! point of a voxelised cloud (5 mm leaf, plane removed) asks for its neighbours within 1.5 cm.
//! Also the build. The cloud is mOSD test55's, through the pipeline's own stages.

use criterion::{Criterion, criterion_group, criterion_main};
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use std::path::Path;
use twinpick_perception::io::read_cloud;
use twinpick_perception::kdtree::KdTree;
use twinpick_perception::ransac::{PlaneConfig, fit_plane};
use twinpick_perception::voxel::{VoxelConfig, downsample};

fn cloud() -> Vec<[f32; 3]> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/mOSD/test55.pcd");
    let cloud = read_cloud(&path).unwrap_or_else(|e| panic!("{e}"));
    let voxels = downsample(&cloud, &VoxelConfig::default()).expect("valid");
    let fit = fit_plane(&voxels.cloud, &PlaneConfig::default()).expect("plane");
    fit.outliers.iter().map(|&i| voxels.cloud.points[i as usize]).collect()
}

fn benches(c: &mut Criterion) {
    let points = cloud();
    let r = 0.015f32;
    let ours = KdTree::new(&points);
    let theirs: ImmutableKdTree<f32, u32, 3, 32> = ImmutableKdTree::new_from_slice(&points);
    // Same answers first.
    let mut out = Vec::new();
    let mut total = 0usize;
    for p in &points {
        out.clear();
        ours.within(p, r, &mut out);
        let k = theirs.within_unsorted::<SquaredEuclidean>(p, r * r).len();
        assert_eq!(out.len(), k);
        total += k;
    }
    eprintln!("{} points, {:.1} neighbours per query", points.len(), total as f64 / points.len() as f64);
    c.bench_function("build/ours", |b| b.iter(|| KdTree::new(&points)));
    c.bench_function("build/kiddo", |b| b.iter(|| ImmutableKdTree::<f32, u32, 3, 32>::new_from_slice(&points)));
    c.bench_function("all_radius_queries/ours", |b| {
        b.iter(|| {
            let mut n = 0;
            for p in &points {
                out.clear();
                ours.within(p, r, &mut out);
                n += out.len();
            }
            n
        })
    });
    c.bench_function("all_radius_queries/kiddo", |b| {
        b.iter(|| points.iter().map(|p| theirs.within_unsorted::<SquaredEuclidean>(p, r * r).len()).sum::<usize>())
    });
}

criterion_group!(kdtree, benches);
criterion_main!(kdtree);
