//! Segmentation scored on labelled data: the twin's rendered clutter sets (written here, each
//! frame with its instance labels) and real scans with a label field (mOSD's). Each labelled
//! object counts as found when a cluster's centroid lies within the match radius of its
//! visible centroid, one cluster per object; recall and precision are summed over frames, at
//! 3 cm (what a grasp needs) and 5 cm (the reference harness's radius). Beside them, the
//! measures unseen-object instance segmentation is published with (overlap and boundary
//! precision, recall and F per frame, masks paired by the Hungarian method; see
//! `twinpick_perception::instance_metrics`), from each object's pixels.

use crate::error::Result;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use twinpick_perception::instance_metrics::{
    LabelImage, MeanMeasures, boundary_tolerance_px, measure, mosd_labels, predicted_labels,
};
use twinpick_perception::io::read_cloud;
use twinpick_perception::io::rgbd::{
    read_depth_png, read_intrinsics, read_rgbd_pair, write_depth_png, write_rgb_png,
};
use twinpick_perception::score::{Matching, Score, match_centroids, mosd_objects, mosd_segments};
use twinpick_perception::{Pipeline, PipelineConfig};
use twinpick_sim::clutter::{ClutterConfig, LabelledObject, render_frame};

pub const MANIFEST: &str = "manifest.json";
pub const LABELS: &str = "labels.json";
/// The match radii reported, metres.
pub const RADII_M: [f64; 2] = [0.03, 0.05];

/// What a clutter set holds and which part of it tuning may look at.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClutterManifest {
    pub config: ClutterConfig,
    pub frames: usize,
    /// Frames from this index on are held out of all tuning.
    pub held_out_from: usize,
}

fn frame_dir(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("frame_{k:04}"))
}

/// Renders `frames` labelled frames into `dir`, the last `held_out` share of them held out.
pub fn write_clutter_set(
    dir: &Path,
    config: &ClutterConfig,
    frames: usize,
    held_out: f64,
    progress: &mut dyn FnMut(usize),
) -> Result<ClutterManifest> {
    twinpick_files::create_dir(dir, "create the clutter set's folder")?;
    for k in 0..frames {
        let labelled = render_frame(config, k as u64)?;
        let out = frame_dir(dir, k);
        twinpick_files::create_dir(&out, "create a frame's folder")?;
        let f = &labelled.frame;
        let k_ = f.intrinsics;
        let mm: Vec<u16> = (0..f.depth.len())
            .map(|i| {
                f.depth
                    .metres_at(i)
                    .map_or(0, |z| (f64::from(z) * 1000.0).round() as u16)
            })
            .collect();
        write_depth_png(&out.join("depth.png"), k_.width, k_.height, &mm)?;
        if let Some(rgb) = &f.rgb {
            write_rgb_png(&out.join("rgb.png"), rgb)?;
        }
        let ids: Vec<u16> = labelled.ids.iter().map(|&i| i.min(65535) as u16).collect();
        write_depth_png(&out.join("ids.png"), k_.width, k_.height, &ids)?;
        let intrinsics = toml::to_string(&k_).map_err(|e| crate::Error::Setting {
            what: "intrinsics",
            expected: "values TOML can hold",
            got: e.to_string(),
        })?;
        twinpick_files::write(&out.join("intrinsics.toml"), "write intrinsics", intrinsics)?;
        let labels =
            serde_json::to_string_pretty(&labelled.objects).map_err(|e| crate::Error::Setting {
                what: "labels",
                expected: "values JSON can hold",
                got: e.to_string(),
            })?;
        twinpick_files::write(&out.join(LABELS), "write the frame's labels", labels)?;
        progress(k + 1);
    }
    let manifest = ClutterManifest {
        config: config.clone(),
        frames,
        held_out_from: ((frames as f64) * (1.0 - held_out)).round() as usize,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| crate::Error::Setting {
        what: "manifest",
        expected: "values JSON can hold",
        got: e.to_string(),
    })?;
    twinpick_files::write(&dir.join(MANIFEST), "write the set's manifest", text)?;
    Ok(manifest)
}

/// The score of one part of what was scored, at each radius of [`RADII_M`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartScore {
    pub part: String,
    pub at: Vec<(f64, Score)>,
    /// The labelled objects of this part left unmatched at 3 cm, and where.
    pub misses: Vec<String>,
    /// The clusters matched to no labelled object at 3 cm: where, and how many points.
    pub extras: Vec<String>,
    /// The instance-segmentation measures, the frames' means.
    #[serde(default)]
    pub uois: MeanMeasures,
}

fn score_frame(truth: &[[f64; 3]], result: &twinpick_perception::Perception) -> Vec<Matching> {
    let found: Vec<[f64; 3]> = result.objects.iter().map(|o| o.shape.centroid_m).collect();
    RADII_M
        .iter()
        .map(|&r| match_centroids(truth, &found, r))
        .collect()
}

fn part(name: &str) -> PartScore {
    PartScore {
        part: name.to_string(),
        at: RADII_M.iter().map(|&r| (r, Score::default())).collect(),
        misses: Vec::new(),
        extras: Vec::new(),
        uois: MeanMeasures::default(),
    }
}

/// Adds one frame's instance-segmentation measures to `part`, when both the truth and the
/// result have pixels.
fn add_masks(
    part: &mut PartScore,
    truth: Option<LabelImage>,
    result: &twinpick_perception::Perception,
) {
    let Some(truth) = truth else {
        return;
    };
    let size = twinpick_perception::ImageSize {
        width: truth.width,
        height: truth.height,
    };
    if let Some(predicted) = predicted_labels(result, size) {
        part.uois
            .add(&measure(&truth, &predicted, boundary_tolerance_px(size)));
    }
}

