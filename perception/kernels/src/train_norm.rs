//! The training kernel behind the classifier's batch norm: normalisation with the batch's
//! statistics (which the convolution hands over), ReLU, 2x2 max pooling and dropout in one
//! pass, with its backward pass in two. Plain slices in, plain vectors out. Maps are
//! channels-last, `[batch, height, width, channels]`, in and out, as the convolutions around
//! it write and read them: a pixel's channels are contiguous, so the per-channel loops run
//! across them.

use crate::memory::par_written;
use crate::moments::Moments;
use rayon::prelude::*;
use twinpick_rng::SplitMix64;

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
    /// Values of one sample's input map.
    fn sample_len(&self) -> usize {
        self.height * self.width * self.channels
    }

    /// Side lengths of the output map; pooling drops an odd last row or column.
    pub fn output(&self) -> (usize, usize) {
        if self.pool {
            (self.height / 2, self.width / 2)
        } else {
            (self.height, self.width)
        }
    }

    /// Values of one sample's output map.
    fn output_len(&self) -> usize {
        let (h, w) = self.output();
        h * w * self.channels
    }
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

/// Adds per-sample sums channel by channel.
fn add_sums(mut a: Vec<f64>, b: Vec<f64>) -> Vec<f64> {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
    a
}

/// Mean and biased variance of each channel over batch and pixels, as the convolution gathers
/// them ([`Moments`]), sample by sample and merged in sample order.
pub fn channel_stats(z: &[f32], s: &MapShape, epsilon: f64) -> Vec<ChannelStats> {
    let per_sample: Vec<Moments> = z
        .par_chunks(s.sample_len().max(1))
        .map(|sample| Moments::of_pixels(sample, s.channels))
        .collect();
    let moments = Moments::merged(s.channels, &per_sample);
    let mean: Vec<f32> = moments.mean().iter().map(|&m| m as f32).collect();
    let variance: Vec<f32> = moments.variance().iter().map(|&v| v as f32).collect();
    stats_of(&mean, &variance, epsilon)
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
    /// Multiplies sample `index`'s output (or its gradient) by the mask's factors.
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
    /// With pooling, which of its 2x2 window (row-major, 0..4) each output came from, laid out
    /// as the output, one vector per sample.
    pub argmax: Vec<Vec<u8>>,
    /// With pooling, the pre-norm value each output came from, laid out likewise: the
    /// backward pass reads these instead of gathering them from the whole map.
    pub chosen: Vec<Vec<f32>>,
}

/// The scale and shift of every channel.
fn affines(stats: &[ChannelStats], gamma: &[f32], beta: &[f32]) -> (Vec<f32>, Vec<f32>) {
    stats
        .iter()
        .zip(gamma.iter().zip(beta))
        .map(|(st, (&g, &b))| st.affine(g, b))
        .unzip()
}

/// The statistics batch norm divides by, from the batch's mean and biased variance.
pub fn stats_of(mean: &[f32], variance: &[f32], epsilon: f64) -> Vec<ChannelStats> {
    mean.iter()
        .zip(variance)
        .map(|(&m, &v)| ChannelStats {
            mean: m,
            variance: v,
            inv_std: (1.0 / (f64::from(v) + epsilon).sqrt()) as f32,
        })
        .collect()
}

/// `y = dropout(pool(relu(gamma * (z - mean) * inv_std + beta)))` with the batch's statistics,
/// computed here.
pub fn norm_relu_pool(
    z: &[f32],
    gamma: &[f32],
    beta: &[f32],
    epsilon: f64,
    dropout: Option<Dropout>,
    s: &MapShape,
) -> NormForward {
    norm_relu_pool_with(z, channel_stats(z, s, epsilon), gamma, beta, dropout, s)
}

