//! The scene's `[camera]` table: the synthetic Xtion's pose, intrinsics, light and sensor
//! noise. It is part of the scene file, so it lives with the scene; the camera reads it.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use twinpick_frame::CameraIntrinsics;

/// The scene's `[camera]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Optical centre, base frame, metres (default 1.3 m over the belt's middle).
    pub position_m: [f64; 3],
    /// A point on the optical axis.
    pub look_at_m: [f64; 3],
    /// Which way the image's +u (right) points, roughly; made square to the axis.
    pub right_m: [f64; 3],
    pub intrinsics: CameraIntrinsics,
    /// Nearest and farthest surfaces drawn at all, metres.
    pub near_m: f64,
    pub far_m: f64,
    pub light: LightConfig,
    pub noise: NoiseConfig,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            position_m: [0.7, 0.0, 1.3],
            look_at_m: [0.7, 0.0, 0.0],
            right_m: [0.0, -1.0, 0.0],
            intrinsics: CameraIntrinsics::XTION,
            near_m: 0.1,
            far_m: 10.0,
            light: LightConfig::default(),
            noise: NoiseConfig::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightConfig {
    /// Towards the light, base frame.
    pub direction: [f64; 3],
    pub intensity: f64,
    pub colour: [f64; 3],
    pub ambient: f64,
}

impl Default for LightConfig {
    fn default() -> Self {
        LightConfig {
            direction: [0.3, -0.2, 1.0],
            intensity: 0.75,
            colour: [1.0, 1.0, 1.0],
            ambient: 0.35,
        }
    }
}

impl CameraConfig {
    /// The camera's pose in the base frame (optical frame: z forward, x right, y down).
    pub fn base_from_camera(&self) -> Isometry3<f64> {
        twinpick_robot::calibration::base_from_camera_looking_at(
            self.position_m,
            self.look_at_m,
            self.right_m,
        )
    }
}

/// The axial noise's curve: sigma = constant + quadratic (z - 0.4 m)², plus Nguyen et al.'s
/// term for surfaces seen at an angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxialModel {
    /// Fitted to the tables of three PrimeSense-family scans (`scripts/table_noise.py` on the
    /// mOSD scans, through the model's own disparity steps): 1.40 mm + 0.60 mm/m² (z - 0.4)²;
    /// 2.4 mm of noise on the belt at 1.3 m.
    #[default]
    Fitted,
    /// Nguyen, Izadi and Lovell (2012), measured on a Kinect: 1.2 mm + 1.9 mm/m² (z - 0.4)²;
    /// as the fit up to 0.85 m, 1.3 to 1.45 times its noise from 1.35 m (3.1 mm at 1.3 m).
    /// The twin's default until the fit; the stronger preset.
    Nguyen2012,
}

impl AxialModel {
    /// The curve's constant and quadratic coefficients, metres and metres per m².
    pub fn coefficients(self) -> (f64, f64) {
        match self {
            AxialModel::Fitted => (0.0014, 0.0006),
            AxialModel::Nguyen2012 => (0.0012, 0.0019),
        }
    }
}

/// The sensor model's switches and strengths (the camera's `noise` module applies them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    pub seed: u64,
    /// Nearest and farthest depth reported, metres (0.8 and 3.5 for the Xtion).
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Projector to IR camera, camera frame, metres (75 mm along x).
    pub projector_offset_m: [f64; 3],
    pub shadows: bool,
    /// A pixel counts as lit when the projector sees its point within this depth, metres.
    pub shadow_tolerance_m: f64,
    pub axial: bool,
    /// Which curve the axial standard deviation follows with depth.
    pub axial_model: AxialModel,
    /// Multiplies the axial standard deviation.
    pub axial_scale: f64,
    pub lateral: bool,
    pub lateral_scale: f64,
    /// Disparity steps of 1/8 px and output in whole millimetres.
    pub quantise: bool,
    /// Disparity step, pixels (the PS1080's is 1/8).
    pub disparity_step_px: f64,
    pub grazing_dropout: bool,
    /// Surfaces seen at more than this angle from face-on lose pixels, more the steeper, all
    /// of them at `grazing_full_deg`.
    pub grazing_start_deg: f64,
    pub grazing_full_deg: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        NoiseConfig {
            seed: 0,
            min_range_m: 0.8,
            max_range_m: 3.5,
            projector_offset_m: [0.075, 0.0, 0.0],
            shadows: true,
            shadow_tolerance_m: 0.01,
            axial: true,
            axial_model: AxialModel::default(),
            axial_scale: 1.0,
            lateral: true,
            lateral_scale: 1.0,
            quantise: true,
            disparity_step_px: 0.125,
            grazing_dropout: true,
            grazing_start_deg: 75.0,
            grazing_full_deg: 85.0,
        }
    }
}
