//! The Xtion's depth as its PS1080 reports it, from a perfect render: range limits, projector
//! shadows, dropouts on grazing surfaces, lateral jitter at edges, axial noise growing with
//! distance (Nguyen, Izadi, Lovell 2012), disparity quantisation and 1 mm output steps
//! (../shared/docs/facts-ur10-xtion.md §4). Every effect has a switch and a strength; a seed
//! makes it reproducible.

use rayon::prelude::*;
use std::f64::consts::FRAC_PI_2;
use twinpick_rng::SplitMix64;

use crate::scene::camera::{AxialModel, NoiseConfig};

/// Nguyen et al.'s axial standard deviation, metres, at depth `z` (m) and surface angle
/// `theta` (rad, 0 face-on).
pub fn axial_sigma_m(z: f64, theta: f64) -> f64 {
    axial_sigma_of(AxialModel::Nguyen2012, z, theta)
}

/// The axial standard deviation of `model`, metres, at depth `z` (m) and surface angle
/// `theta` (rad, 0 face-on); the angle's term is Nguyen et al.'s in both.
pub fn axial_sigma_of(model: AxialModel, z: f64, theta: f64) -> f64 {
    let theta = theta.min(FRAC_PI_2 - 1e-3);
    let (constant, quadratic) = model.coefficients();
    constant
        + quadratic * (z - 0.4).powi(2)
        + (0.0001 / z.sqrt()) * theta * theta / (FRAC_PI_2 - theta).powi(2)
}

/// Nguyen et al.'s lateral standard deviation, pixels.
pub fn lateral_sigma_px(theta: f64) -> f64 {
    let theta = theta.min(FRAC_PI_2 - 1e-3);
    0.8 + 0.035 * theta / (FRAC_PI_2 - theta)
}

/// Depth after the PS1080's disparity quantisation: disparity `f b / z` to the nearest
/// `step` pixels, back to depth.
pub fn quantise_depth_m(z: f64, fx: f64, baseline_m: f64, step_px: f64) -> f64 {
    let disparity = fx * baseline_m / z;
    let q = (disparity / step_px).round().max(1.0) * step_px;
    fx * baseline_m / q
}

pub(crate) struct Gaussian {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    pub(crate) fn new(seed: u64) -> Self {
        Gaussian {
            rng: SplitMix64::new(seed),
            spare: None,
        }
    }

