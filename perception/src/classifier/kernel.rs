//! The inference kernel behind the fused convolution: im2col, one matrix product per sample,
//! then the folded batch-norm shift, ReLU and (optionally) 2x2 max pooling in a single pass
//! over the product. Weights are `[out, in * k * k]`, row-major, batch norm already folded in.

use super::matmul::{View, matmul};
use rayon::prelude::*;

/// Shapes of one fused layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    pub channels_in: usize,
    pub channels_out: usize,
    pub height: usize,
    pub width: usize,
    pub kernel: usize,
    pub pool: bool,
}

impl ConvShape {
    /// Side lengths of the convolution's map, before any pooling.
    pub fn convolved(&self) -> (usize, usize) {
        (self.height + 1 - self.kernel, self.width + 1 - self.kernel)
    }

    /// Side lengths of the output map (after pooling, when pooled).
    pub fn output(&self) -> (usize, usize) {
        let (h, w) = self.convolved();
        if self.pool { (h / 2, w / 2) } else { (h, w) }
    }

    /// Pixels of the convolution's map: the im2col matrix's columns.
    pub fn convolved_plane(&self) -> usize {
        let (h, w) = self.convolved();
        h * w
    }

    /// Rows of the im2col matrix: one per input channel and kernel tap.
    pub fn column_rows(&self) -> usize {
        self.channels_in * self.kernel * self.kernel
    }

    fn input_len(&self) -> usize {
        self.channels_in * self.height * self.width
    }

    fn output_len(&self) -> usize {
        let (h, w) = self.output();
        self.channels_out * h * w
    }
}

/// Unfolds one sample so that each output position is a column of `in * k * k` values.
pub(super) fn im2col(x: &[f32], s: &ConvShape, cols: &mut [f32]) {
    let (k, h, w) = (s.kernel, s.height, s.width);
    let (ho, wo) = s.convolved();
    let plane = ho * wo;
    for c in 0..s.channels_in {
        for ky in 0..k {
            for kx in 0..k {
                let row = &mut cols[((c * k + ky) * k + kx) * plane..][..plane];
                for oy in 0..ho {
                    let src = &x[c * h * w + (oy + ky) * w + kx..][..wo];
                    row[oy * wo..(oy + 1) * wo].copy_from_slice(src);
                }
            }
        }
    }
}

/// Shift, ReLU and pooling of one sample's product (`out x ho*wo`).
fn epilogue(product: &[f32], shift: &[f32], s: &ConvShape, out: &mut [f32]) {
    let (ho, wo) = s.convolved();
    let (ph, pw) = s.output();
    for (c, &b) in shift.iter().enumerate().take(s.channels_out) {
        let src = &product[c * ho * wo..(c + 1) * ho * wo];
        let dst = &mut out[c * ph * pw..(c + 1) * ph * pw];
        if s.pool {
            // Max before shift and ReLU: both are monotonic, so the order does not matter.
            for py in 0..ph {
                let (r0, r1) = (&src[2 * py * wo..], &src[(2 * py + 1) * wo..]);
                for px in 0..pw {
                    let m = r0[2 * px]
                        .max(r0[2 * px + 1])
                        .max(r1[2 * px])
                        .max(r1[2 * px + 1]);
                    dst[py * pw + px] = (m + b).max(0.0);
                }
            }
        } else {
            for (d, &v) in dst.iter_mut().zip(src) {
                *d = (v + b).max(0.0);
            }
        }
    }
}

/// A sample's im2col columns and matrix product, reused across the samples a thread takes.
struct Scratch {
    cols: Vec<f32>,
    product: Vec<f32>,
}

impl Scratch {
    fn new(s: &ConvShape) -> Self {
        let plane = s.convolved_plane();
        Scratch {
            cols: vec![0.0; s.column_rows() * plane],
            product: vec![0.0; s.channels_out * plane],
        }
    }
}

