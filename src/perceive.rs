//! `twinpick perceive`: segmentation of one cloud or RGB-D frame, printed for people or as JSON.

use anyhow::{Context as _, Result, bail};
use clap::Args;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use twinpick_perception::classifier::Prediction;
use twinpick_perception::cluster::ClusteringMode;
use twinpick_perception::crop::{PixelBox, classifier_input};
use twinpick_perception::io::{read_cloud, rgbd};
use twinpick_perception::{CameraIntrinsics, Perception, Pipeline, PipelineConfig, RgbdFrame};

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick perceive ../shared/data/mOSD/test55.pcd --clustering separate\n  twinpick perceive --rgb rgb.png --depth depth.png --intrinsics intrinsics.toml --json\n  twinpick perceive --print-config > perception.toml"
)]
pub struct PerceiveArgs {
    /// A point cloud: .pcd (ascii, binary, binary_compressed) or .ply (ascii, binary_little_endian).
    #[arg(required_unless_present_any = ["depth", "print_config"], conflicts_with_all = ["rgb", "depth"])]
    pub input: Option<PathBuf>,
    /// Colour PNG registered to --depth (optional: without it objects have no colour).
    #[arg(long, requires = "depth")]
    pub rgb: Option<PathBuf>,
    /// 16-bit depth PNG in millimetres, 0 = no reading.
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Camera intrinsics for --depth (.toml or .json with fx, fy, cx, cy, width, height);
    /// default: the Asus Xtion's (fx = fy = 570.3422, cx = 319.5, cy = 239.5, 640x480).
    #[arg(long, requires = "depth")]
    pub intrinsics: Option<PathBuf>,
    /// Pipeline settings (TOML); missing keys take their defaults, see --print-config.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Clustering algorithm, overriding the config: `euclidean` (the paper's) or `separate`
    /// (also splits objects that touch).
    #[arg(long)]
    pub clustering: Option<ClusteringMode>,
    /// Classify each object with the two-stream network (needs --rgb): the shipped model, or
    /// --model.
    #[arg(long, requires = "rgb")]
    pub classify: bool,
    /// Model folder for --classify (default: assets/models/twinpick).
    #[arg(long, requires = "classify")]
    pub model: Option<PathBuf>,
    /// Print one JSON object (objects, stage_ms, total_ms) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Print the configuration that would be used, as TOML, and exit.
    #[arg(long)]
    pub print_config: bool,
}

