//! Horizontal cross-sections of an object where the fingers close on it, and the point to put
//! the gripper's axis over so that every finger meets the section at once.
//!
//! Closing fingers all start at the same opening and turn at the same speed. Over an
//! elongated section the fingers facing its long way meet it first and shove it towards the
//! rest until they arrive; a lemon lying on the belt rolls under that push, tilts in the grip
//! and creeps out of it on the way to the bin. Centred so that the fingers meet together, the
//! same grasp holds. The twin's scripted picks take the section from an object's true shape;
//! the cell takes it from the cluster perception reports.

/// A cross-section in the object's frame (or the cluster's), centred on its vertical axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Section {
    /// Semi-axes along the object's x and y, metres (a circle when equal).
    Ellipse { a_m: f64, b_m: f64 },
    /// Half sizes along x and y, metres.
    Rectangle { half_x_m: f64, half_y_m: f64 },
}

impl Section {
    /// How far from `from` (inside the section) along the unit `direction` its edge lies.
    pub fn distance_to_edge_m(&self, from: [f64; 2], direction: [f64; 2]) -> f64 {
        let ([px, py], [dx, dy]) = (from, direction);
        match *self {
            Section::Ellipse { a_m, b_m } => {
                let (a2, b2) = (a_m * a_m, b_m * b_m);
                let qa = dx * dx / a2 + dy * dy / b2;
                let qb = 2.0 * (px * dx / a2 + py * dy / b2);
                let qc = px * px / a2 + py * py / b2 - 1.0;
                (-qb + (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa)
            }
            Section::Rectangle { half_x_m, half_y_m } => [(px, dx, half_x_m), (py, dy, half_y_m)]
                .iter()
                .filter(|(_, d, _)| d.abs() > 1e-12)
                .map(|&(p, d, half)| (half.copysign(d) - p) / d)
                .fold(f64::INFINITY, f64::min),
        }
    }

    /// The point, in the section's frame, from which every one of `fingers` (unit directions in
    /// that frame) reaches the edge at the same distance: where the gripper's axis goes so that
    /// they all meet the object at once. Each round moves the point towards the fingers that
    /// would arrive last, by half the difference.
    pub fn centre_for_fingers(&self, fingers: &[[f64; 2]]) -> [f64; 2] {
        let mut centre = [0.0, 0.0];
        if fingers.len() < 2 {
            return centre;
        }
        for _ in 0..200 {
            let reach: Vec<f64> = fingers
                .iter()
                .map(|&d| self.distance_to_edge_m(centre, d))
                .collect();
            let mean = reach.iter().sum::<f64>() / reach.len() as f64;
            let spread = reach.iter().map(|r| (r - mean).abs()).fold(0.0, f64::max);
            if spread < 1e-7 {
                break;
            }
            for (d, r) in fingers.iter().zip(&reach) {
                centre[0] += 0.5 * (r - mean) * d[0];
                centre[1] += 0.5 * (r - mean) * d[1];
            }
        }
        centre
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_3, PI};

    fn at(angle: f64) -> [f64; 2] {
        [angle.cos(), angle.sin()]
    }

    fn three_fingers(first: f64) -> Vec<[f64; 2]> {
        (0..3)
            .map(|k| at(first + 2.0 * PI / 3.0 * k as f64))
            .collect()
    }

    #[test]
    fn distances_to_the_edge_from_the_centre_and_off_it() {
        let ellipse = Section::Ellipse {
            a_m: 0.02,
            b_m: 0.04,
        };
        assert!((ellipse.distance_to_edge_m([0.0, 0.0], [1.0, 0.0]) - 0.02).abs() < 1e-12);
        assert!((ellipse.distance_to_edge_m([0.0, 0.0], [0.0, -1.0]) - 0.04).abs() < 1e-12);
        assert!((ellipse.distance_to_edge_m([0.01, 0.0], [1.0, 0.0]) - 0.01).abs() < 1e-12);
        let rectangle = Section::Rectangle {
            half_x_m: 0.03,
            half_y_m: 0.07,
        };
        let diagonal = at(PI / 4.0);
        assert!(
            (rectangle.distance_to_edge_m([0.0, 0.0], diagonal) - 0.03 * 2f64.sqrt()).abs() < 1e-12
        );
        assert!((rectangle.distance_to_edge_m([0.0, 0.05], [0.0, 1.0]) - 0.02).abs() < 1e-12);
    }

    #[test]
    fn over_a_circle_the_fingers_meet_it_from_its_centre() {
        let circle = Section::Ellipse {
            a_m: 0.033,
            b_m: 0.033,
        };
        let [x, y] = circle.centre_for_fingers(&three_fingers(0.4));
        assert!(x.hypot(y) < 1e-9, "({x}, {y})");
    }

    #[test]
    fn over_a_lemon_the_axis_moves_towards_the_fingers_facing_its_ends() {
        // A lemon's section, long along y; finger 0 on its +x flank, the others towards its
        // ends, whose edge lies 5 mm further out: closing from the centre, they would meet it
        // first and push it towards finger 0.
        let lemon = Section::Ellipse {
            a_m: 0.025,
            b_m: 0.034,
        };
        let fingers = three_fingers(0.0);
        let before: Vec<f64> = fingers
            .iter()
            .map(|&d| lemon.distance_to_edge_m([0.0, 0.0], d))
            .collect();
        assert!(before[1] - before[0] > 0.004, "{before:?}");
        let centre = lemon.centre_for_fingers(&fingers);
        assert!(centre[0] < -0.002 && centre[1].abs() < 1e-9, "{centre:?}");
        let after: Vec<f64> = fingers
            .iter()
            .map(|&d| lemon.distance_to_edge_m(centre, d))
            .collect();
        assert!(
            after.iter().all(|r| (r - after[0]).abs() < 1e-6),
            "{after:?}"
        );
    }

    #[test]
    fn over_a_box_turned_any_way_the_fingers_meet_it_together() {
        let cereal = Section::Rectangle {
            half_x_m: 0.03,
            half_y_m: 0.095,
        };
        for first in [0.0, 0.3, FRAC_PI_3, 1.0] {
            let fingers = three_fingers(first);
            let centre = cereal.centre_for_fingers(&fingers);
            let reach: Vec<f64> = fingers
                .iter()
                .map(|&d| cereal.distance_to_edge_m(centre, d))
                .collect();
            assert!(
                reach.iter().all(|r| (r - reach[0]).abs() < 1e-6),
                "yaw {first}: {reach:?} from {centre:?}"
            );
        }
    }
}
