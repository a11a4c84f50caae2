//! Where and how the gripper takes an object it sees: the TCP over the support-plane centre,
//! shifted so that every finger meets the object's section at once, at a height below its top
//! that suits its class; the tool's yaw from the cluster's principal axes, among the choices
//! its shape allows; and the one choice whose fingers and palm clear the neighbouring objects
//! and the cell's fixtures, at the grasp and all the way down to it.

use super::arm_body::fixture_shape;
use super::config::{CellConfig, GripperGeometry};
use super::refusal::{GripperPart, NoClearYaw, Touched, YawBlocked};
use super::sight::Sighting;
use nalgebra::{Point3, Vector3};
use parry3d::math::{Pose, Rot3, Vec3};
use parry3d::shape::{ConvexPolyhedron, Cuboid, Cylinder, Shape};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, PI, TAU};
use twinpick_robot::section::Section;

/// A grasp the cell commits to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// The TCP at the grasp, base frame.
    pub tcp_m: Point3<f64>,
    /// Finger 0's direction about z, radians.
    pub yaw_rad: f64,
}

fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// The finger-0 yaws the object's shape allows, each a different placing of the fingers
/// around it, best first; and the section the fingers close on, in the long axis's frame,
/// where it is simple enough to centre on.
fn yaw_choices(s: &Sighting, config: &CellConfig, current_yaw: f64) -> (Vec<f64>, Option<Section>) {
    let fingers = config.gripper.fingers.max(1) as f64;
    // Turning the tool by this much gives the same placing again.
    let period = TAU / fingers;
    let round = s.half_long_m < config.grasp.round_ratio * s.half_across_m.max(1e-6);
    let spread = |base: f64, step: f64| -> Vec<f64> {
        let n = (period / step).round().max(1.0) as usize;
        let mut all: Vec<f64> = (0..n).map(|k| base + step * k as f64).collect();
        // The same placing turned by whole periods: the one nearest the tool's yaw now.
        for a in &mut all {
            let turns = (wrap(current_yaw - *a) / period).round();
            *a += turns * period;
        }
        all
    };
    if let Some(handle) = s.handle_yaw_rad {
        // Two fingers either side of the handle, the third opposite it.
        return (spread(handle + period / 2.0, period), None);
    }
    if let Some(convex) = s.convex_yaw_rad {
        // Finger 0 on the outer curve: the two on the inner side, pushed apart along it, run
        // into its curve instead of off its ends.
        return (spread(convex, period), None);
    }
    if round {
        // Any yaw: the tool's own first, then turns of 20 degrees either way.
        let mut all = vec![current_yaw];
        let step = period / 6.0;
        for k in 1..=3 {
            all.push(current_yaw + step * f64::from(k));
            all.push(current_yaw - step * f64::from(k));
        }
        all.truncate(6);
        return (all, None);
    }
    // Elongated and symmetric: finger 0 across the long axis, on either flank.
    let mut all = spread(s.long_yaw_rad + FRAC_PI_2, FRAC_PI_3);
    all.sort_by(|a, b| {
        wrap(a - current_yaw)
            .abs()
            .total_cmp(&wrap(b - current_yaw).abs())
    });
    let section = if s.flat_top {
        Section::Rectangle {
            half_x_m: s.half_long_m,
            half_y_m: s.half_across_m,
        }
    } else {
        Section::Ellipse {
            a_m: s.half_long_m,
            b_m: s.half_across_m,
        }
    };
    (all, Some(section))
}

/// How far below the top the fingers close.
fn depth_below_top(s: &Sighting, config: &CellConfig) -> f64 {
    let g = &config.grasp;
    let h = s.height_m.max(0.0);
    let from_top = match s.class.as_ref() {
        Some(c) => g
            .from_top_by_class_m
            .get(c)
            .copied()
            .or_else(|| g.from_top_fraction_by_class.get(c).map(|f| f * h)),
        None => None,
    }
    .unwrap_or(g.from_top_m);
    h - (h - from_top).max(g.lowest_fraction * h)
}

/// Half the object's width where the fingers meet it.
fn half_width_at(s: &Sighting, depth: f64) -> f64 {
    match s.sphere_radius_m {
        Some(r) => {
            let off = (r - depth).abs().min(r);
            (r * r - off * off).sqrt()
        }
        None => s.half_across_m,
    }
}

