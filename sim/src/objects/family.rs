//! Object families as their data files describe them (`assets/objects/<family>.toml`): one
//! file per Washington RGB-D category, each with its instances' shapes, masses and looks.

use crate::error::{Result, bad_field};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use twinpick_files::{parse_toml, read_text};

/// An instance's geometry. Every shape has its origin at the centre of its footprint on the
/// surface it rests on, z up; elongated shapes lie with their long horizontal side along y.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// Cans.
    Cylinder { radius_m: f64, height_m: f64 },
    /// A bottle: body, a shoulder tapering to the neck, neck and cap.
    Bottle {
        radius_m: f64,
        height_m: f64,
        neck_radius_m: f64,
        neck_height_m: f64,
        shoulder_height_m: f64,
    },
    /// A mug: an open cylinder with a wall, and a handle on the +x side.
    Mug {
        radius_m: f64,
        height_m: f64,
        wall_m: f64,
        handle_reach_m: f64,
    },
    /// A bowl: a truncated cone shell, open at the top.
    Bowl {
        top_radius_m: f64,
        bottom_radius_m: f64,
        height_m: f64,
        wall_m: f64,
    },
    /// Balls, oranges.
    Sphere { radius_m: f64 },
    /// Apples (flattened) and lemons (long along y): semi-axes along x, y, z.
    Ellipsoid { radii_m: [f64; 3] },
    /// Cereal boxes, standing: thickness along x, width along y, height along z.
    Cuboid { size_m: [f64; 3] },
    /// A banana lying on its side: a tube of `radius_m` along a circular arc of `length_m` in the
    /// horizontal plane, bent by `bend_rad` in all, tapering at both ends.
    Banana {
        length_m: f64,
        radius_m: f64,
        bend_rad: f64,
    },
}

/// How the renderer colours an instance: a base colour and an accent laid out in a pattern.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Appearance {
    /// Linear RGB in [0, 1].
    pub colour: [f64; 3],
    #[serde(default)]
    pub accent: [f64; 3],
    #[serde(default)]
    pub pattern: Pattern,
    /// Size of one pattern element (stripe width, checker square, band height, seam width),
    /// metres.
    #[serde(default = "default_pattern_scale")]
    pub pattern_scale_m: f64,
    /// Strength of the specular highlight in [0, 1]: 0 for matte skins and card, about 0.5
    /// for metal, glazed ceramic and rubber.
    #[serde(default)]
    pub gloss: f64,
    /// A cylinder's flat ends, when they are a can's metal ends and not the body's colour.
    #[serde(default)]
    pub lid: Option<Lid>,
    /// A fruit's stem in its cavity at the top of the vertical axis.
    #[serde(default)]
    pub stem: Option<Stem>,
    /// A bottle's screw cap: the top of its neck in a colour of its own.
    #[serde(default)]
    pub cap: Option<Cap>,
}

/// A bottle's screw cap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cap {
    /// Linear RGB in [0, 1].
    pub colour: [f64; 3],
    /// Measured down from the bottle's top; at most its neck's height.
    pub height_m: f64,
}

/// A stem seen from above: a disc of its own colour, in a cavity whose shadow darkens the skin
/// out to three times the stem's radius.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stem {
    /// Linear RGB in [0, 1].
    pub colour: [f64; 3],
    pub radius_m: f64,
}

/// A can's metal ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lid {
    /// Linear RGB in [0, 1].
    pub colour: [f64; 3],
    pub kind: LidKind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LidKind {
    /// A drink can's: on top the necked rim, a recessed panel, the tab and its opening; the
    /// base domed.
    PullTab,
    /// A food can's: concentric stiffening rings out to a rolled rim, both ends alike.
    Ridged,
}

