//! Render meshes of the object families, generated from their shape parameters: surfaces of
//! revolution for round things, a swept tube for bananas and mug handles, six faces for boxes.
//! Triangles wind counter-clockwise seen from outside; `uv` is in metres along the surface
//! (around, up), so a pattern's scale is metric whatever the object's size.

use super::family::Shape;
use std::f64::consts::{PI, TAU};

/// An indexed triangle mesh in the object's frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Around-the-axis resolution of round shapes.
const SEGMENTS: usize = 32;

fn f32x3(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

fn normalised(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n > 0.0 {
        [v[0] / n, v[1] / n, v[2] / n]
    } else {
        [0.0, 0.0, 1.0]
    }
}

impl Mesh {
    fn vertex(&mut self, p: [f64; 3], n: [f64; 3], uv: [f64; 2]) -> u32 {
        self.positions.push(f32x3(p));
        self.normals.push(f32x3(normalised(n)));
        self.uvs.push([uv[0] as f32, uv[1] as f32]);
        (self.positions.len() - 1) as u32
    }

    fn triangle(&mut self, a: u32, b: u32, c: u32) {
        let p = |i: u32| self.positions[i as usize];
        let (pa, pb, pc) = (p(a), p(b), p(c));
        let same = |x: [f32; 3], y: [f32; 3]| x == y;
        if !(same(pa, pb) || same(pb, pc) || same(pa, pc)) {
            self.triangles.push([a, b, c]);
        }
    }

    fn append(&mut self, other: Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend(other.positions);
        self.normals.extend(other.normals);
        self.uvs.extend(other.uvs);
        self.triangles.extend(
            other
                .triangles
                .into_iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }

    /// The volume enclosed, by the divergence theorem (positive when outward-facing).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].map(f64::from));
                let cross = [
                    b[1] * c[2] - b[2] * c[1],
                    b[2] * c[0] - b[0] * c[2],
                    b[0] * c[1] - b[1] * c[0],
                ];
                (a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2]) / 6.0
            })
            .sum()
    }

    /// Smallest and largest corner of the vertices.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }
}

/// A surface of revolution about z from a profile of `(radius, z)` points; each profile
/// segment is its own band, so creases between segments stay sharp. `smooth` gives each vertex
/// the normal `smooth(p)` instead (spheres, ellipsoids).
fn lathe(profile: &[(f64, f64)], smooth: Option<&dyn Fn([f64; 3]) -> [f64; 3]>) -> Mesh {
    let mut mesh = Mesh::default();
    let r_max = profile.iter().map(|p| p.0).fold(0.0, f64::max);
    for pair in profile.windows(2) {
        let ((r0, z0), (r1, z1)) = (pair[0], pair[1]);
        let (dr, dz) = (r1 - r0, z1 - z0);
        let mut rings = [[0u32; SEGMENTS + 1]; 2];
        for (ring, &(r, z)) in rings.iter_mut().zip([(r0, z0), (r1, z1)].iter()) {
            for (j, slot) in ring.iter_mut().enumerate() {
                let theta = TAU * j as f64 / SEGMENTS as f64;
                let (s, c) = theta.sin_cos();
                let p = [r * c, r * s, z];
                let n = match smooth {
                    Some(f) => f(p),
                    None => [dz * c, dz * s, -dr],
                };
                *slot = mesh.vertex(p, n, [theta * r_max, z]);
            }
        }
        for j in 0..SEGMENTS {
            let (a, b) = (rings[0][j], rings[0][j + 1]);
            let (c, d) = (rings[1][j + 1], rings[1][j]);
            mesh.triangle(a, b, c);
            mesh.triangle(a, c, d);
        }
    }
    mesh
}

