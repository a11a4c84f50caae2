//! A depth frame of a tabletop scene made by ray casting: a plane and upright cylinders,
//! spheres and yawed boxes resting on it, seen by a tilted Xtion-like camera.

use twinpick_perception::{CameraIntrinsics, DepthImage, RgbImage, RgbdFrame};

#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// Upright cylinder standing on the table at (x, y).
    Cylinder {
        x: f64,
        y: f64,
        radius: f64,
        height: f64,
    },
    Sphere {
        x: f64,
        y: f64,
        radius: f64,
    },
    /// Box standing on the table, turned by `yaw` about the table normal.
    Cuboid {
        x: f64,
        y: f64,
        size: [f64; 3],
        yaw: f64,
    },
}

impl Shape {
    /// Centre of the footprint on the table, in table coordinates (z = 0).
    pub fn footprint(&self) -> [f64; 3] {
        match *self {
            Shape::Cylinder { x, y, .. }
            | Shape::Sphere { x, y, .. }
            | Shape::Cuboid { x, y, .. } => [x, y, 0.0],
        }
    }
}

/// Table frame: z up, the table top is z = 0. The camera looks at the table's origin from
/// `height_m` with its optical axis tilted `tilt_deg` from straight down.
#[derive(Debug, Clone)]
pub struct Scene {
    pub shapes: Vec<Shape>,
    pub height_m: f64,
    pub tilt_deg: f64,
    pub table_half: [f64; 2],
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Scene {
    /// Rotation columns: the camera's x, y, z axes in the table frame; and the camera position.
    pub fn camera(&self) -> ([[f64; 3]; 3], [f64; 3]) {
        let t = self.tilt_deg.to_radians();
        // Optical axis: down and forward (+y). x stays the table's x; y = z × x.
        let z = [0.0, t.sin(), -t.cos()];
        let x = [1.0, 0.0, 0.0];
        let y = [
            z[1] * x[2] - z[2] * x[1],
            z[2] * x[0] - z[0] * x[2],
            z[0] * x[1] - z[1] * x[0],
        ];
        let d = self.height_m / t.cos();
        let position = [-z[0] * d, -z[1] * d, -z[2] * d];
        ([x, y, z], position)
    }

    /// A table-frame point in the camera frame.
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let (axes, c) = self.camera();
        let d = sub(p, c);
        [dot(axes[0], d), dot(axes[1], d), dot(axes[2], d)]
    }

    /// Renders depth in millimetres (0 = nothing hit) and an id image (-1 table, k shape, -2 none).
    pub fn render(&self, k: &CameraIntrinsics) -> (RgbdFrame, Vec<i32>) {
        let (axes, origin) = self.camera();
        let (w, h) = (k.width as usize, k.height as usize);
        let mut depth = vec![0u16; w * h];
        let mut ids = vec![-2i32; w * h];
        let mut rgb = vec![[40u8, 40, 40]; w * h];
        for v in 0..h {
            for u in 0..w {
                let dc = [(u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0];
                let dir =
                    [0, 1, 2].map(|i| axes[0][i] * dc[0] + axes[1][i] * dc[1] + axes[2][i] * dc[2]);
                let mut best = (f64::INFINITY, -2i32);
                if dir[2] < 0.0 {
                    let t = -origin[2] / dir[2];
                    let p = [origin[0] + t * dir[0], origin[1] + t * dir[1]];
                    if p[0].abs() <= self.table_half[0] && p[1].abs() <= self.table_half[1] {
                        best = (t, -1);
                    }
                }
                for (id, s) in self.shapes.iter().enumerate() {
                    if let Some(t) = hit(s, origin, dir)
                        && t < best.0
                    {
                        best = (t, id as i32);
                    }
                }
                if best.0.is_finite() {
                    // dc has z = 1, so the ray parameter is the depth along the optical axis.
                    depth[v * w + u] = (best.0 * 1000.0).round() as u16;
                    ids[v * w + u] = best.1;
                    rgb[v * w + u] = if best.1 < 0 {
                        [120, 120, 120]
                    } else {
                        [200, (40 * best.1) as u8, 30]
                    };
                }
            }
        }
        let image = RgbImage {
            width: k.width,
            height: k.height,
            pixels: rgb,
        };
        let frame = RgbdFrame::new(*k, DepthImage::Millimetres(depth), Some(image), 0.0)
            .expect("sizes agree");
        (frame, ids)
    }
}

fn hit(shape: &Shape, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
    let eps = 1e-9;
    let mut best: Option<f64> = None;
    let mut consider = |t: f64| {
        if t > eps && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    };
    match *shape {
        Shape::Cylinder {
            x,
            y,
            radius,
            height,
        } => {
            let (ox, oy) = (o[0] - x, o[1] - y);
            let a = d[0] * d[0] + d[1] * d[1];
            let b = 2.0 * (ox * d[0] + oy * d[1]);
            let c = ox * ox + oy * oy - radius * radius;
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 && a > 0.0 {
                for t in [
                    (-b - disc.sqrt()) / (2.0 * a),
                    (-b + disc.sqrt()) / (2.0 * a),
                ] {
                    let z = o[2] + t * d[2];
                    if (0.0..=height).contains(&z) {
                        consider(t);
                    }
                }
            }
            if d[2].abs() > eps {
                let t = (height - o[2]) / d[2];
                let (px, py) = (ox + t * d[0], oy + t * d[1]);
                if px * px + py * py <= radius * radius {
                    consider(t);
                }
            }
        }
        Shape::Sphere { x, y, radius } => {
            let oc = sub(o, [x, y, radius]);
            let a = dot(d, d);
            let b = 2.0 * dot(oc, d);
            let c = dot(oc, oc) - radius * radius;
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                consider((-b - disc.sqrt()) / (2.0 * a));
            }
        }
        Shape::Cuboid { x, y, size, yaw } => {
            let (s, c) = yaw.sin_cos();
            // Into the box frame: rotate by -yaw about z, centre at half height.
            let rel = sub(o, [x, y, size[2] / 2.0]);
            let lo = [c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], rel[2]];
            let ld = [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]];
            let (mut tn, mut tf) = (f64::NEG_INFINITY, f64::INFINITY);
            for k in 0..3 {
                let half = size[k] / 2.0;
                if ld[k].abs() < eps {
                    if lo[k].abs() > half {
                        return None;
                    }
                    continue;
                }
                let (t1, t2) = ((-half - lo[k]) / ld[k], (half - lo[k]) / ld[k]);
                tn = tn.max(t1.min(t2));
                tf = tf.min(t1.max(t2));
            }
            if tn <= tf {
                consider(tn);
            }
        }
    }
    best
}