    pub(crate) fn unit(&mut self) -> f64 {
        ((self.rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal, by Box-Muller.
    pub(crate) fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u, v) = (self.unit(), self.unit());
        let r = (-2.0 * u.ln()).sqrt();
        let a = std::f64::consts::TAU * v;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// A perfect render, as the sensor model takes it.
#[derive(Debug, Clone, Copy)]
pub struct Perfect<'a> {
    pub width: usize,
    pub height: usize,
    pub fx: f64,
    /// Metres along the optical axis, 0 where nothing was drawn.
    pub depth_m: &'a [f32],
    /// |cos| of the angle between surface normal and viewing ray.
    pub cos_view: &'a [f32],
    /// Whether the projector lights each pixel (`None`: all lit).
    pub lit: Option<&'a [bool]>,
}

/// The sensor's depth in metres (0: no depth) for frame number `frame_seed` of a perfect render.
pub fn apply(config: &NoiseConfig, frame_seed: u64, perfect: &Perfect<'_>) -> Vec<f32> {
    let Perfect {
        width,
        height,
        fx,
        depth_m,
        cos_view,
        lit,
    } = *perfect;
    let baseline = config.projector_offset_m[0]
        .hypot(config.projector_offset_m[1])
        .max(1e-3);
    let angle = |i: usize| f64::from(cos_view[i]).clamp(0.0, 1.0).acos();
    // A depth step this large between neighbours is an edge, where lateral noise shows; on
    // smooth surfaces moving a sample by a pixel changes nothing measurable.
    let edge_step_m = 0.01f32;
    let is_edge = |x: usize, y: usize| {
        let z = depth_m[y * width + x];
        let mut edge = false;
        for (dx, dy) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
            let (nx, ny) = (x as isize + dx, y as isize + dy);
            if nx >= 0 && ny >= 0 && (nx as usize) < width && (ny as usize) < height {
                let n = depth_m[ny as usize * width + nx as usize];
                edge |= (n - z).abs() > edge_step_m;
            }
        }
        edge
    };
    let frame_key = config.seed ^ frame_seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mut out = vec![0.0f32; width * height];
    // Rows in parallel, each with its own stream: the same frame whatever the thread count.
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let mut noise = Gaussian::new(frame_key ^ (y as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
        for (x, slot) in row.iter_mut().enumerate() {
            let i = y * width + x;
            let mut source = i;
            if config.lateral && depth_m[i] > 0.0 && is_edge(x, y) {
                let s = lateral_sigma_px(angle(i)) * config.lateral_scale;
                let dx = (noise.normal() * s).round() as isize;
                let dy = (noise.normal() * s).round() as isize;
                let (sx, sy) = (x as isize + dx, y as isize + dy);
                if sx >= 0 && sy >= 0 && (sx as usize) < width && (sy as usize) < height {
                    source = sy as usize * width + sx as usize;
                }
            }
            let z = f64::from(depth_m[source]);
            if z <= 0.0 || z < config.min_range_m || z > config.max_range_m {
                continue;
            }
            if config.shadows && lit.is_some_and(|lit| !lit[source]) {
                continue;
            }
            let theta = angle(source);
            if config.grazing_dropout {
                let (a, b) = (
                    config.grazing_start_deg.to_radians(),
                    config.grazing_full_deg.to_radians(),
                );
                if theta >= b || (theta > a && noise.unit() < (theta - a) / (b - a)) {
                    continue;
                }
            }
            let mut z = z;
            if config.axial {
                z += noise.normal()
                    * axial_sigma_of(config.axial_model, z, theta)
                    * config.axial_scale;
            }
            if config.quantise {
                z = quantise_depth_m(z, fx, baseline, config.disparity_step_px);
                z = (z * 1000.0).round() / 1000.0;
            }
            if z >= config.min_range_m && z <= config.max_range_m {
                *slot = z as f32;
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_published_figures_come_out() {
        // facts §4: 1.9 mm at 1 m, 6.1 mm at 2 m, 14 mm at 3 m (face-on).
        assert!((axial_sigma_m(1.0, 0.0) - 0.00188).abs() < 1e-4);
        assert!((axial_sigma_m(2.0, 0.0) - 0.00606).abs() < 1e-4);
        assert!((axial_sigma_m(3.0, 0.0) - 0.01404).abs() < 1e-4);
        // The fitted curve: the same near the sensor, weaker far from it.
        assert!((axial_sigma_of(AxialModel::Fitted, 1.3, 0.0) - 0.001886).abs() < 1e-6);
        assert!(axial_sigma_of(AxialModel::Fitted, 0.7, 0.0) > axial_sigma_m(0.7, 0.0));
        assert!(axial_sigma_of(AxialModel::Fitted, 1.5, 0.0) < 0.7 * axial_sigma_m(1.5, 0.0));
        assert!((lateral_sigma_px(0.0) - 0.8).abs() < 1e-12);
    }

    #[test]
    fn quantisation_steps_grow_with_the_square_of_depth() {
        let (f, b) = (570.3422, 0.075);
        // Δz ≈ z² Δd / (f b): 2.9 mm at 1 m, 11.7 mm at 2 m.
        let step = |z: f64| {
            let d = f * b / z;
            f * b / (d - 0.125) - f * b / d
        };
        assert!((step(1.0) - 0.0029).abs() < 2e-4, "{}", step(1.0));
        assert!((step(2.0) - 0.0117).abs() < 5e-4, "{}", step(2.0));
        let q = quantise_depth_m(1.2345, f, b, 0.125);
        assert!((q - 1.2345).abs() < step(1.2345));
    }
}