fn default_pattern_scale() -> f64 {
    0.02
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pattern {
    #[default]
    Plain,
    /// One accent band around the middle (a label).
    Band,
    /// Vertical stripes around the object.
    Stripes,
    Checker,
    /// Accent dots scattered over the surface (fruit skin).
    Speckle,
    /// Accent lines along three perpendicular great circles through the shape's centre
    /// (a ball's panel seams), `pattern_scale_m` wide.
    Seams,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceSpec {
    pub name: String,
    pub mass_kg: f64,
    pub shape: Shape,
    pub appearance: Appearance,
    /// Overrides the family's friction coefficient.
    #[serde(default)]
    pub friction: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FamilySpec {
    /// The Washington RGB-D category name, which is also the classifier's label.
    pub family: String,
    #[serde(default)]
    pub description: String,
    /// Coulomb friction against other surfaces (averaged with theirs).
    pub friction: f64,
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    /// Angular damping, 1/s: stands in for rolling resistance, so that round objects settle to
    /// the belt's speed instead of spinning on it forever.
    #[serde(default)]
    pub rolling_damping: f64,
    /// Where the fingers close, below the object's top, metres (at most 70 % of its height).
    /// Absent: the shape decides (under a bottle's shoulder, round things at their equator,
    /// 3 cm below the top otherwise).
    #[serde(default)]
    pub grasp_from_top_m: Option<f64>,
    /// Tool yaw relative to the object's for a grasp, radians: finger 0 closes along the
    /// object's x axis at 0 (across a box's thickness); a mug turns its handle between fingers.
    #[serde(default)]
    pub grasp_yaw_rad: f64,
    #[serde(rename = "instance")]
    pub instances: Vec<InstanceSpec>,
}

fn default_restitution() -> f64 {
    0.1
}

/// A family as loaded, with the file it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    pub spec: FamilySpec,
    pub path: PathBuf,
}

impl Family {
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = read_text(path, "read object family")?;
        let spec: FamilySpec = parse_toml(path, &text)?;
        validate(path, &spec)?;
        Ok(Family {
            spec,
            path: path.to_path_buf(),
        })
    }

    pub fn name(&self) -> &str {
        &self.spec.family
    }

    pub fn instance(&self, name: &str) -> Option<&InstanceSpec> {
        self.spec.instances.iter().find(|i| i.name == name)
    }
}

fn positive(path: &Path, field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(bad_field(
            path,
            field,
            format!("expected a positive length or mass, got {value}"),
        ))
    }
}

fn unit_interval(path: &Path, field: &str, values: &[f64]) -> Result<()> {
    match values.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        None => Ok(()),
        Some(v) => Err(bad_field(
            path,
            field,
            format!("expected values in [0, 1], got {v}"),
        )),
    }
}

/// A look that only some shapes have (a lid, a stem) refused on the others.
fn only_on(path: &Path, field: String, allowed: bool, expected: &str) -> Result<()> {
    if allowed {
        Ok(())
    } else {
        Err(bad_field(path, field, expected))
    }
}