/// A closed tube of varying radius along `path`, with flat caps. `frames` gives each path
/// point's two unit directions spanning the tube's cross-section, ordered so that
/// `first × second` points along the path.
fn sweep(path: &[[f64; 3]], radii: &[f64], frames: &[([f64; 3], [f64; 3])]) -> Mesh {
    let mut mesh = Mesh::default();
    let mut along = 0.0;
    let mut rings = Vec::with_capacity(path.len());
    for (k, (&p, (&r, &(u, w)))) in path.iter().zip(radii.iter().zip(frames)).enumerate() {
        if k > 0 {
            let q = path[k - 1];
            along += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        }
        let ring: Vec<u32> = (0..=SEGMENTS)
            .map(|j| {
                let phi = TAU * j as f64 / SEGMENTS as f64;
                let (s, c) = phi.sin_cos();
                let n = [
                    c * u[0] + s * w[0],
                    c * u[1] + s * w[1],
                    c * u[2] + s * w[2],
                ];
                let v = [p[0] + r * n[0], p[1] + r * n[1], p[2] + r * n[2]];
                mesh.vertex(v, n, [along, phi * r])
            })
            .collect();
        rings.push(ring);
    }
    for k in 0..rings.len() - 1 {
        for j in 0..SEGMENTS {
            let (a, b) = (rings[k][j], rings[k][j + 1]);
            let (c, d) = (rings[k + 1][j + 1], rings[k + 1][j]);
            mesh.triangle(a, b, c);
            mesh.triangle(a, c, d);
        }
    }
    for (end, sign) in [(0usize, -1.0), (path.len() - 1, 1.0)] {
        let (u, w) = frames[end];
        let t = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let n = [sign * t[0], sign * t[1], sign * t[2]];
        let p = path[end];
        let r = radii[end];
        let centre = mesh.vertex(p, n, [0.0, 0.0]);
        let rim: Vec<u32> = (0..=SEGMENTS)
            .map(|j| {
                let phi = TAU * j as f64 / SEGMENTS as f64;
                let (s, c) = phi.sin_cos();
                let v = [
                    p[0] + r * (c * u[0] + s * w[0]),
                    p[1] + r * (c * u[1] + s * w[1]),
                    p[2] + r * (c * u[2] + s * w[2]),
                ];
                mesh.vertex(v, n, [c * r, s * r])
            })
            .collect();
        for j in 0..SEGMENTS {
            if sign > 0.0 {
                mesh.triangle(centre, rim[j], rim[j + 1]);
            } else {
                mesh.triangle(centre, rim[j + 1], rim[j]);
            }
        }
    }
    mesh
}

/// A box of `size` resting on z = 0, centred in x and y.
pub fn cuboid(size: [f64; 3]) -> Mesh {
    let mut mesh = Mesh::default();
    let h = [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0];
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut n = [0.0; 3];
            n[axis] = sign;
            let corner = |s1: f64, s2: f64| {
                let mut p = [0.0; 3];
                p[axis] = sign * h[axis];
                p[a1] = s1 * h[a1];
                p[a2] = s2 * h[a2];
                p[2] += h[2];
                p
            };
            let quad = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
            let ids: Vec<u32> = quad
                .iter()
                .map(|&(s1, s2)| {
                    let p = corner(s1, s2);
                    mesh.vertex(p, n, [p[a1], p[a2]])
                })
                .collect();
            // (a1, a2, axis) is right-handed, so the quad runs counter-clockwise seen from +axis.
            if sign > 0.0 {
                mesh.triangle(ids[0], ids[1], ids[2]);
                mesh.triangle(ids[0], ids[2], ids[3]);
            } else {
                mesh.triangle(ids[0], ids[2], ids[1]);
                mesh.triangle(ids[0], ids[3], ids[2]);
            }
        }
    }
    mesh
}

/// Points and radii of a banana's centre line: an arc in the horizontal plane through the
/// origin's vertical, bulging towards +x, long along y, thinning towards the tips.
pub(crate) fn banana_centre_line(
    length_m: f64,
    radius_m: f64,
    bend_rad: f64,
    samples: usize,
) -> Vec<([f64; 3], f64)> {
    (0..=samples)
        .map(|k| {
            let s = k as f64 / samples as f64 - 0.5;
            let (x, y) = if bend_rad < 1e-6 {
                (0.0, s * length_m)
            } else {
                let bend_radius = length_m / bend_rad;
                let a = s * bend_rad;
                (bend_radius * (a.cos() - 1.0), bend_radius * a.sin())
            };
            let taper = 1.0 - 0.5 * (2.0 * s).abs().powi(3);
            ([x, y, radius_m], radius_m * taper)
        })
        .collect()
}

/// A closed cylinder along z from 0 to `height`.
pub fn cylinder(radius: f64, height: f64) -> Mesh {
    lathe(
        &[(0.0, 0.0), (radius, 0.0), (radius, height), (0.0, height)],
        None,
    )
}

/// A sphere of `radius` resting on z = 0.
pub fn sphere(radius: f64) -> Mesh {
    ellipsoid([radius; 3])
}

