//! The training kernel behind [`super::train_ops`]'s batch norm: batch statistics, ReLU, 2x2
//! max pooling and dropout in one pass, with its backward pass. Plain slices in, plain vectors
//! out. The input map is channel-major, `[batch, channels, height, width]`, as the convolution
//! leaves it; the output (and its gradient) is channels-last, `[batch, height, width,
//! channels]`, as the next convolution reads it.

use crate::rng::SplitMix64;
use rayon::prelude::*;

/// Shape of a map going through batch norm, ReLU and optional 2x2 pooling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapShape {
    pub batch: usize,
    pub channels: usize,
    pub height: usize,
    pub width: usize,
    pub pool: bool,
}

impl MapShape {
    fn plane(&self) -> usize {
        self.height * self.width
    }

    /// Side lengths of the output map; pooling drops an odd last row or column.
    pub fn output(&self) -> (usize, usize) {
        if self.pool {
            (self.height / 2, self.width / 2)
        } else {
            (self.height, self.width)
        }
    }

    fn output_plane(&self) -> usize {
        let (h, w) = self.output();
        h * w
    }
}

/// Sum in 16 independent lanes: a sequential float sum is one long dependency chain that
/// neither vectorises nor pipelines.
fn lane_sum(values: &[f32], mut f: impl FnMut(usize, f32) -> f32) -> f32 {
    let mut lanes = [0.0f32; 16];
    let chunks = values.chunks_exact(16);
    let tail = chunks.remainder();
    for (c, chunk) in chunks.enumerate() {
        for (l, (&v, acc)) in chunk.iter().zip(&mut lanes).enumerate() {
            *acc += f(c * 16 + l, v);
        }
    }
    let start = values.len() - tail.len();
    let rest: f32 = tail.iter().enumerate().map(|(i, &v)| f(start + i, v)).sum();
    lanes.iter().sum::<f32>() + rest
}

/// Batch statistics of one channel and what normalising with them takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelStats {
    pub mean: f32,
    /// Biased (population) variance, without epsilon.
    pub variance: f32,
    pub inv_std: f32,
}

impl ChannelStats {
    /// Batch norm of this channel as `v * scale + shift`.
    fn affine(&self, gamma: f32, beta: f32) -> (f32, f32) {
        let scale = gamma * self.inv_std;
        (scale, beta - self.mean * scale)
    }
}

/// Mean and biased variance of each channel over batch and pixels: per-plane sums in f32
/// lanes, planes added in f64, the variance from a second pass around the mean.
pub fn channel_stats(z: &[f32], s: &MapShape, epsilon: f64) -> Vec<ChannelStats> {
    let plane = s.plane();
    let count = (s.batch * plane) as f64;
    (0..s.channels)
        .into_par_iter()
        .map(|c| {
            let planes = || (0..s.batch).map(|n| &z[(n * s.channels + c) * plane..][..plane]);
            let mean = planes().map(|p| lane_sum(p, |_, v| v) as f64).sum::<f64>() / count;
            let m = mean as f32;
            let variance = planes()
                .map(|p| lane_sum(p, |_, v| (v - m) * (v - m)) as f64)
                .sum::<f64>()
                / count;
            ChannelStats {
                mean: m,
                variance: variance as f32,
                inv_std: (1.0 / (variance + epsilon).sqrt()) as f32,
            }
        })
        .collect()
}

/// Inverted dropout after the activation: each output survives with probability `keep` and is
/// scaled by `1 / keep`. The mask is a function of `seed` and the output's position, so the
/// backward pass regenerates it instead of storing it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dropout {
    pub keep: f64,
    pub seed: u64,
}