fn validate(path: &Path, spec: &FamilySpec) -> Result<()> {
    if spec.family.is_empty() {
        return Err(bad_field(path, "family", "expected a category name"));
    }
    if !(spec.friction.is_finite() && spec.friction >= 0.0) {
        return Err(bad_field(path, "friction", "expected a coefficient >= 0"));
    }
    if !(0.0..=1.0).contains(&spec.restitution) {
        return Err(bad_field(path, "restitution", "expected a value in [0, 1]"));
    }
    if !(spec.rolling_damping.is_finite() && spec.rolling_damping >= 0.0) {
        return Err(bad_field(path, "rolling_damping", "expected a value >= 0"));
    }
    if let Some(depth) = spec.grasp_from_top_m {
        positive(path, "grasp_from_top_m", depth)?;
    }
    if !spec.grasp_yaw_rad.is_finite() {
        return Err(bad_field(
            path,
            "grasp_yaw_rad",
            "expected an angle in radians",
        ));
    }
    if spec.instances.is_empty() {
        return Err(bad_field(
            path,
            "instance",
            "expected at least one [[instance]]",
        ));
    }
    for (i, instance) in spec.instances.iter().enumerate() {
        let at = |field: &str| format!("instance[{i}] ({}).{field}", instance.name);
        if spec.instances[..i].iter().any(|o| o.name == instance.name) {
            return Err(bad_field(path, at("name"), "instance names must be unique"));
        }
        positive(path, &at("mass_kg"), instance.mass_kg)?;
        if let Some(f) = instance.friction
            && !(f.is_finite() && f >= 0.0)
        {
            return Err(bad_field(
                path,
                at("friction"),
                "expected a coefficient >= 0",
            ));
        }
        unit_interval(path, &at("appearance.colour"), &instance.appearance.colour)?;
        unit_interval(path, &at("appearance.accent"), &instance.appearance.accent)?;
        positive(
            path,
            &at("appearance.pattern_scale_m"),
            instance.appearance.pattern_scale_m,
        )?;
        unit_interval(path, &at("appearance.gloss"), &[instance.appearance.gloss])?;
        if let Some(lid) = &instance.appearance.lid {
            unit_interval(path, &at("appearance.lid.colour"), &lid.colour)?;
            only_on(
                path,
                at("appearance.lid"),
                matches!(instance.shape, Shape::Cylinder { .. }),
                "expected a lid only on a cylinder (a can's end)",
            )?;
        }
        if let Some(stem) = &instance.appearance.stem {
            unit_interval(path, &at("appearance.stem.colour"), &stem.colour)?;
            positive(path, &at("appearance.stem.radius_m"), stem.radius_m)?;
            only_on(
                path,
                at("appearance.stem"),
                matches!(
                    instance.shape,
                    Shape::Sphere { .. } | Shape::Ellipsoid { .. }
                ),
                "expected a stem only on a sphere or an ellipsoid (a fruit)",
            )?;
        }
        if let Some(cap) = &instance.appearance.cap {
            unit_interval(path, &at("appearance.cap.colour"), &cap.colour)?;
            positive(path, &at("appearance.cap.height_m"), cap.height_m)?;
            let Shape::Bottle { neck_height_m, .. } = instance.shape else {
                return Err(bad_field(
                    path,
                    at("appearance.cap"),
                    "expected a cap only on a bottle",
                ));
            };
            if cap.height_m > neck_height_m {
                return Err(bad_field(
                    path,
                    at("appearance.cap.height_m"),
                    format!(
                        "expected at most the neck's height ({neck_height_m}), got {}",
                        cap.height_m
                    ),
                ));
            }
        }
        validate_shape(path, &at("shape"), &instance.shape)?;
    }
    Ok(())
}

fn validate_shape(path: &Path, at: &str, shape: &Shape) -> Result<()> {
    let f = |name: &str| format!("{at}.{name}");
    let smaller = |small: (&str, f64), big: (&str, f64)| -> Result<()> {
        if small.1 < big.1 {
            Ok(())
        } else {
            Err(bad_field(
                path,
                f(small.0),
                format!("expected less than {} ({}), got {}", big.0, big.1, small.1),
            ))
        }
    };
    match *shape {
        Shape::Cylinder { radius_m, height_m } => {
            positive(path, &f("radius_m"), radius_m)?;
            positive(path, &f("height_m"), height_m)
        }
        Shape::Bottle {
            radius_m,
            height_m,
            neck_radius_m,
            neck_height_m,
            shoulder_height_m,
        } => {
            for (n, v) in [
                ("radius_m", radius_m),
                ("height_m", height_m),
                ("neck_radius_m", neck_radius_m),
                ("neck_height_m", neck_height_m),
                ("shoulder_height_m", shoulder_height_m),
            ] {
                positive(path, &f(n), v)?;
            }
            smaller(("neck_radius_m", neck_radius_m), ("radius_m", radius_m))?;
            smaller(
                ("neck_height_m", neck_height_m + shoulder_height_m),
                ("height_m", height_m),
            )
        }
        Shape::Mug {
            radius_m,
            height_m,
            wall_m,
            handle_reach_m,
        } => {
            for (n, v) in [
                ("radius_m", radius_m),
                ("height_m", height_m),
                ("wall_m", wall_m),
                ("handle_reach_m", handle_reach_m),
            ] {
                positive(path, &f(n), v)?;
            }
            smaller(("wall_m", wall_m), ("radius_m", radius_m))
        }
        Shape::Bowl {
            top_radius_m,
            bottom_radius_m,
            height_m,
            wall_m,
        } => {
            for (n, v) in [
                ("top_radius_m", top_radius_m),
                ("bottom_radius_m", bottom_radius_m),
                ("height_m", height_m),
                ("wall_m", wall_m),
            ] {
                positive(path, &f(n), v)?;
            }
            smaller(
                ("bottom_radius_m", bottom_radius_m),
                ("top_radius_m", top_radius_m),
            )?;
            smaller(("wall_m", wall_m), ("bottom_radius_m", bottom_radius_m))
        }
        Shape::Sphere { radius_m } => positive(path, &f("radius_m"), radius_m),
        Shape::Ellipsoid { radii_m } => radii_m
            .iter()
            .try_for_each(|&r| positive(path, &f("radii_m"), r)),
        Shape::Cuboid { size_m } => size_m
            .iter()
            .try_for_each(|&s| positive(path, &f("size_m"), s)),
        Shape::Banana {
            length_m,
            radius_m,
            bend_rad,
        } => {
            positive(path, &f("length_m"), length_m)?;
            positive(path, &f("radius_m"), radius_m)?;
            smaller(("radius_m", radius_m * 4.0), ("length_m", length_m))?;
            if (0.0..std::f64::consts::PI).contains(&bend_rad) {
                Ok(())
            } else {
                Err(bad_field(path, f("bend_rad"), "expected a bend in [0, pi)"))
            }
        }
    }
}

