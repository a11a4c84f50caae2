//! Colliders of the object families: compounds of rapier primitives that follow each shape
//! closely where fingers and the belt touch it (walls, rims, undersides), and convex hulls for
//! the curved fruit.

use super::family::Shape;
use super::mesh::banana_centre_line;
use crate::convert::y_to_z;
use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::SharedShape;
use std::f32::consts::TAU;

/// One part of a compound collider, in the object's frame.
pub type Part = (Pose, SharedShape);

fn upright(z: f32) -> Pose {
    Pose::from_parts(Vector::new(0.0, 0.0, z), y_to_z())
}

/// A convex frustum about z from `z0` (radius `r0`) to `z1` (radius `r1`).
fn frustum(r0: f32, z0: f32, r1: f32, z1: f32, segments: usize) -> Option<SharedShape> {
    let points: Vec<Vector> = (0..segments)
        .flat_map(|j| {
            let a = TAU * j as f32 / segments as f32;
            let (s, c) = a.sin_cos();
            [
                Vector::new(r0 * c, r0 * s, z0),
                Vector::new(r1 * c, r1 * s, z1),
            ]
        })
        .collect();
    SharedShape::convex_hull(&points)
}

/// The collider parts of a shape. `None` only where a convex hull degenerates, which the
/// family validation rules out.
pub fn shape_parts(shape: &Shape) -> Option<Vec<Part>> {
    let parts = match *shape {
        Shape::Cylinder { radius_m, height_m } => {
            let (r, h) = (radius_m as f32, height_m as f32);
            vec![(upright(h / 2.0), SharedShape::cylinder(h / 2.0, r))]
        }
        Shape::Bottle {
            radius_m,
            height_m,
            neck_radius_m,
            neck_height_m,
            shoulder_height_m,
        } => {
            let (r, h, rn, hn, hs) = (
                radius_m as f32,
                height_m as f32,
                neck_radius_m as f32,
                neck_height_m as f32,
                shoulder_height_m as f32,
            );
            let body = h - hn - hs;
            vec![
                (upright(body / 2.0), SharedShape::cylinder(body / 2.0, r)),
                (Pose::IDENTITY, frustum(r, body, rn, body + hs, 16)?),
                (upright(h - hn / 2.0), SharedShape::cylinder(hn / 2.0, rn)),
            ]
        }
        Shape::Mug {
            radius_m,
            height_m,
            handle_reach_m,
            ..
        } => {
            let (r, h, reach) = (radius_m as f32, height_m as f32, handle_reach_m as f32);
            let tube = (h * 0.06).clamp(0.004, 0.008);
            vec![
                (upright(h / 2.0), SharedShape::cylinder(h / 2.0, r)),
                (
                    Pose::from_translation(Vector::new(r + reach / 2.0, 0.0, h * 0.55)),
                    SharedShape::cuboid(reach / 2.0 + tube / 2.0, tube, h * 0.3 + tube),
                ),
            ]
        }
        Shape::Bowl {
            top_radius_m,
            bottom_radius_m,
            height_m,
            wall_m,
        } => {
            let (rt, rb, h, w) = (
                top_radius_m as f32,
                bottom_radius_m as f32,
                height_m as f32,
                wall_m as f32,
            );
            let mut parts = vec![(upright(w / 2.0), SharedShape::cylinder(w / 2.0, rb))];
            // The wall as slanted slabs around the axis, each a little wider than its share
            // of the circumference so neighbours overlap and leave no gap.
            let slabs = 16;
            let slant = ((rt - rb).powi(2) + h * h).sqrt();
            let tilt = (rt - rb).atan2(h);
            let mid_r = (rt + rb) / 2.0 - w / 2.0 * tilt.cos();
            let half_width = TAU * rt / slabs as f32 / 2.0 * 1.1;
            for j in 0..slabs {
                let a = TAU * j as f32 / slabs as f32;
                let rotation = rapier3d::math::Rotation::from_rotation_z(a)
                    * rapier3d::math::Rotation::from_rotation_y(tilt);
                let centre = Vector::new(mid_r * a.cos(), mid_r * a.sin(), h / 2.0);
                parts.push((
                    Pose::from_parts(centre, rotation),
                    SharedShape::cuboid(w / 2.0, half_width, slant / 2.0),
                ));
            }
            parts
        }
        Shape::Sphere { radius_m } => {
            let r = radius_m as f32;
            vec![(
                Pose::from_translation(Vector::new(0.0, 0.0, r)),
                SharedShape::ball(r),
            )]
        }
        Shape::Ellipsoid { radii_m } => {
            let [rx, ry, rz] = radii_m.map(|r| r as f32);
            let mut points = Vec::new();
            let (rings, segments) = (10, 16);
            for i in 0..=rings {
                let polar = std::f32::consts::PI * i as f32 / rings as f32;
                for j in 0..segments {
                    let a = TAU * j as f32 / segments as f32;
                    points.push(Vector::new(
                        rx * polar.sin() * a.cos(),
                        ry * polar.sin() * a.sin(),
                        rz * (1.0 - polar.cos()),
                    ));
                }
            }
            vec![(Pose::IDENTITY, SharedShape::convex_hull(&points)?)]
        }
        Shape::Cuboid { size_m } => {
            let [x, y, z] = size_m.map(|s| s as f32 / 2.0);
            vec![(
                Pose::from_translation(Vector::new(0.0, 0.0, z)),
                SharedShape::cuboid(x, y, z),
            )]
        }
        Shape::Banana {
            length_m,
            radius_m,
            bend_rad,
        } => {
            // Rounded boxes along the arc: a banana's cross-section is a rounded pentagon,
            // flat enough that it neither rolls on the belt nor twists out of three fingers
            // the way a round tube does.
            let line = banana_centre_line(length_m, radius_m, bend_rad, 5);
            line.windows(2)
                .map(|pair| {
                    let ((a, ra), (b, rb)) = (pair[0], pair[1]);
                    let r = ra.min(rb).max(radius_m * 0.5) as f32;
                    let (dx, dy) = ((b[0] - a[0]) as f32, (b[1] - a[1]) as f32);
                    let half_length = (dx * dx + dy * dy).sqrt() / 2.0;
                    let border = 0.3 * r;
                    let centre =
                        Vector::new((a[0] + b[0]) as f32 / 2.0, (a[1] + b[1]) as f32 / 2.0, r);
                    let heading = rapier3d::math::Rotation::from_rotation_z((-dx).atan2(dy));
                    (
                        Pose::from_parts(centre, heading),
                        SharedShape::round_cuboid(r - border, half_length, r - border, border),
                    )
                })
                .collect()
        }
    };
    Some(parts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::mesh::shape_mesh;
    use rapier3d::prelude::ColliderBuilder;

    fn aabb_of(shape: &Shape) -> ([f32; 3], [f32; 3]) {
        let collider = ColliderBuilder::compound(shape_parts(shape).expect("parts")).build();
        let aabb = collider.compute_aabb();
        (aabb.mins.into(), aabb.maxs.into())
    }

    #[test]
    fn colliders_fill_the_render_meshes_bounds() {
        let shapes = [
            Shape::Cylinder {
                radius_m: 0.033,
                height_m: 0.12,
            },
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
            let (lo, hi) = aabb_of(shape);
            let (mlo, mhi) = shape_mesh(shape).bounds();
            for k in 0..3 {
                // The bowl's slabs overhang its rim by up to half a wall; fruit hulls are
                // coarser than their meshes.
                assert!(
                    (lo[k] - mlo[k]).abs() < 0.006 && (hi[k] - mhi[k]).abs() < 0.006,
                    "{shape:?} axis {k}: collider {lo:?} {hi:?}, mesh {mlo:?} {mhi:?}"
                );
            }
            assert!(lo[2].abs() < 2e-3, "{shape:?} rests on z = 0: {lo:?}");
        }
    }
}
