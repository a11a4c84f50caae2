//! Horizontal cross-sections of the shapes, where the fingers close on them (the robot crate's
//! [`Section`], which places the gripper's axis so that every finger meets it at once).

use super::family::Shape;
pub use twinpick_robot::section::Section;

impl Shape {
    /// The section `height_m` above the shape's base, for the shapes whose section there is
    /// convex and simple: cylinders, bottles below the shoulder, spheres, ellipsoids, boxes.
    /// `None` for the others (a mug's handle, a bowl's rim, a banana's arc) and for heights
    /// outside the shape.
    pub fn section_at(&self, height_m: f64) -> Option<Section> {
        if !(height_m > 0.0 && height_m < self.height_m()) {
            return None;
        }
        let ellipse = |a_m: f64, b_m: f64| Some(Section::Ellipse { a_m, b_m });
        match *self {
            Shape::Cylinder { radius_m, .. } => ellipse(radius_m, radius_m),
            Shape::Bottle {
                radius_m,
                height_m: total,
                neck_height_m,
                shoulder_height_m,
                ..
            } if height_m < total - neck_height_m - shoulder_height_m => {
                ellipse(radius_m, radius_m)
            }
            Shape::Sphere { radius_m } => {
                let r = circle_at(radius_m, height_m - radius_m);
                ellipse(r, r)
            }
            Shape::Ellipsoid { radii_m: [a, b, c] } => {
                let k = circle_at(1.0, (height_m - c) / c);
                ellipse(a * k, b * k)
            }
            Shape::Cuboid { size_m: [x, y, _] } => Some(Section::Rectangle {
                half_x_m: x / 2.0,
                half_y_m: y / 2.0,
            }),
            Shape::Bottle { .. }
            | Shape::Mug { .. }
            | Shape::Bowl { .. }
            | Shape::Banana { .. } => None,
        }
    }
}

/// Half the chord of a circle of `radius` at `offset` from its centre.
fn circle_at(radius: f64, offset: f64) -> f64 {
    (radius * radius - offset * offset).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sections_follow_the_shapes() {
        let lemon = Shape::Ellipsoid {
            radii_m: [0.026, 0.035, 0.026],
        };
        assert_eq!(
            lemon.section_at(0.026),
            Some(Section::Ellipse {
                a_m: 0.026,
                b_m: 0.035
            })
        );
        let Some(Section::Ellipse { a_m, b_m }) = lemon.section_at(0.013) else {
            panic!("a section");
        };
        assert!(
            (a_m - 0.026 * 0.75f64.sqrt()).abs() < 1e-12
                && (b_m / a_m - 0.035 / 0.026).abs() < 1e-9
        );
        assert_eq!(lemon.section_at(0.06), None);
        let mug = Shape::Mug {
            radius_m: 0.04,
            height_m: 0.1,
            wall_m: 0.004,
            handle_reach_m: 0.03,
        };
        assert_eq!(mug.section_at(0.05), None);
    }
}