fn sample(
    x: &[f32],
    weight: &[f32],
    shift: &[f32],
    s: &ConvShape,
    out: &mut [f32],
    scratch: &mut Scratch,
    threads: usize,
) {
    let (k2, plane) = (s.column_rows(), s.convolved_plane());
    im2col(x, s, &mut scratch.cols);
    matmul(
        View::rows(weight, s.channels_out, k2),
        View::rows(&scratch.cols, k2, plane),
        &mut scratch.product,
        false,
        threads,
    );
    epilogue(&scratch.product, shift, s, out);
}

/// The fused layer over a batch (`x` is `[batch, in, h, w]`); returns `[batch, out, ho, wo]`.
/// A batch splits samples across rayon's threads; a single sample called from outside the
/// pool splits its matrix product instead (inside the pool, the caller is already parallel).
pub fn conv_shift_relu(
    x: &[f32],
    batch: usize,
    weight: &[f32],
    shift: &[f32],
    s: &ConvShape,
) -> Vec<f32> {
    let (n_in, n_out) = (s.input_len(), s.output_len());
    let mut out = vec![0.0; batch * n_out];
    if batch == 1 {
        let threads = match rayon::current_thread_index() {
            Some(_) => 1,
            None => rayon::current_num_threads(),
        };
        sample(x, weight, shift, s, &mut out, &mut Scratch::new(s), threads);
    } else {
        out.par_chunks_mut(n_out)
            .zip(x.par_chunks(n_in))
            .for_each_init(
                || Scratch::new(s),
                |scratch, (o, xi)| sample(xi, weight, shift, s, o, scratch, 1),
            );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct definition, for comparison.
    fn reference(x: &[f32], w: &[f32], shift: &[f32], s: &ConvShape) -> Vec<f32> {
        let (k, h, wd) = (s.kernel, s.height, s.width);
        let (ho, wo) = (h + 1 - k, wd + 1 - k);
        let mut conv = vec![0.0f32; s.channels_out * ho * wo];
        for o in 0..s.channels_out {
            for y in 0..ho {
                for xx in 0..wo {
                    let mut acc = 0.0;
                    for c in 0..s.channels_in {
                        for ky in 0..k {
                            for kx in 0..k {
                                acc += w[o * s.channels_in * k * k + (c * k + ky) * k + kx]
                                    * x[c * h * wd + (y + ky) * wd + xx + kx];
                            }
                        }
                    }
                    conv[(o * ho + y) * wo + xx] = (acc + shift[o]).max(0.0);
                }
            }
        }
        if !s.pool {
            return conv;
        }
        let (ph, pw) = (ho / 2, wo / 2);
        let mut out = vec![0.0; s.channels_out * ph * pw];
        for o in 0..s.channels_out {
            for y in 0..ph {
                for xx in 0..pw {
                    let at = |dy: usize, dx: usize| conv[(o * ho + 2 * y + dy) * wo + 2 * xx + dx];
                    out[(o * ph + y) * pw + xx] =
                        at(0, 0).max(at(0, 1)).max(at(1, 0)).max(at(1, 1));
                }
            }
        }
        out
    }

    #[test]
    fn matches_the_direct_definition_pooled_or_not_for_one_and_several_samples() {
        let mut rng = crate::rng::SplitMix64::new(9);
        for pool in [false, true] {
            let s = ConvShape {
                channels_in: 3,
                channels_out: 4,
                height: 11,
                width: 9,
                kernel: 3,
                pool,
            };
            let x: Vec<f32> = (0..2 * s.input_len())
                .map(|_| rng.between(-1.0, 1.0) as f32)
                .collect();
            let w: Vec<f32> = (0..4 * 27).map(|_| rng.between(-1.0, 1.0) as f32).collect();
            let shift = [0.1, -0.2, 0.0, 0.3];
            let both = conv_shift_relu(&x, 2, &w, &shift, &s);
            for b in 0..2 {
                let one = conv_shift_relu(
                    &x[b * s.input_len()..(b + 1) * s.input_len()],
                    1,
                    &w,
                    &shift,
                    &s,
                );
                let expected = reference(&x[b * s.input_len()..], &w, &shift, &s);
                for ((a, c), e) in one.iter().zip(&both[b * s.output_len()..]).zip(&expected) {
                    assert!((a - e).abs() < 1e-4 && (c - e).abs() < 1e-4, "{a} {c} {e}");
                }
            }
        }
    }
}