impl Shape {
    /// Where a top-down grasp closes, below the top, metres: under a bottle's shoulder (its
    /// body is the part that can be squeezed), a little below the equator of round things
    /// (squeezed above it they pop out downwards; below it they wedge into the fingers), a few
    /// centimetres down a side otherwise.
    pub fn default_grasp_from_top_m(&self) -> f64 {
        match *self {
            Shape::Bottle {
                neck_height_m,
                shoulder_height_m,
                ..
            } => neck_height_m + shoulder_height_m + 0.01,
            Shape::Sphere { .. } | Shape::Ellipsoid { .. } | Shape::Banana { .. } => {
                0.6 * self.height_m()
            }
            Shape::Bowl { .. } => 0.02,
            Shape::Cylinder { .. } | Shape::Mug { .. } | Shape::Cuboid { .. } => {
                0.03f64.min(self.height_m() / 2.0)
            }
        }
    }

    /// Distance from the vertical axis to the surface where the fingers close, in finger 0's
    /// direction, metres.
    pub fn grasp_half_width_m(&self, from_top_m: f64) -> f64 {
        match *self {
            Shape::Cylinder { radius_m, .. }
            | Shape::Bottle { radius_m, .. }
            | Shape::Mug { radius_m, .. } => radius_m,
            Shape::Bowl {
                top_radius_m,
                bottom_radius_m,
                height_m,
                ..
            } => {
                let t = (1.0 - from_top_m / height_m).clamp(0.0, 1.0);
                bottom_radius_m + (top_radius_m - bottom_radius_m) * t
            }
            Shape::Sphere { radius_m } => radius_m,
            Shape::Ellipsoid { radii_m } => radii_m[0],
            Shape::Cuboid { size_m } => size_m[0] / 2.0,
            Shape::Banana { radius_m, .. } => radius_m,
        }
    }

    /// Whether the shape has a base it stands on and sides it can lie on (a can, a box), so
    /// that how it rests changes what the camera sees; round fruit, balls and bananas rest any
    /// way up.
    pub fn has_upright(&self) -> bool {
        match self {
            Shape::Cylinder { .. }
            | Shape::Bottle { .. }
            | Shape::Mug { .. }
            | Shape::Bowl { .. }
            | Shape::Cuboid { .. } => true,
            Shape::Sphere { .. } | Shape::Ellipsoid { .. } | Shape::Banana { .. } => false,
        }
    }

    /// Height of the resting shape, metres.
    pub fn height_m(&self) -> f64 {
        match *self {
            Shape::Cylinder { height_m, .. }
            | Shape::Bottle { height_m, .. }
            | Shape::Mug { height_m, .. }
            | Shape::Bowl { height_m, .. } => height_m,
            Shape::Sphere { radius_m } => 2.0 * radius_m,
            Shape::Ellipsoid { radii_m } => 2.0 * radii_m[2],
            Shape::Cuboid { size_m } => size_m[2],
            Shape::Banana { radius_m, .. } => 2.0 * radius_m,
        }
    }
}