impl Dropout {
    /// Multiplies plane `index` of the output (or of its gradient) by the mask's factors.
    fn apply(&self, index: usize, values: &mut [f32]) {
        let threshold = (self.keep * 4_294_967_296.0) as u64;
        let scale = (1.0 / self.keep) as f32;
        let mut rng =
            SplitMix64::new(self.seed ^ (index as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
        for pair in values.chunks_mut(2) {
            let r = rng.next_u64();
            for (v, draw) in pair.iter_mut().zip([r & 0xFFFF_FFFF, r >> 32]) {
                *v = if draw < threshold { *v * scale } else { 0.0 };
            }
        }
    }
}

/// What the forward pass keeps for the backward one.
#[derive(Debug, Clone)]
pub struct NormForward {
    pub output: Vec<f32>,
    pub stats: Vec<ChannelStats>,
    /// With pooling, which of its 2x2 window each output came from (row-major, 0..4).
    pub argmax: Vec<u8>,
}

/// `y = dropout(pool(relu(gamma * (z - mean) * inv_std + beta)))` with the batch's statistics.
pub fn norm_relu_pool(
    z: &[f32],
    gamma: &[f32],
    beta: &[f32],
    epsilon: f64,
    dropout: Option<Dropout>,
    s: &MapShape,
) -> NormForward {
    let stats = channel_stats(z, s, epsilon);
    let (plane, out_plane) = (s.plane(), s.output_plane());
    let (ph, pw) = s.output();
    let (w, channels) = (s.width, s.channels);
    let mut output = vec![0.0; s.batch * channels * out_plane];
    // Pooling choices stay channel-major: only the backward pass reads them, plane by plane.
    let mut argmax = vec![0u8; if s.pool { output.len() } else { 0 }];
    let per_sample = (channels * out_plane).max(1);
    let mut sample_args: Vec<&mut [u8]> = if s.pool {
        argmax.chunks_mut(per_sample).collect()
    } else {
        (0..s.batch).map(|_| &mut [][..]).collect()
    };
    // A thread takes whole samples, so that no two write the same cache lines.
    output
        .par_chunks_mut(per_sample)
        .zip(sample_args.par_iter_mut())
        .enumerate()
        .for_each_init(
            || vec![0.0f32; out_plane],
            |values, (n, (dst, arg))| {
                for c in 0..channels {
                    let i = n * channels + c;
                    let (scale, shift) = stats[c].affine(gamma[c], beta[c]);
                    let src = &z[i * plane..][..plane];
                    if s.pool {
                        let arg = &mut arg[c * out_plane..][..out_plane];
                        for py in 0..ph {
                            for px in 0..pw {
                                let at = 2 * py * w + 2 * px;
                                let window = [src[at], src[at + 1], src[at + w], src[at + w + 1]];
                                let (mut best, mut best_at) = (window[0] * scale + shift, 0u8);
                                for (j, &v) in window.iter().enumerate().skip(1) {
                                    let a = v * scale + shift;
                                    if a > best {
                                        (best, best_at) = (a, j as u8);
                                    }
                                }
                                values[py * pw + px] = best.max(0.0);
                                arg[py * pw + px] = best_at;
                            }
                        }
                    } else {
                        for (d, &v) in values.iter_mut().zip(src) {
                            *d = (v * scale + shift).max(0.0);
                        }
                    }
                    if let Some(d) = dropout {
                        d.apply(i, values);
                    }
                    for (p, &v) in values.iter().enumerate() {
                        dst[p * channels + c] = v;
                    }
                }
            },
        );
    NormForward {
        output,
        stats,
        argmax,
    }
}

/// Gradients of [`norm_relu_pool`] with respect to `z`, `gamma` and `beta`.
#[derive(Debug, Clone)]
pub struct NormGrads {
    pub z: Vec<f32>,
    pub gamma: Vec<f32>,
    pub beta: Vec<f32>,
}

/// The backward pass: undo the dropout mask, route each output's gradient to the pixel
/// pooling chose where ReLU let it through, then through batch norm with its batch statistics:
/// `dz = gamma * inv_std / M * (M * dy - Σ dy - x̂ Σ dy x̂)`, `dgamma = Σ dy x̂`, `dbeta = Σ dy`.
#[allow(clippy::too_many_arguments)]
pub fn norm_relu_pool_backward(
    z: &[f32],
    gamma: &[f32],
    beta: &[f32],
    dropout: Option<Dropout>,
    forward: &NormForward,
    grad_output: &[f32],
    s: &MapShape,
) -> NormGrads {
    let (plane, out_plane) = (s.plane(), s.output_plane());
    let (ph, pw) = s.output();
    let w = s.width;
    let stats = &forward.stats;
    // dy: the gradient at the normalised, pre-ReLU map; with it each plane's Σ dy and Σ dy z.
    let mut dy = vec![0.0f32; z.len()];
    let mut plane_sums = vec![(0.0f32, 0.0f32); s.batch * s.channels];
    dy.par_chunks_mut(plane)
        .zip(plane_sums.par_iter_mut())
        .enumerate()
        .for_each(|(i, (dst, sums))| {
            let c = i % s.channels;
            let src = &z[i * plane..][..plane];
            let n = i / s.channels;
            let sample = &grad_output[n * s.channels * out_plane..][..s.channels * out_plane];
            let mut g: Vec<f32> = sample.iter().skip(c).step_by(s.channels).copied().collect();
            if let Some(d) = dropout {
                d.apply(i, &mut g);
            }
            let (scale, shift) = stats[c].affine(gamma[c], beta[c]);
            let active = |v: f32| v * scale + shift > 0.0;
            if s.pool {
                let arg = &forward.argmax[i * out_plane..][..out_plane];
                for py in 0..ph {
                    for px in 0..pw {
                        let j = arg[py * pw + px] as usize;
                        let at = (2 * py + j / 2) * w + 2 * px + j % 2;
                        if active(src[at]) {
                            dst[at] = g[py * pw + px];
                        }
                    }
                }
            } else {
                for ((d, &v), &gv) in dst.iter_mut().zip(src).zip(&g) {
                    if active(v) {
                        *d = gv;
                    }
                }
            }
            *sums = (lane_sum(dst, |_, g| g), lane_sum(dst, |k, g| g * src[k]));
        });
    // Σ dy x̂ = inv_std * (Σ dy z - mean * Σ dy).
    let sums: Vec<(f64, f64)> = (0..s.channels)
        .map(|c| {
            let (sum, sum_z) = (0..s.batch)
                .map(|n| plane_sums[n * s.channels + c])
                .fold((0.0f64, 0.0f64), |(a, b), (x, y)| {
                    (a + x as f64, b + y as f64)
                });
            let st = stats[c];
            (sum, st.inv_std as f64 * (sum_z - st.mean as f64 * sum))
        })
        .collect();
    let count = (s.batch * plane) as f32;
    let mut dz = dy;
    dz.par_chunks_mut(plane).enumerate().for_each(|(i, dst)| {
        let c = i % s.channels;
        let st = stats[c];
        let (mean_dy, mean_dy_x) = (sums[c].0 as f32 / count, sums[c].1 as f32 / count);
        let k = gamma[c] * st.inv_std;
        for (d, &v) in dst.iter_mut().zip(&z[i * plane..][..plane]) {
            *d = k * (*d - mean_dy - (v - st.mean) * st.inv_std * mean_dy_x);
        }
    });
    NormGrads {
        z: dz,
        gamma: sums.iter().map(|s| s.1 as f32).collect(),
        beta: sums.iter().map(|s| s.0 as f32).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropout_keeps_its_share_scaled_and_repeats_its_mask_per_seed() {
        let d = Dropout {
            keep: 0.6,
            seed: 11,
        };
        let mut a = vec![1.0f32; 50_000];
        d.apply(3, &mut a);
        let kept = a.iter().filter(|&&v| v != 0.0).count() as f64 / a.len() as f64;
        assert!((kept - 0.6).abs() < 0.01, "kept {kept}");
        assert!(a.iter().all(|&v| v == 0.0 || (v - 1.0 / 0.6).abs() < 1e-6));
        let mut again = vec![1.0f32; 50_000];
        d.apply(3, &mut again);
        assert_eq!(a, again, "same seed and plane, same mask");
        let mut other = vec![1.0f32; 50_000];
        d.apply(4, &mut other);
        assert_ne!(a, other, "another plane, another mask");
    }

    /// The backward pass against central differences of `Σ r·y`, with pooling and dropout.
    #[test]
    fn norm_backward_matches_finite_differences() {
        let mut rng = SplitMix64::new(5);
        for pool in [true, false] {
            let s = MapShape {
                batch: 2,
                channels: 2,
                height: 4,
                width: 6,
                pool,
            };
            let z: Vec<f32> = (0..2 * 2 * 24)
                .map(|_| rng.between(-2.0, 2.0) as f32)
                .collect();
            let (gamma, beta) = (vec![1.5, -0.7], vec![0.2, 0.4]);
            let dropout = Some(Dropout { keep: 0.7, seed: 9 });
            let forward = norm_relu_pool(&z, &gamma, &beta, 1e-5, dropout, &s);
            let r: Vec<f32> = (0..forward.output.len())
                .map(|_| rng.between(-1.0, 1.0) as f32)
                .collect();
            let loss = |z: &[f32], gamma: &[f32], beta: &[f32]| -> f64 {
                let y = norm_relu_pool(z, gamma, beta, 1e-5, dropout, &s).output;
                y.iter().zip(&r).map(|(a, b)| (a * b) as f64).sum()
            };
            let grads = norm_relu_pool_backward(&z, &gamma, &beta, dropout, &forward, &r, &s);
            let h = 1e-3f32;
            let numeric = |f: &dyn Fn(f32) -> f64| (f(h) - f(-h)) / (2.0 * h as f64);
            for i in 0..z.len() {
                let d = numeric(&|e| {
                    let mut zz = z.clone();
                    zz[i] += e;
                    loss(&zz, &gamma, &beta)
                });
                assert!(
                    (d - grads.z[i] as f64).abs() < 2e-2,
                    "dz[{i}] {d} {}",
                    grads.z[i]
                );
            }
            for c in 0..2 {
                let dg = numeric(&|e| {
                    let mut g = gamma.clone();
                    g[c] += e;
                    loss(&z, &g, &beta)
                });
                let db = numeric(&|e| {
                    let mut b = beta.clone();
                    b[c] += e;
                    loss(&z, &gamma, &b)
                });
                assert!((dg - grads.gamma[c] as f64).abs() < 2e-2, "dgamma {dg}");
                assert!((db - grads.beta[c] as f64).abs() < 2e-2, "dbeta {db}");
            }
        }
    }
}
