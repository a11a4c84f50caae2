//! The inference kernel behind the fused convolution, channels-last: maps are
//! `[batch, height, width, channels]`. Each sample's output rows are cut into tiles whose
//! im2col patches stay in a core's L2 cache; a tile is its patches (one row of `k * k * in`
//! values per output pixel), one matrix product by the weights, then the folded batch-norm
//! shift, ReLU and (optionally) 2x2 max pooling in one pass. Weights are `[k * k * in, out]`,
//! rows ordered (ky, kx, in), batch norm already folded in.

use crate::matmul::{View, matmul};
pub use crate::shape::ConvShape;
use rayon::prelude::*;
use std::cell::RefCell;

/// Patches of the convolved rows `first..first + rows` of one channels-last sample: patch
/// `(oy, ox)` is the `k x k x in` block under it, each kernel row one contiguous copy.
pub(super) fn patches(x: &[f32], s: &ConvShape, first: usize, rows: usize, out: &mut [f32]) {
    // The first layers' runs are 5 (depth) and 15 (colour) values: copies of a known length
    // compile to a few moves, where a call to memcpy per run cost more than the copying.
    match s.kernel * s.channels_in {
        5 => patches_of::<5>(x, s, first, rows, out),
        15 => patches_of::<15>(x, s, first, rows, out),
        _ => patches_of::<0>(x, s, first, rows, out),
    }
}

/// [`patches`] with runs of `RUN` values (0: of `k * in`, known only at run time).
fn patches_of<const RUN: usize>(
    x: &[f32],
    s: &ConvShape,
    first: usize,
    rows: usize,
    out: &mut [f32],
) {
    let (k, c) = (s.kernel, s.channels_in);
    let (_, wo) = s.convolved();
    let run = if RUN == 0 { k * c } else { RUN };
    let mut dst = out.chunks_exact_mut(run);
    for oy in first..first + rows {
        for ox in 0..wo {
            for ky in 0..k {
                let start = ((oy + ky) * s.width + ox) * c;
                if let Some(d) = dst.next() {
                    d.copy_from_slice(&x[start..start + run]);
                }
            }
        }
    }
}

/// Shift, ReLU and pooling of a tile's product: `rows` convolved rows of `wo` pixels, row `r`
/// starting at pixel `r * pitch` of the product, each pixel `out` channels.
pub(super) fn epilogue(
    product: &[f32],
    pitch: usize,
    shift: &[f32],
    s: &ConvShape,
    rows: usize,
    out: &mut [f32],
) {
    let co = s.channels_out;
    let (_, wo) = s.convolved();
    if !s.pool {
        let pixels = out.chunks_exact_mut(co);
        let sources = (0..rows).flat_map(|r| (0..wo).map(move |x| r * pitch + x));
        for (o, p) in pixels.zip(sources) {
            let p = &product[p * co..(p + 1) * co];
            for ((d, &v), &b) in o.iter_mut().zip(p).zip(shift) {
                *d = (v + b).max(0.0);
            }
        }
        return;
    }
    let pw = wo / 2;
    for py in 0..rows / 2 {
        for px in 0..pw {
            let at = |dy: usize, dx: usize| {
                let pixel = (2 * py + dy) * pitch + 2 * px + dx;
                &product[pixel * co..(pixel + 1) * co]
            };
            let (p00, p01, p10, p11) = (at(0, 0), at(0, 1), at(1, 0), at(1, 1));
            let dst = &mut out[(py * pw + px) * co..][..co];
            for c in 0..co {
                // Max before shift and ReLU: both are monotonic, so the order does not matter.
                let m = p00[c].max(p01[c]).max(p10[c]).max(p11[c]);
                dst[c] = (m + shift[c]).max(0.0);
            }
        }
    }
}