/// The gripper, open, with its TCP at `tcp` and finger 0 at `yaw`: the palm and each finger
/// as shapes in the base frame.
fn gripper_shapes(g: &GripperGeometry, tcp: Point3<f64>, yaw: f64) -> Vec<(Pose, Box<dyn Shape>)> {
    let tool0_z = tcp.z + g.tcp_below_tool0_m;
    let at = |x: f64, y: f64, z: f64| Vec3::new(x as f32, y as f32, z as f32);
    let mut shapes: Vec<(Pose, Box<dyn Shape>)> = Vec::new();
    // Parry's cylinders stand along y.
    shapes.push((
        Pose::from_parts(
            at(tcp.x, tcp.y, tool0_z - g.palm_length_m / 2.0),
            Rot3::from_rotation_x(FRAC_PI_2 as f32),
        ),
        Box::new(Cylinder::new(
            (g.palm_length_m / 2.0) as f32,
            g.palm_radius_m as f32,
        )),
    ));
    let hinge_z = tool0_z - g.hinge_below_tool0_m;
    for k in 0..g.fingers {
        let a = yaw + g.finger_angle(k);
        let (sa, ca) = a.sin_cos();
        // Open: swung outwards by -open_rad about the hinge; the finger's middle.
        let tilt = -g.open_rad;
        let half = g.finger_length_m / 2.0;
        let r = g.hinge_radius_m + half * tilt.sin();
        let z = hinge_z - half * tilt.cos();
        let rotation = Rot3::from_rotation_z(a as f32) * Rot3::from_rotation_y(-tilt as f32);
        shapes.push((
            Pose::from_parts(at(tcp.x + r * ca, tcp.y + r * sa, z), rotation),
            Box::new(Cuboid::new(Vec3::new(
                (g.finger_thickness_m / 2.0) as f32,
                (g.finger_width_m / 2.0) as f32,
                half as f32,
            ))),
        ));
    }
    shapes
}

/// A neighbour's shape: the hull of its points and of their shadow on the belt, since the
/// camera sees only its top and one side.
pub fn neighbour_hull(s: &Sighting) -> Option<ConvexPolyhedron> {
    let floor = s.centre_m.z as f32;
    let points: Vec<Vec3> = s
        .points_m
        .iter()
        .flat_map(|p| {
            let v = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
            [v, Vec3::new(v.x, v.y, floor)]
        })
        .collect();
    ConvexPolyhedron::from_convex_hull(&points)
}

/// What the gripper would hit with its TCP at `tcp`, if anything.
fn first_contact(
    config: &CellConfig,
    tcp: Point3<f64>,
    yaw: f64,
    neighbours: &[(usize, ConvexPolyhedron)],
    fixtures: &[(Pose, Cuboid)],
) -> Option<(GripperPart, Touched)> {
    let margin = config.grasp.clearance_m as f32;
    let near = |p1: &Pose, g1: &dyn Shape, p2: &Pose, g2: &dyn Shape| {
        parry3d::query::distance(p1, g1, p2, g2).map_or(true, |d| d.distance < margin)
    };
    for (part, (pose, shape)) in gripper_shapes(&config.gripper, tcp, yaw).iter().enumerate() {
        let part = match part {
            0 => GripperPart::Palm,
            k => GripperPart::Finger(k - 1),
        };
        for (i, hull) in neighbours {
            if near(pose, shape.as_ref(), &Pose::IDENTITY, hull) {
                return Some((part, Touched::Object(*i)));
            }
        }
        for (k, (fpose, cuboid)) in fixtures.iter().enumerate() {
            if near(pose, shape.as_ref(), fpose, cuboid) {
                return Some((part, Touched::Fixture(k)));
            }
        }
    }
    None
}

/// The grasp for `target` among `others` (the other objects in view): the first yaw its shape
/// allows whose gripper clears every neighbour and fixture at the grasp and on the way down,
/// or why none does.
pub fn plan_grasp(
    target: &Sighting,
    others: &[&Sighting],
    config: &CellConfig,
    current_yaw: f64,
) -> Result<Grasp, NoClearYaw> {
    plan_grasp_among(target, others, config, current_yaw, None)
}

