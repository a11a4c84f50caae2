//! What perception found in one frame or cloud, as `twinpick perceive` prints it: a line per
//! object for people, or one JSON object for programs.

use serde_json::{Value, json};
use twinpick_perception::classifier::Prediction;
use twinpick_perception::{Perception, RgbImage};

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

/// Digits 0-9 as 3x5 pixel glyphs, one row of three bits a line, top first.
const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b010, 0b010, 0b010],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

/// Outline colours, one per object in turn.
const PALETTE: [[u8; 3]; 6] = [
    [255, 64, 64],
    [64, 220, 64],
    [64, 128, 255],
    [255, 200, 0],
    [255, 64, 255],
    [0, 230, 230],
];

/// The colour image with each object's image box outlined and numbered as the text report
/// numbers it (`#3` is box 3), for looking at what perception found.
pub fn annotate(rgb: &RgbImage, result: &Perception) -> RgbImage {
    let mut out = rgb.clone();
    let (w, h) = (out.width as i64, out.height as i64);
    let mut put = |x: i64, y: i64, c: [u8; 3]| {
        if (0..w).contains(&x) && (0..h).contains(&y) {
            out.pixels[(y * w + x) as usize] = c;
        }
    };
    for (i, object) in result.objects.iter().enumerate() {
        let Some(r) = &object.image_region else {
            continue;
        };
        let colour = PALETTE[i % PALETTE.len()];
        let (x0, y0) = (i64::from(r.x) - 1, i64::from(r.y) - 1);
        let (x1, y1) = (i64::from(r.x + r.width), i64::from(r.y + r.height));
        for t in 0..2 {
            for x in x0 - t..=x1 + t {
                put(x, y0 - t, colour);
                put(x, y1 + t, colour);
            }
            for y in y0 - t..=y1 + t {
                put(x0 - t, y, colour);
                put(x1 + t, y, colour);
            }
        }
        // The number above the box's corner, each glyph pixel 2x2.
        let label: Vec<usize> = i
            .to_string()
            .bytes()
            .map(|b| usize::from(b - b'0'))
            .collect();
        let (lx, ly) = (x0, (y0 - 14).max(0));
        for (k, &d) in label.iter().enumerate() {
            for (row, bits) in DIGITS[d].iter().enumerate() {
                for col in 0..3 {
                    if bits >> (2 - col) & 1 == 1 {
                        let (px, py) = (lx + k as i64 * 8 + col * 2, ly + row as i64 * 2);
                        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            put(px + dx, py + dy, colour);
                        }
                    }
                }
            }
        }
    }
    out
}
