//! Our KD-tree against kiddo's immutable tree, on what Euclidean clustering needs from it: the
//! cloud is mOSD test55 through the pipeline's own stages (5 mm voxels, plane removed), the
//! radius 1.5 cm. Measured: the build, one radius query per point, and the whole clustering
//! (kiddo: PCL's flood fill, a query per point; ours: leaf-against-leaf pairs into union-find).

use criterion::{Criterion, criterion_group, criterion_main};
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use std::path::Path;
use twinpick_perception::cluster::euclidean::connected_components;
use twinpick_perception::io::read_cloud;
use twinpick_perception::kdtree::KdTree;
use twinpick_perception::ransac::{PlaneConfig, fit_plane};
use twinpick_perception::search::NeighbourIndex;
use twinpick_perception::voxel::{VoxelConfig, downsample};

fn cloud() -> Vec<[f32; 3]> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/mOSD/test55.pcd");
    let cloud = read_cloud(&path).unwrap_or_else(|e| panic!("{e}"));
    let voxels = downsample(&cloud, &VoxelConfig::default()).expect("valid");
    let fit = fit_plane(&voxels.cloud, &PlaneConfig::default()).expect("plane");
    fit.outlier_points(&voxels.cloud)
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
    eprintln!(
        "{} points, {:.1} neighbours per query",
        points.len(),
        total as f64 / points.len() as f64
    );
    c.bench_function("build/ours", |b| b.iter(|| KdTree::new(&points)));
    c.bench_function("build/kiddo", |b| {
        b.iter(|| ImmutableKdTree::<f32, u32, 3, 32>::new_from_slice(&points))
    });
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
        b.iter(|| {
            points
                .iter()
                .map(|p| theirs.within_unsorted::<SquaredEuclidean>(p, r * r).len())
                .sum::<usize>()
        })
    });
}

/// PCL's EuclideanClusterExtraction over kiddo: breadth-first flood fill, a query per point.
fn kiddo_flood_fill(
    tree: &ImmutableKdTree<f32, u32, 3, 32>,
    points: &[[f32; 3]],
    r: f32,
) -> Vec<Vec<u32>> {
    let mut seen = vec![false; points.len()];
    let mut clusters = Vec::new();
    for seed in 0..points.len() {
        if seen[seed] {
            continue;
        }
        seen[seed] = true;
        let mut members = vec![seed as u32];
        let mut head = 0;
        while head < members.len() {
            let p = points[members[head] as usize];
            head += 1;
            for n in tree.within_unsorted::<SquaredEuclidean>(&p, r * r) {
                if !seen[n.item as usize] {
                    seen[n.item as usize] = true;
                    members.push(n.item);
                }
            }
        }
        clusters.push(members);
    }
    clusters
}

fn clustering(c: &mut Criterion) {
    let points = cloud();
    let r = 0.015f32;
    let theirs: ImmutableKdTree<f32, u32, 3, 32> = ImmutableKdTree::new_from_slice(&points);
    let sorted = |mut cs: Vec<Vec<u32>>| {
        for c in &mut cs {
            c.sort_unstable();
        }
        cs.sort();
        cs
    };
    assert_eq!(
        sorted(kiddo_flood_fill(&theirs, &points, r)),
        sorted(connected_components(&NeighbourIndex::new(&points), r))
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    c.bench_function("euclidean_clustering/kiddo_flood_fill", |b| {
        b.iter(|| kiddo_flood_fill(&ImmutableKdTree::new_from_slice(&points), &points, r))
    });
    c.bench_function("euclidean_clustering/ours", |b| {
        pool.install(|| b.iter(|| connected_components(&NeighbourIndex::new(&points), r)))
    });
}

criterion_group!(kdtree, benches, clustering);
criterion_main!(kdtree);