/// As [`plan_grasp`], with the yaw fixed (an object arriving on a running belt is met with
/// finger 0 downstream, so that it runs in between the other two).
pub fn plan_grasp_among(
    target: &Sighting,
    others: &[&Sighting],
    config: &CellConfig,
    current_yaw: f64,
    fixed_yaw: Option<f64>,
) -> Result<Grasp, NoClearYaw> {
    let depth = depth_below_top(target, config);
    let rise = config.gripper.tip_rise_m(half_width_at(target, depth));
    let floor = target.centre_m.z + config.grasp.floor_clearance_m;
    let z = (target.top_z_m() - depth - rise).max(floor);
    let neighbours: Vec<(usize, ConvexPolyhedron)> = others
        .iter()
        .enumerate()
        .filter_map(|(i, s)| neighbour_hull(s).map(|h| (i, h)))
        .collect();
    let fixtures: Vec<(Pose, Cuboid)> = config.fixtures.iter().map(fixture_shape).collect();
    let (mut choices, section) = yaw_choices(target, config, current_yaw);
    if let Some(yaw) = fixed_yaw {
        choices = vec![yaw];
    }
    let mut tried = Vec::new();
    for yaw in choices {
        // The fingers' directions in the long axis's frame, to centre them on the section.
        let [dx, dy] = section.map_or([0.0, 0.0], |sec| {
            let rel = yaw - target.long_yaw_rad;
            let dirs: Vec<[f64; 2]> = (0..config.gripper.fingers)
                .map(|k| {
                    let a = rel + config.gripper.finger_angle(k);
                    [a.cos(), a.sin()]
                })
                .collect();
            sec.centre_for_fingers(&dirs)
        });
        let (s, c) = target.long_yaw_rad.sin_cos();
        let tcp = Point3::new(
            target.centre_m.x + c * dx - s * dy,
            target.centre_m.y + s * dx + c * dy,
            z,
        );
        // The way down from the approach height, every 2 cm, and the grasp itself.
        let drop = config.motion.approach_height_m;
        let samples = (drop / 0.02).ceil().max(1.0) as usize;
        let blocked = (0..=samples).find_map(|k| {
            let p = tcp + Vector3::z() * (drop * k as f64 / samples as f64);
            first_contact(config, p, yaw, &neighbours, &fixtures)
        });
        match blocked {
            None => {
                return Ok(Grasp {
                    tcp_m: tcp,
                    yaw_rad: yaw,
                });
            }
            Some((part, touched)) => tried.push(YawBlocked {
                yaw_rad: yaw,
                part,
                touched,
            }),
        }
    }
    Err(NoClearYaw { tried })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::sight::can_at;

    #[test]
    fn an_object_alone_is_grasped_at_its_centre_below_its_top() {
        let config = CellConfig::default();
        let can = can_at(0.7, 0.1);
        let grasp = plan_grasp(&can, &[], &config, 0.3).expect("clear");
        assert!((grasp.tcp_m.x - 0.7).abs() < 1e-9 && (grasp.tcp_m.y - 0.1).abs() < 1e-9);
        assert!(
            grasp.tcp_m.z < 0.12 - 0.03 && grasp.tcp_m.z > 0.05,
            "{grasp:?}"
        );
        assert!(
            (grasp.yaw_rad - 0.3).abs() < 1e-9,
            "a round object keeps the tool's yaw"
        );
    }

    #[test]
    fn a_neighbour_in_a_fingers_way_turns_the_grasp() {
        let config = CellConfig::default();
        let can = can_at(0.7, 0.0);
        // Straight out along finger 0 at yaw 0, 11 cm from the axis: where the open finger is.
        let blocker = can_at(0.81, 0.0);
        let grasp = plan_grasp(&can, &[&blocker], &config, 0.0).expect("another yaw clears");
        let towards =
            [0usize, 1, 2].map(|k| wrap(grasp.yaw_rad + config.gripper.finger_angle(k)).abs());
        assert!(
            towards.iter().all(|a| *a > 0.2),
            "no finger points at the neighbour: {grasp:?}"
        );
    }

    #[test]
    fn an_object_boxed_in_is_skipped_with_the_reason() {
        let config = CellConfig::default();
        let can = can_at(0.7, 0.0);
        let ring: Vec<Sighting> = (0..8)
            .map(|i| {
                let a = TAU * f64::from(i) / 8.0;
                can_at(0.7 + 0.085 * a.cos(), 0.085 * a.sin())
            })
            .collect();
        let refs: Vec<&Sighting> = ring.iter().collect();
        let err = plan_grasp(&can, &refs, &config, 0.0).expect_err("boxed in");
        assert!(!err.tried.is_empty(), "{err}");
        assert!(
            err.tried
                .iter()
                .any(|b| matches!(b.touched, Touched::Object(_))),
            "{err}"
        );
    }

    #[test]
    fn a_box_is_gripped_across_its_long_side() {
        let config = CellConfig::default();
        let mut cereal = can_at(0.7, 0.0);
        cereal.class = Some("cereal_box".into());
        cereal.half_long_m = 0.095;
        cereal.half_across_m = 0.03;
        cereal.long_yaw_rad = 0.4;
        cereal.height_m = 0.25;
        let grasp = plan_grasp(&cereal, &[], &config, 0.0).expect("clear");
        // One finger across the long axis: finger 0 at long ± 90° or a 60° step from there.
        let rel = wrap(grasp.yaw_rad - (0.4 + FRAC_PI_2)).rem_euclid(FRAC_PI_3);
        assert!(rel.min(FRAC_PI_3 - rel) < 1e-9, "{grasp:?}");
        assert!((grasp.tcp_m.z - (0.25 - 0.07 - config.gripper.tip_rise_m(0.03))).abs() < 1e-9);
    }
}