impl Mesh {
    /// Every vertex moved by `offset` (metres).
    pub fn shifted(mut self, offset: [f32; 3]) -> Mesh {
        for p in &mut self.positions {
            for k in 0..3 {
                p[k] += offset[k];
            }
        }
        self
    }
}

/// The render mesh of an instance's shape.
pub fn shape_mesh(shape: &Shape) -> Mesh {
    match *shape {
        Shape::Cylinder {
            radius_m: r,
            height_m: h,
        } => lathe(&[(0.0, 0.0), (r, 0.0), (r, h), (0.0, h)], None),
        Shape::Bottle {
            radius_m: r,
            height_m: h,
            neck_radius_m: rn,
            neck_height_m: hn,
            shoulder_height_m: hs,
        } => {
            let body = h - hn - hs;
            lathe(
                &[
                    (0.0, 0.0),
                    (r, 0.0),
                    (r, body),
                    (rn, body + hs),
                    (rn, h),
                    (0.0, h),
                ],
                None,
            )
        }
        Shape::Mug {
            radius_m: r,
            height_m: h,
            wall_m: w,
            handle_reach_m: reach,
        } => {
            let mut mesh = lathe(
                &[
                    (0.0, 0.0),
                    (r, 0.0),
                    (r, h),
                    (r - w, h),
                    (r - w, w),
                    (0.0, w),
                ],
                None,
            );
            mesh.append(mug_handle(r, h, reach));
            mesh
        }
        Shape::Bowl {
            top_radius_m: rt,
            bottom_radius_m: rb,
            height_m: h,
            wall_m: w,
        } => lathe(
            &[
                (0.0, 0.0),
                (rb, 0.0),
                (rt, h),
                (rt - w, h),
                (rb - w, w),
                (0.0, w),
            ],
            None,
        ),
        Shape::Sphere { radius_m: r } => ellipsoid([r, r, r]),
        Shape::Ellipsoid { radii_m } => ellipsoid(radii_m),
        Shape::Cuboid { size_m } => cuboid(size_m),
        Shape::Banana {
            length_m,
            radius_m,
            bend_rad,
        } => {
            let line = banana_centre_line(length_m, radius_m, bend_rad, 24);
            let path: Vec<[f64; 3]> = line.iter().map(|(p, _)| *p).collect();
            let radii: Vec<f64> = line.iter().map(|(_, r)| *r).collect();
            let frames: Vec<([f64; 3], [f64; 3])> = (0..path.len())
                .map(|k| {
                    let (a, b) = (path[k.saturating_sub(1)], path[(k + 1).min(path.len() - 1)]);
                    let t = normalised([b[0] - a[0], b[1] - a[1], 0.0]);
                    // Cross-section spanned by the horizontal normal and the vertical, with
                    // normal × up along the path.
                    ([-t[1], t[0], 0.0], [0.0, 0.0, 1.0])
                })
                .collect();
            sweep(&path, &radii, &frames)
        }
    }
}

fn ellipsoid(radii: [f64; 3]) -> Mesh {
    let [rx, ry, rz] = radii;
    let rings = 16;
    // A unit sphere's profile, scaled afterwards so the ellipsoid's normals stay exact.
    let profile: Vec<(f64, f64)> = (0..=rings)
        .map(|i| {
            let a = PI * i as f64 / rings as f64;
            (a.sin(), 1.0 - a.cos())
        })
        .map(|(r, z)| (if r.abs() < 1e-12 { 0.0 } else { r }, z))
        .collect();
    let unit = lathe(&profile, Some(&|p: [f64; 3]| [p[0], p[1], p[2] - 1.0]));
    let mut mesh = Mesh {
        triangles: unit.triangles,
        uvs: unit.uvs,
        ..Mesh::default()
    };
    for (p, n) in unit.positions.iter().zip(&unit.normals) {
        let q = [
            f64::from(p[0]) * rx,
            f64::from(p[1]) * ry,
            f64::from(p[2]) * rz,
        ];
        let m = [
            f64::from(n[0]) / rx,
            f64::from(n[1]) / ry,
            f64::from(n[2]) / rz,
        ];
        mesh.positions.push(f32x3(q));
        mesh.normals.push(f32x3(normalised(m)));
    }
    for uv in &mut mesh.uvs {
        uv[0] *= rx.max(ry) as f32;
        uv[1] *= rz as f32;
    }
    mesh
}