thread_local! {
    /// A thread's patch and product buffers, kept between calls so that a tile neither
    /// allocates nor faults in fresh pages.
    static TILE_SCRATCH: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// One tile: convolved rows from `first`, writing `out` (the tile's share of the sample).
fn tile(x: &[f32], weight: &[f32], shift: &[f32], s: &ConvShape, first: usize, out: &mut [f32]) {
    let (_, wo) = s.convolved();
    let rows = s.tile_rows().min(s.used_rows() - first);
    let (pixels, k2) = (rows * wo, s.column_rows());
    TILE_SCRATCH.with_borrow_mut(|(cols, product)| {
        if cols.len() < pixels * k2 {
            cols.resize(pixels * k2, 0.0);
        }
        if product.len() < pixels * s.channels_out {
            product.resize(pixels * s.channels_out, 0.0);
        }
        patches(x, s, first, rows, cols);
        matmul(
            View::rows(&cols[..pixels * k2], pixels, k2),
            View::rows(weight, k2, s.channels_out),
            product,
            false,
            1,
        );
        epilogue(&product[..pixels * s.channels_out], wo, shift, s, rows, out);
    });
}

/// The fused layer over a channels-last batch (`x` is `[batch, h, w, in]`); returns
/// `[batch, ho, wo, out]` (halved sides when pooled). Samples and their tiles are rayon's
/// tasks, so a single sample still spreads over the threads.
pub fn conv_shift_relu(
    x: &[f32],
    batch: usize,
    weight: &[f32],
    shift: &[f32],
    s: &ConvShape,
) -> Vec<f32> {
    if crate::direct::fits(s) {
        return crate::direct::conv_shift_relu(x, batch, weight, shift, s);
    }
    let (n_in, n_out) = (s.input_len(), s.output_len());
    let mut out = vec![0.0; batch * n_out];
    let rows = s.tile_rows();
    out.par_chunks_mut(n_out.max(1))
        .zip(x.par_chunks(n_in.max(1)))
        .for_each(|(o, xi)| {
            o.par_chunks_mut(s.band_output_len(rows).max(1))
                .enumerate()
                .for_each(|(t, ot)| tile(xi, weight, shift, s, t * rows, ot));
        });
    out
}

/// A dense layer with ReLU: `relu(x · W + b)`, `x` `[batch, in]`, `W` `[in, out]`.
pub fn dense_relu(x: &[f32], batch: usize, weight: &[f32], bias: &[f32]) -> Vec<f32> {
    let out_len = bias.len();
    let inputs = weight.len() / out_len.max(1);
    let mut out = vec![0.0; batch * out_len];
    matmul(
        View::rows(x, batch, inputs),
        View::rows(weight, inputs, out_len),
        &mut out,
        false,
        1,
    );
    for row in out.chunks_exact_mut(out_len.max(1)) {
        for (v, &b) in row.iter_mut().zip(bias) {
            *v = (*v + b).max(0.0);
        }
    }
    out
}

/// The convolution by its definition, term by term, for the kernels' tests: one channel-major
/// sample `x` (`[in, h, w]`) by `w` (`[out, (in, ky, kx)]`), channel-major out.
#[cfg(test)]
pub(super) fn direct_convolution(x: &[f32], w: &[f32], s: &ConvShape) -> Vec<f32> {
    let (k, h, wd) = (s.kernel, s.height, s.width);
    let (ho, wo) = s.convolved();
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
                conv[(o * ho + y) * wo + xx] = acc;
            }
        }
    }
    conv
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition of the fused layer: convolution, shift, ReLU, pooling.
    fn reference(x: &[f32], w: &[f32], shift: &[f32], s: &ConvShape) -> Vec<f32> {
        let (ho, wo) = s.convolved();
        let mut conv = direct_convolution(x, w, s);
        for (o, plane) in conv.chunks_exact_mut(ho * wo).enumerate() {
            for v in plane {
                *v = (*v + shift[o]).max(0.0);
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

    /// `[c, h, w]` planes as `[h, w, c]` pixels.
    fn channels_last(x: &[f32], c: usize, h: usize, w: usize) -> Vec<f32> {
        let mut out = vec![0.0; x.len()];
        for ch in 0..c {
            for p in 0..h * w {
                out[p * c + ch] = x[ch * h * w + p];
            }
        }
        out
    }

    #[test]
    fn matches_the_direct_definition_pooled_or_not_in_one_tile_or_many() {
        let mut rng = twinpick_rng::SplitMix64::new(9);
        // The second shape's patches span several tiles, and its odd map loses a row to pooling.
        for (channels_in, channels_out, height, width, kernel) in
            [(3, 4, 11, 9, 3), (64, 3, 31, 30, 5)]
        {
            for pool in [false, true] {
                let s = ConvShape {
                    channels_in,
                    channels_out,
                    height,
                    width,
                    kernel,
                    pool,
                };
                let k2 = s.column_rows();
                let x: Vec<f32> = (0..2 * s.input_len())
                    .map(|_| rng.between(-1.0, 1.0) as f32)
                    .collect();
                let w: Vec<f32> = (0..channels_out * k2)
                    .map(|_| rng.between(-1.0, 1.0) as f32)
                    .collect();
                let shift: Vec<f32> = (0..channels_out).map(|o| 0.1 * o as f32 - 0.1).collect();
                // [out, (c, ky, kx)] as [(ky, kx, c), out].
                let mut w_last = vec![0.0; w.len()];
                for o in 0..channels_out {
                    for c in 0..channels_in {
                        for t in 0..kernel * kernel {
                            w_last[(t * channels_in + c) * channels_out + o] =
                                w[o * k2 + c * kernel * kernel + t];
                        }
                    }
                }
                let x_last: Vec<f32> = x
                    .chunks_exact(s.input_len())
                    .flat_map(|xi| channels_last(xi, channels_in, height, width))
                    .collect();
                let both = conv_shift_relu(&x_last, 2, &w_last, &shift, &s);
                let (oh, ow) = s.output();
                for b in 0..2 {
                    let expected = reference(&x[b * s.input_len()..], &w, &shift, &s);
                    let expected = channels_last(&expected, channels_out, oh, ow);
                    let got = &both[b * s.output_len()..(b + 1) * s.output_len()];
                    assert_eq!(got.len(), expected.len());
                    for (g, e) in got.iter().zip(&expected) {
                        assert!((g - e).abs() < 1e-3, "{g} {e}");
                    }
                }
            }
        }
    }

    #[test]
    fn dense_relu_is_the_product_plus_bias_clamped() {
        let x = [1.0, -2.0, 0.5, 3.0, 0.0, -1.0];
        let w = [0.5, -1.0, 2.0, 0.25, 1.0, 1.0];
        let bias = [0.1, -0.2];
        let out = dense_relu(&x, 2, &w, &bias);
        for r in 0..2 {
            for c in 0..2 {
                let dot: f32 = (0..3).map(|i| x[r * 3 + i] * w[i * 2 + c]).sum();
                assert!((out[r * 2 + c] - (dot + bias[c]).max(0.0)).abs() < 1e-6);
            }
        }
    }
}
