//! What perception found in one frame or cloud, as `twinpick perceive` prints it: a line per
//! object for people, or one JSON object for programs.

use serde_json::{Value, json};
use twinpick_perception::Perception;
use twinpick_perception::classifier::Prediction;

fn round(v: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (v * s).round() / s
}

fn r3(v: [f64; 3]) -> [f64; 3] {
    v.map(|x| round(x, 5))
}

/// The detections as one JSON object: `objects` (each with centroid, extent, box, oriented box,
/// points, image box and support centre where known, and the label and confidence from
/// `labels` where given), `plane`, `counts`, `stage_ms` and `total_ms`.
pub fn to_json(source: &str, result: &Perception, labels: &[Option<Prediction>]) -> Value {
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
    let mut value = json!({
        "input": source,
        "objects": objects,
        "plane": {"normal": r3(result.plane.normal), "offset": round(result.plane.offset, 5)},
        "counts": result.counts,
        "stage_ms": stage_ms,
        "total_ms": round(result.times.total_ms(), 3),
    });
    if let Some(objects) = value["objects"].as_array_mut() {
        for (o, p) in objects.iter_mut().zip(labels) {
            if let Some(p) = p {
                o["label"] = json!(p.label);
                o["confidence"] = json!(round(f64::from(p.confidence), 4));
            }
        }
    }
    value
}

/// The detections for people: a line per object, then the time of each stage.
pub fn to_text(source: &str, result: &Perception, labels: &[Option<Prediction>]) -> String {
    let mut out = String::new();
    let c = &result.counts;
    out += &format!(
        "{source}: {} objects ({} points, {} in ROI, {} voxels, {} on the plane, {} clustered)\n",
        result.objects.len(),
        c.input,
        c.roi,
        c.voxels,
        c.plane_inliers,
        c.remaining
    );
    let n = result.plane.normal;
    out += &format!(
        "plane: normal ({:.4}, {:.4}, {:.4}), offset {:.4} m\n",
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
        out += &format!("{line}\n");
    }
    let stages: Vec<String> = result
        .times
        .0
        .iter()
        .map(|(k, v)| format!("{k} {v:.2}"))
        .collect();
    out += &format!(
        "time (ms): {}  total {:.2}\n",
        stages.join("  "),
        result.times.total_ms()
    );
    out
}