/// [`norm_relu_pool`] with the batch's statistics given (the convolution gathers them as it
/// writes `z`), so that this is one pass over the map.
pub fn norm_relu_pool_with(
    z: &[f32],
    stats: Vec<ChannelStats>,
    gamma: &[f32],
    beta: &[f32],
    dropout: Option<Dropout>,
    s: &MapShape,
) -> NormForward {
    let (scale, shift) = affines(&stats, gamma, beta);
    let (c, w) = (s.channels, s.width);
    let (ph, pw) = s.output();
    let (n_in, n_out) = (s.sample_len().max(1), s.output_len().max(1));
    let (output, choices) = par_written(s.batch * s.output_len(), n_out, |n, mut sink| {
        let src = &z[n * n_in..][..n_in];
        let mut arg = vec![0u8; if s.pool { n_out } else { 0 }];
        let mut chosen = vec![0.0f32; if s.pool { n_out } else { 0 }];
        if s.pool {
            let mut row = vec![0.0f32; pw * c];
            for py in 0..ph {
                for px in 0..pw {
                    let pixel = |dy: usize, dx: usize| {
                        let at = ((2 * py + dy) * w + 2 * px + dx) * c;
                        &src[at..at + c]
                    };
                    let (p0, p1, p2, p3) = (pixel(0, 0), pixel(0, 1), pixel(1, 0), pixel(1, 1));
                    let o = (py * pw + px) * c;
                    let (dst, dst_arg) = (&mut row[px * c..][..c], &mut arg[o..o + c]);
                    let dst_chosen = &mut chosen[o..o + c];
                    let (scale, shift) = (&scale[..c], &shift[..c]);
                    // Every slice is `c` long, so the loop runs without bounds checks and
                    // vectorises; ties go to the earliest pixel of the window.
                    for ch in 0..c {
                        let (sc, sh) = (scale[ch], shift[ch]);
                        let (mut best, mut at, mut from) = (p0[ch] * sc + sh, 0u8, p0[ch]);
                        for (j, v) in [(1u8, p1[ch]), (2, p2[ch]), (3, p3[ch])] {
                            let a = v * sc + sh;
                            if a > best {
                                (best, at, from) = (a, j, v);
                            }
                        }
                        dst[ch] = best.max(0.0);
                        dst_arg[ch] = at;
                        dst_chosen[ch] = from;
                    }
                }
                sink.extend(&row);
            }
        } else {
            let mut row = vec![0.0f32; w * c];
            for src_row in src.chunks_exact(w * c) {
                for (dst, pixel) in row.chunks_exact_mut(c).zip(src_row.chunks_exact(c)) {
                    for (ch, (d, &v)) in dst.iter_mut().zip(pixel).enumerate() {
                        *d = (v * scale[ch] + shift[ch]).max(0.0);
                    }
                }
                sink.extend(&row);
            }
        }
        let out = sink.finish();
        if let Some(d) = dropout {
            d.apply(n, out);
        }
        (out, (arg, chosen))
    });
    let (argmax, chosen) = choices.into_iter().unzip();
    NormForward {
        output,
        stats,
        argmax,
        chosen,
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
/// Two passes: the first routes the output gradient (a map a quarter of `z`'s size when
/// pooled) and sums it; the second writes every `dz` from it, without a full-size `dy`.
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
    let stats = &forward.stats;
    let (scale, shift) = affines(stats, gamma, beta);
    let (c, w) = (s.channels, s.width);
    let (ph, pw) = s.output();
    let (n_in, n_out) = (s.sample_len().max(1), s.output_len().max(1));
    // The output gradient where it reaches the pre-ReLU map (zero where dropout or ReLU
    // stopped it), laid out as the output, with each sample's Σ dy and Σ dy z per channel (f32
    // over an output row, f64 across rows).
    let (routed, per_sample) = par_written(s.batch * s.output_len(), n_out, |n, mut sink| {
        let len = sink.remaining();
        sink.extend(&grad_output[n * n_out..][..len]);
        let dst = sink.finish();
        if let Some(d) = dropout {
            d.apply(n, dst);
        }
        // The pre-norm value each output came from: with pooling the forward kept them, laid
        // out as the output; without, they are `z` itself.
        let chosen = if s.pool {
            forward.chosen.get(n).map_or(&[][..], Vec::as_slice)
        } else {
            &z[n * n_in..][..n_in]
        };
        let (mut sum, mut sum_z) = (vec![0.0f64; c], vec![0.0f64; c]);
        let (mut row_sum, mut row_sum_z) = (vec![0.0f32; c], vec![0.0f32; c]);
        let row = (pw * c).max(1);
        for (row_g, row_v) in dst.chunks_mut(row).zip(chosen.chunks(row)) {
            row_sum.fill(0.0);
            row_sum_z.fill(0.0);
            for (g_pixel, v_pixel) in row_g.chunks_exact_mut(c).zip(row_v.chunks_exact(c)) {
                for (((g, &v), (&sc, &sh)), (rs, rz)) in g_pixel
                    .iter_mut()
                    .zip(v_pixel)
                    .zip(scale.iter().zip(&shift))
                    .zip(row_sum.iter_mut().zip(row_sum_z.iter_mut()))
                {
                    let through = if v * sc + sh > 0.0 { *g } else { 0.0 };
                    *g = through;
                    *rs += through;
                    *rz += through * v;
                }
            }
            for ch in 0..c {
                sum[ch] += row_sum[ch] as f64;
                sum_z[ch] += row_sum_z[ch] as f64;
            }
        }
        (dst, (sum, sum_z))
    });
    // Σ dy x̂ = inv_std * (Σ dy z - mean * Σ dy).
    let (sum, sum_z) = per_sample
        .into_iter()
        .fold((vec![0.0; c], vec![0.0; c]), |(a, b), (x, y)| {
            (add_sums(a, x), add_sums(b, y))
        });
    let sum_x: Vec<f64> = (0..c)
        .map(|ch| stats[ch].inv_std as f64 * (sum_z[ch] - stats[ch].mean as f64 * sum[ch]))
        .collect();
    // dz = k (dy - mean_dy - (z - mean) inv_std mean_dy_x), as dy * alpha + z * beta + offset
    // with one coefficient array each, so that the pass over the map vectorises.
    let count = (s.batch * s.height * s.width) as f64;
    let (mut alpha, mut beta_z, mut offset) = (vec![0.0f32; c], vec![0.0f32; c], vec![0.0f32; c]);
    for ch in 0..c {
        let st = stats[ch];
        let (mean_dy, mean_dy_x) = ((sum[ch] / count) as f32, (sum_x[ch] / count) as f32);
        let k = gamma[ch] * st.inv_std;
        alpha[ch] = k;
        beta_z[ch] = -k * st.inv_std * mean_dy_x;
        offset[ch] = k * (st.mean * st.inv_std * mean_dy_x - mean_dy);
    }
    let coefficients = Coefficients {
        alpha: &alpha,
        beta_z: &beta_z,
        offset: &offset,
    };
    let (dz, _) = par_written(z.len(), n_in, |n, mut sink| {
        let src = &z[n * n_in..][..sink.remaining()];
        let g = &routed[(n * n_out).min(routed.len())..];
        let mut row = vec![0.0f32; w * c];
        // The gradient at each pixel of a window's row: the routed one where pooling chose
        // it, none elsewhere.
        let mut dy = vec![0.0f32; w * c];
        for (y, z_row) in src.chunks_exact(w * c).enumerate() {
            if !s.pool {
                coefficients.apply(&mut row, z_row, &g[y * w * c..][..w * c]);
            } else if y < 2 * ph {
                let o = (y / 2) * pw * c;
                let (args, g) = (&forward.argmax[n][o..][..pw * c], &g[o..][..pw * c]);
                let row_bit = (y % 2) as u8 * 2;
                for (px, (args, g)) in args.chunks_exact(c).zip(g.chunks_exact(c)).enumerate() {
                    for col in 0..2 {
                        let j = row_bit + col as u8;
                        let d = &mut dy[(2 * px + col) * c..][..c];
                        for ((d, &a), &g) in d.iter_mut().zip(args).zip(g) {
                            *d = if a == j { g } else { 0.0 };
                        }
                    }
                }
                // A column pooling dropped gets no gradient from the output.
                dy[2 * pw * c..].fill(0.0);
                coefficients.apply(&mut row, z_row, &dy);
            } else {
                dy.fill(0.0);
                coefficients.apply(&mut row, z_row, &dy);
            }
            sink.extend(&row);
        }
        (sink.finish(), ())
    });
    NormGrads {
        z: dz,
        gamma: sum_x.iter().map(|&v| v as f32).collect(),
        beta: sum.iter().map(|&v| v as f32).collect(),
    }
}

/// `dz = dy * alpha + z * beta_z + offset` per channel.
struct Coefficients<'a> {
    alpha: &'a [f32],
    beta_z: &'a [f32],
    offset: &'a [f32],
}

impl Coefficients<'_> {
    /// One map row: `z_row` and `dy` (its gradient) in, `dz` out, pixel by pixel.
    fn apply(&self, dz: &mut [f32], z_row: &[f32], dy: &[f32]) {
        let c = self.alpha.len();
        for ((d, z), g) in dz
            .chunks_exact_mut(c)
            .zip(z_row.chunks_exact(c))
            .zip(dy.chunks_exact(c))
        {
            for ((((d, &v), &g), &a), (&b, &o)) in d
                .iter_mut()
                .zip(z)
                .zip(g)
                .zip(self.alpha)
                .zip(self.beta_z.iter().zip(self.offset))
            {
                *d = g * a + v * b + o;
            }
        }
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
        assert_eq!(a, again, "same seed and sample, same mask");
        let mut other = vec![1.0f32; 50_000];
        d.apply(4, &mut other);
        assert_ne!(a, other, "another sample, another mask");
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