pub fn load_config(path: Option<&Path>) -> Result<PipelineConfig> {
    let Some(path) = path else {
        return Ok(PipelineConfig::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config {}", path.display()))?;
    let config: PipelineConfig = toml::from_str(&text)
        .map_err(|e| anyhow::anyhow!("invalid config: {e}(file: {})", path.display()))?;
    Ok(config)
}

pub fn run(args: &PerceiveArgs) -> Result<()> {
    let mut config = load_config(args.config.as_deref())?;
    if let Some(mode) = args.clustering {
        config.clustering.mode = mode;
    }
    if args.print_config {
        print!("{}", toml::to_string(&config)?);
        return Ok(());
    }
    let pipeline = Pipeline::new(config).context("invalid pipeline configuration")?;
    let mut labels = Vec::new();
    let (source, result) = match (&args.input, &args.depth) {
        (Some(path), _) => {
            let cloud = read_cloud(path)?;
            (path.display().to_string(), pipeline.run_cloud(&cloud)?)
        }
        (None, Some(depth)) => {
            let intrinsics = match &args.intrinsics {
                Some(p) => rgbd::read_intrinsics(p)?,
                None => CameraIntrinsics::XTION,
            };
            let frame = rgbd::read_rgbd_pair(args.rgb.as_deref(), depth, intrinsics)?;
            let result = pipeline.run_frame(&frame)?;
            if args.classify {
                labels = classify_objects(&frame, &result, args.model.as_deref())?;
            }
            (depth.display().to_string(), result)
        }
        (None, None) => bail!("give a cloud file, or --depth (and optionally --rgb)"),
    };
    if args.json {
        let mut value = to_json(&source, &result);
        if let Some(objects) = value["objects"].as_array_mut() {
            for (o, p) in objects.iter_mut().zip(&labels) {
                if let Some(p) = p {
                    o["label"] = json!(p.label);
                    o["confidence"] = json!(round(f64::from(p.confidence), 4));
                }
            }
        }
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        print_text(&source, &result, &labels);
    }
    Ok(())
}

/// The class of each object that has an image region, in object order.
fn classify_objects(
    frame: &RgbdFrame,
    result: &Perception,
    model: Option<&Path>,
) -> Result<Vec<Option<Prediction>>> {
    let classifier = crate::classify::load_classifier(model)?;
    let rgb = frame.rgb.as_ref().context("--classify needs --rgb")?;
    let mut inputs = Vec::new();
    let mut owners = Vec::new();
    for (i, o) in result.objects.iter().enumerate() {
        if let Some(r) = &o.image_region {
            let region = PixelBox {
                x: r.x,
                y: r.y,
                width: r.width,
                height: r.height,
            };
            inputs.push(classifier_input(
                rgb,
                &frame.depth,
                region,
                &classifier.meta().crop,
            )?);
            owners.push(i);
        }
    }
    let mut labels = vec![None; result.objects.len()];
    for (i, p) in owners.into_iter().zip(classifier.classify(&inputs)?) {
        labels[i] = Some(p);
    }
    Ok(labels)
}

fn round(v: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (v * s).round() / s
}

fn r3(v: [f64; 3]) -> [f64; 3] {
    v.map(|x| round(x, 5))
}

pub fn to_json(source: &str, result: &Perception) -> Value {
    let objects: Vec<Value> = result
        .objects
        .iter()
        .map(|o| {
            let s = &o.shape;
            let mut obj = json!({
                "centroid": r3(s.centroid_m),
                "extent": r3([0, 1, 2].map(|k| s.aabb_max_m[k] - s.aabb_min_m[k])),
                "aabb_min": r3(s.aabb_min_m),
                "aabb_max": r3(s.aabb_max_m),
                "obb": {"center": r3(s.obb.center_m), "axes": s.obb.axes.map(r3), "extent": r3(s.obb.extent_m)},
                "points": s.points,
            });
            if let Some(r) = &o.image_region {
                obj["image_box"] = json!({"x": r.x, "y": r.y, "width": r.width, "height": r.height, "pixels": r.pixels});
            }
            if let Some(sup) = &o.support {
                obj["support_center"] = json!(r3(sup.center_on_plane_m));
                obj["support_method"] = json!(sup.method);
                obj["height"] = json!(round(sup.height_m, 5));
            }
            obj
        })
        .collect();
    let stage_ms: serde_json::Map<String, Value> = result
        .times
        .0
        .iter()
        .map(|(k, v)| (k.clone(), json!(round(*v, 3))))
        .collect();
    json!({
        "input": source,
        "objects": objects,
        "plane": {"normal": r3(result.plane.normal), "offset": round(result.plane.offset, 5)},
        "counts": result.counts,
        "stage_ms": stage_ms,
        "total_ms": round(result.times.total_ms(), 3),
    })
}

fn print_text(source: &str, result: &Perception, labels: &[Option<Prediction>]) {
    let c = &result.counts;
    println!(
        "{source}: {} objects ({} points, {} in ROI, {} voxels, {} on the plane, {} clustered)",
        result.objects.len(),
        c.input,
        c.roi,
        c.voxels,
        c.plane_inliers,
        c.remaining
    );
    let n = result.plane.normal;
    println!(
        "plane: normal ({:.4}, {:.4}, {:.4}), offset {:.4} m",
        n[0], n[1], n[2], result.plane.offset
    );
    for (i, o) in result.objects.iter().enumerate() {
        let s = &o.shape;
        let e = [0, 1, 2].map(|k| s.aabb_max_m[k] - s.aabb_min_m[k]);
        let mut line = format!(
            "#{i:<2} centroid ({:+.4}, {:+.4}, {:+.4}) m  extent {:.3} x {:.3} x {:.3} m  points {:>5}",
            s.centroid_m[0], s.centroid_m[1], s.centroid_m[2], e[0], e[1], e[2], s.points
        );
        if let Some(Some(p)) = labels.get(i) {
            line.push_str(&format!("  {} ({:.0} %)", p.label, p.confidence * 100.0));
        }
        if let Some(r) = &o.image_region {
            line.push_str(&format!(
                "  image box {}x{} at ({}, {})",
                r.width, r.height, r.x, r.y
            ));
        }
        if let Some(sup) = &o.support {
            let p = sup.center_on_plane_m;
            line.push_str(&format!(
                "  support centre ({:+.4}, {:+.4}, {:+.4}) [{:?}]",
                p[0], p[1], p[2], sup.method
            ));
        }
        println!("{line}");
    }
    let stages: Vec<String> = result
        .times
        .0
        .iter()
        .map(|(k, v)| format!("{k} {v:.2}"))
        .collect();
    println!(
        "time (ms): {}  total {:.2}",
        stages.join("  "),
        result.times.total_ms()
    );
}
