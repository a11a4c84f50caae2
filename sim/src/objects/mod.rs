//! The object families the twin can place: their data files, render meshes and colliders.

pub mod collider;
pub mod family;
pub mod mesh;
pub mod section;

pub use family::{
    Appearance, Cap, Family, FamilySpec, InstanceSpec, Lid, LidKind, Pattern, Shape, Stem,
};
pub use mesh::{Mesh, shape_mesh};
pub use section::Section;

use crate::error::{Error, IoError, Result, bad_field};
use std::path::{Path, PathBuf};

/// Every family found in a folder of `*.toml` files, in file-name order.
#[derive(Debug, Clone, Default)]
pub struct Catalog {
    pub families: Vec<Family>,
}

/// Everything the world needs to put one instance into the scene.
#[derive(Debug, Clone)]
pub struct ObjectModel {
    pub family: String,
    pub instance: String,
    pub spec: InstanceSpec,
    pub friction: f64,
    pub restitution: f64,
    pub rolling_damping: f64,
    pub grasp_from_top_m: f64,
    pub grasp_yaw_rad: f64,
    pub parts: Vec<collider::Part>,
}

impl Catalog {
    /// The families shipped with twinpick, `assets/objects/`.
    pub fn default_dir() -> PathBuf {
        crate::scene::assets_dir().join("objects")
    }

    pub fn load(dir: &Path) -> Result<Self> {
        let entries =
            std::fs::read_dir(dir).map_err(|e| IoError::new("list object families", dir, e))?;
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        paths.sort();
        let mut families: Vec<Family> = Vec::with_capacity(paths.len());
        for path in &paths {
            let family = Family::from_file(path)?;
            if let Some(other) = families.iter().find(|f| f.name() == family.name()) {
                return Err(bad_field(
                    path,
                    "family",
                    format!(
                        "{} is already defined in {}",
                        family.name(),
                        other.path.display()
                    ),
                ));
            }
            families.push(family);
        }
        if families.is_empty() {
            return Err(bad_field(
                dir,
                "",
                "no object family files (*.toml) in this folder",
            ));
        }
        Ok(Catalog { families })
    }

    pub fn family(&self, name: &str) -> Result<&Family> {
        self.families
            .iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self.families.iter().map(Family::name).collect();
                Error::Reference(format!(
                    "unknown object family {name:?}; known: {}",
                    known.join(", ")
                ))
            })
    }

    /// The model of `instance` of `family`.
    pub fn model(&self, family: &str, instance: &str) -> Result<ObjectModel> {
        let fam = self.family(family)?;
        let spec = fam.instance(instance).ok_or_else(|| {
            let known: Vec<&str> = fam.spec.instances.iter().map(|i| i.name.as_str()).collect();
            Error::Reference(format!(
                "family {family} has no instance {instance:?}; known: {}",
                known.join(", ")
            ))
        })?;
        let parts = collider::shape_parts(&spec.shape).ok_or_else(|| {
            bad_field(
                &fam.path,
                format!("instance {instance}.shape"),
                "degenerate shape",
            )
        })?;
        Ok(ObjectModel {
            family: family.to_string(),
            instance: instance.to_string(),
            friction: spec.friction.unwrap_or(fam.spec.friction),
            restitution: fam.spec.restitution,
            rolling_damping: fam.spec.rolling_damping,
            grasp_from_top_m: fam
                .spec
                .grasp_from_top_m
                .unwrap_or_else(|| spec.shape.default_grasp_from_top_m()),
            grasp_yaw_rad: fam.spec.grasp_yaw_rad,
            spec: spec.clone(),
            parts,
        })
    }
}

impl ObjectModel {
    pub fn mesh(&self) -> Mesh {
        shape_mesh(&self.spec.shape)
    }

    /// Height of the grasp point above the object's base, metres: `grasp_from_top_m` below
    /// the top, but never in the lowest 30 % of the object.
    pub fn grasp_height_m(&self) -> f64 {
        let h = self.spec.shape.height_m();
        (h - self.grasp_from_top_m).max(0.3 * h)
    }

    /// How far below its top the fingers close, metres.
    pub fn grasp_depth_m(&self) -> f64 {
        self.spec.shape.height_m() - self.grasp_height_m()
    }
}
