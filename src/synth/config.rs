//! The generator's settings: how many crops, and how widely each frame is randomised.

use super::pose::PoseMix;
use super::{Result, SynthError};
use twinpick_files::{FormatError, Location};

/// `path`'s value at `field` is not what it must be.
fn bad_field(path: &Path, field: impl Into<String>, reason: impl Into<String>) -> SynthError {
    FormatError::new(path, Location::Field(field.into()), reason).into()
}
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Domain randomisation: every range is sampled uniformly per frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SynthConfig {
    /// Seeds placements, camera, light and noise (default: `1`).
    pub seed: u64,
    /// Crops to collect of every instance (default: `40`).
    pub crops_per_instance: usize,
    /// Objects on the belt in each frame (default: `5`).
    pub objects_per_frame: usize,
    /// Where objects go on the belt, base frame x and y, metres.
    pub region_min_m: [f64; 2],
    pub region_max_m: [f64; 2],
    /// Least gap between objects' footprints, metres (default: `0.03`).
    pub gap_m: f64,
    /// Camera height over the belt, metres, and how far its position and aim wander in x, y.
    pub camera_height_m: [f64; 2],
    pub camera_shift_m: f64,
    pub aim_shift_m: f64,
    pub light_intensity: [f64; 2],
    pub ambient: [f64; 2],
    /// Each colour channel of the light is scaled by 1 +- this.
    pub light_tint: f64,
    /// Axial noise strength, multiplied into the sensor model's.
    pub axial_scale: [f64; 2],
    /// A cluster counts as an object's when at least this share of its pixels are the object's
    /// (default: `0.8`).
    pub min_purity: f64,
    /// Clusters smaller than this many pixels are skipped (default: `150`).
    pub min_pixels: usize,
    /// Sim time the objects get to settle before the frame, seconds (default: `0.6`: a
    /// leaning object falls onto its neighbour in about half a second).
    pub settle_s: f64,
    /// How the objects that have an upright are put down (default: weights 0.4 standing, 0.3
    /// on their side, 0.3 tipped toward a standing neighbour).
    pub poses: PoseMix,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            seed: 1,
            crops_per_instance: 40,
            objects_per_frame: 5,
            region_min_m: [0.5, -0.4],
            region_max_m: [0.9, 0.4],
            gap_m: 0.03,
            camera_height_m: [1.0, 1.5],
            camera_shift_m: 0.08,
            aim_shift_m: 0.1,
            light_intensity: [0.5, 0.95],
            ambient: [0.2, 0.5],
            light_tint: 0.1,
            axial_scale: [0.8, 1.6],
            min_purity: 0.8,
            min_pixels: 150,
            settle_s: 0.6,
            poses: PoseMix::default(),
        }
    }
}

impl SynthConfig {
    /// A TOML file of these fields; missing ones keep their defaults.
    pub fn from_file(path: &Path) -> Result<Self> {
        let config: SynthConfig =
            twinpick_files::read_toml::<_, SynthError>(path, "read synth config")?;
        config.validate(path)?;
        Ok(config)
    }

    /// `source` names where the settings came from in messages.
    pub fn validate(&self, source: &Path) -> Result<()> {
        if self.objects_per_frame == 0 {
            return Err(bad_field(
                source,
                "objects_per_frame",
                "expected at least 1",
            ));
        }
        if self.crops_per_instance == 0 {
            return Err(bad_field(
                source,
                "crops_per_instance",
                "expected at least 1",
            ));
        }
        if !(0.5..=1.0).contains(&self.min_purity) {
            return Err(bad_field(
                source,
                "min_purity",
                format!("expected a share in [0.5, 1], got {}", self.min_purity),
            ));
        }
        if !self.poses.is_valid() {
            return Err(bad_field(
                source,
                "poses",
                "expected weights standing, lying, leaning: finite, none below 0, not all 0",
            ));
        }
        let ordered = |lo: f64, hi: f64| lo.is_finite() && hi.is_finite() && lo <= hi;
        for k in 0..2 {
            if !ordered(self.region_min_m[k], self.region_max_m[k]) {
                return Err(bad_field(
                    source,
                    "region_min_m",
                    "expected finite corners, each below region_max_m",
                ));
            }
        }
        for (field, [lo, hi]) in [
            ("camera_height_m", self.camera_height_m),
            ("light_intensity", self.light_intensity),
            ("ambient", self.ambient),
            ("axial_scale", self.axial_scale),
        ] {
            if !ordered(lo, hi) {
                return Err(bad_field(
                    source,
                    field,
                    "expected [low, high] with low <= high",
                ));
            }
        }
        Ok(())
    }
}