/// A half-ring handle on the mug's +x side, its ends sunk into the wall.
fn mug_handle(radius_m: f64, height_m: f64, reach_m: f64) -> Mesh {
    let tube = (height_m * 0.06).clamp(0.004, 0.008);
    let span = height_m * 0.3;
    let centre_z = height_m * 0.55;
    let samples = 16;
    let mut path = Vec::new();
    let mut frames = Vec::new();
    for k in 0..=samples {
        let a = -PI / 2.0 + PI * k as f64 / samples as f64;
        let (s, c) = a.sin_cos();
        path.push([
            radius_m - tube + (reach_m + tube) * c,
            0.0,
            centre_z + span * s,
        ]);
        // Tangent (-s, 0, c) = u × w with u the outward radial (c, 0, s) and w = +y.
        frames.push(([c, 0.0, s], [0.0, 1.0, 0.0]));
    }
    let radii = vec![tube; path.len()];
    sweep(&path, &radii, &frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn key(p: [f32; 3]) -> [i64; 3] {
        p.map(|v| (f64::from(v) * 1e6).round() as i64)
    }

    /// Every edge, by welded positions, is used once in each direction: no holes, consistent
    /// winding.
    fn assert_closed(mesh: &Mesh) {
        let mut edges: HashMap<([i64; 3], [i64; 3]), i32> = HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                let a = key(mesh.positions[t[k] as usize]);
                let b = key(mesh.positions[t[(k + 1) % 3] as usize]);
                *edges.entry((a, b)).or_default() += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(
                edges.get(&(b, a)).copied().unwrap_or(0),
                n,
                "edge {a:?} -> {b:?} not matched"
            );
        }
    }

    #[test]
    fn a_cylinder_is_closed_outward_and_of_the_right_volume() {
        let (r, h) = (0.033, 0.12);
        let mesh = shape_mesh(&Shape::Cylinder {
            radius_m: r,
            height_m: h,
        });
        assert_closed(&mesh);
        let exact = PI * r * r * h;
        // A 32-gon holds 0.64 % less area than its circle.
        let v = mesh.signed_volume();
        assert!((v / exact - 1.0).abs() < 0.01, "{v} vs {exact}");
        let (lo, hi) = mesh.bounds();
        assert!((f64::from(hi[2]) - h).abs() < 1e-6 && lo[2].abs() < 1e-6);
    }

    #[test]
    fn every_shape_is_closed_and_outward() {
        let shapes = [
            Shape::Bottle {
                radius_m: 0.033,
                height_m: 0.2,
                neck_radius_m: 0.014,
                neck_height_m: 0.035,
                shoulder_height_m: 0.04,
            },
            Shape::Bowl {
                top_radius_m: 0.07,
                bottom_radius_m: 0.04,
                height_m: 0.06,
                wall_m: 0.004,
            },
            Shape::Sphere { radius_m: 0.035 },
            Shape::Ellipsoid {
                radii_m: [0.03, 0.045, 0.028],
            },
            Shape::Cuboid {
                size_m: [0.06, 0.15, 0.2],
            },
            Shape::Banana {
                length_m: 0.18,
                radius_m: 0.018,
                bend_rad: 1.0,
            },
        ];
        for shape in &shapes {
            let mesh = shape_mesh(shape);
            assert_closed(&mesh);
            assert!(mesh.signed_volume() > 0.0, "{shape:?}");
            let (lo, hi) = mesh.bounds();
            assert!(lo[2].abs() < 1e-4, "{shape:?} rests on z = 0: {lo:?}");
            assert!(
                (f64::from(hi[2]) - shape.height_m()).abs() < 1e-4,
                "{shape:?}: {hi:?}"
            );
            for n in &mesh.normals {
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn the_mug_handle_sticks_out_on_plus_x() {
        let mesh = shape_mesh(&Shape::Mug {
            radius_m: 0.04,
            height_m: 0.095,
            wall_m: 0.004,
            handle_reach_m: 0.025,
        });
        assert_closed(&mesh);
        let (lo, hi) = mesh.bounds();
        assert!(
            f64::from(hi[0]) > 0.06 && f64::from(lo[0]) > -0.041,
            "{lo:?} {hi:?}"
        );
    }

    #[test]
    fn a_box_has_its_volume() {
        let mesh = shape_mesh(&Shape::Cuboid {
            size_m: [0.05, 0.14, 0.2],
        });
        assert_closed(&mesh);
        assert!((mesh.signed_volume() - 0.05 * 0.14 * 0.2).abs() < 1e-9);
    }
}