/// A clutter frame's instance ids (`ids.png`: 100 + i for object i) as instance masks.
fn clutter_labels(path: &Path) -> Result<LabelImage> {
    let (width, height, ids) = read_depth_png(path)?;
    Ok(LabelImage {
        width,
        height,
        labels: ids
            .iter()
            .map(|&id| if id >= 100 { u32::from(id) - 99 } else { 0 })
            .collect(),
    })
}

fn add(
    part: &mut PartScore,
    source: &str,
    matchings: &[Matching],
    truth: &[[f64; 3]],
    result: &twinpick_perception::Perception,
) {
    for ((_, score), m) in part.at.iter_mut().zip(matchings) {
        score.add(m);
    }
    if let Some(m) = matchings.first() {
        for p in m.pairings.iter().filter(|p| p.cluster.is_none()) {
            let c = truth[p.object];
            part.misses.push(format!(
                "{source}: object {} at ({:+.3}, {:+.3}, {:.3}) m",
                p.object, c[0], c[1], c[2]
            ));
        }
        let mut used = vec![false; m.clusters];
        for c in m.pairings.iter().filter_map(|p| p.cluster) {
            used[c] = true;
        }
        for (k, o) in result.objects.iter().enumerate().filter(|(k, _)| !used[*k]) {
            let c = o.shape.centroid_m;
            part.extras.push(format!(
                "{source}: cluster {k} at ({:+.3}, {:+.3}, {:.3}) m, {} points",
                c[0], c[1], c[2], o.shape.points
            ));
        }
    }
}

/// Scores a clutter set (its tuning and held-out parts apart), or labelled clouds (one part).
pub fn score_paths(paths: &[PathBuf], config: &PipelineConfig) -> Result<Vec<PartScore>> {
    let pipeline = Pipeline::new(*config)?;
    let mut parts = Vec::new();
    let mut clouds = part("labelled clouds");
    let mut segments = part("labelled clouds, disjoint parts apart");
    for path in paths {
        if path.join(MANIFEST).is_file() {
            let manifest: ClutterManifest = twinpick_files::read_json::<_, crate::Error>(
                &path.join(MANIFEST),
                "read the set's manifest",
            )?;
            let mut tune = part(&format!(
                "{} tuning (frames 0-{})",
                path.display(),
                manifest.held_out_from.saturating_sub(1)
            ));
            let mut held = part(&format!(
                "{} held out (frames {}-{})",
                path.display(),
                manifest.held_out_from,
                manifest.frames.saturating_sub(1)
            ));
            for k in 0..manifest.frames {
                let dir = frame_dir(path, k);
                let labels: Vec<LabelledObject> = twinpick_files::read_json::<_, crate::Error>(
                    &dir.join(LABELS),
                    "read the frame's labels",
                )?;
                let truth: Vec<[f64; 3]> = labels.iter().map(|o| o.centroid_m).collect();
                let intrinsics = read_intrinsics(&dir.join("intrinsics.toml"))?;
                let frame = read_rgbd_pair(
                    Some(&dir.join("rgb.png")),
                    &dir.join("depth.png"),
                    intrinsics,
                )?;
                let result = pipeline.run_frame(&frame)?;
                let m = score_frame(&truth, &result);
                let target = if k < manifest.held_out_from {
                    &mut tune
                } else {
                    &mut held
                };
                add(target, &format!("frame {k}"), &m, &truth, &result);
                add_masks(target, Some(clutter_labels(&dir.join("ids.png"))?), &result);
            }
            parts.push(tune);
            parts.push(held);
        } else {
            let cloud = read_cloud(path)?;
            let Some(truth) = mosd_objects(&cloud) else {
                return Err(crate::Error::Setting {
                    what: "labelled cloud",
                    expected: "a clutter set folder, or a cloud with a mOSD label field",
                    got: format!("{} has no label field", path.display()),
                });
            };
            let result = pipeline.run_cloud(&cloud)?;
            let name = path.display().to_string();
            let m = score_frame(&truth, &result);
            add(&mut clouds, &name, &m, &truth, &result);
            add_masks(&mut clouds, mosd_labels(&cloud), &result);
            // The label field is there (mosd_objects found it), so the segments are too.
            let apart = mosd_segments(&cloud).unwrap_or_default();
            let m = score_frame(&apart, &result);
            add(&mut segments, &name, &m, &apart, &result);
        }
    }
    if clouds.at.iter().any(|(_, s)| s.frames > 0) {
        parts.push(clouds);
        parts.push(segments);
    }
    Ok(parts)
}

/// The scores as a Markdown table, one row per part and radius.
pub fn table(parts: &[PartScore]) -> String {
    let mut out = String::from(
        "| part | radius | frames | objects | clusters | matched | recall | precision |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in parts {
        for (r, s) in &p.at {
            out += &format!(
                "| {} | {:.0} cm | {} | {} | {} | {} | {:.3} | {:.3} |\n",
                p.part,
                r * 100.0,
                s.frames,
                s.objects,
                s.clusters,
                s.matched,
                s.recall(),
                s.precision()
            );
        }
    }
    out += "\nUnseen-object instance segmentation's measures (frames' means; boundaries within 0.3 % of the image diagonal):\n\n| part | frames | overlap P | R | F | boundary P | R | F | objects with F ≥ 0.75 |\n|---|---|---|---|---|---|---|---|---|\n";
    for p in parts.iter().filter(|p| p.uois.frames > 0) {
        let (o, b) = (p.uois.overlap, p.uois.boundary);
        out += &format!(
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} % |\n",
            p.part,
            p.uois.frames,
            o.precision,
            o.recall,
            o.f_measure,
            b.precision,
            b.recall,
            b.f_measure,
            100.0 * p.uois.objects_f75
        );
    }
    out
}
