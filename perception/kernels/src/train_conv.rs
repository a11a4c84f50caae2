//! The training convolution behind the classifier's training ops: a valid convolution and its
//! two gradients as matrix products over im2col patches. Maps are channels-last,
//! `[batch, height, width, channels]`, in and out: a patch is then `k` contiguous copies, and a
//! tile's product is its rows of the output as they are. The weight is `[out, (in, ky, kx)]` as
//! burn holds it; inside, its taps go `(ky, kx, in)` to match the patches. Each sample's
//! patches are made a tile of rows at a time, so that they stay in L2 while `gemm` reads them.
//! Where the CPU has AMX, the forward pass of the layers that suit the tiles runs there.

use crate::amx;
use crate::conv::patches;
use crate::matmul::{View, matmul, matmul_into};
use crate::memory::{filled, par_written};
use crate::moments::Moments;
use crate::shape::ConvShape;
use rayon::prelude::*;
use std::cell::{Cell, RefCell};

/// `[rows, cols]` row-major into `[cols, rows]`, through 8x8 tiles held in registers.
fn transpose(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) {
    const B: usize = 8;
    let (whole_rows, whole_cols) = (rows / B * B, cols / B * B);
    for r0 in (0..whole_rows).step_by(B) {
        for c0 in (0..whole_cols).step_by(B) {
            let mut tile = [[0.0f32; B]; B];
            for (i, t) in tile.iter_mut().enumerate() {
                t.copy_from_slice(&src[(r0 + i) * cols + c0..][..B]);
            }
            for j in 0..B {
                let d = &mut dst[(c0 + j) * rows + r0..][..B];
                for (i, v) in d.iter_mut().enumerate() {
                    *v = tile[i][j];
                }
            }
        }
        for r in r0..r0 + B {
            for c in whole_cols..cols {
                dst[c * rows + r] = src[r * cols + c];
            }
        }
    }
    for r in whole_rows..rows {
        for c in 0..cols {
            dst[c * rows + r] = src[r * cols + c];
        }
    }
}

/// The weight `[out, (in, ky, kx)]` as `[out, (ky, kx, in)]`.
fn taps_last(weight: &[f32], s: &ConvShape) -> Vec<f32> {
    regroup_taps(weight, s, (s.channels_in, s.kernel * s.kernel))
}

/// The inverse of [`taps_last`].
fn taps_first(weight: &[f32], s: &ConvShape) -> Vec<f32> {
    regroup_taps(weight, s, (s.kernel * s.kernel, s.channels_in))
}

/// Each output's `[a, b]` block of weights as `[b, a]`.
fn regroup_taps(weight: &[f32], s: &ConvShape, (a, b): (usize, usize)) -> Vec<f32> {
    let mut out = vec![0.0; weight.len()];
    for (src, dst) in weight
        .chunks_exact(s.column_rows())
        .zip(out.chunks_exact_mut(s.column_rows()))
    {
        transpose(src, a, b, dst);
    }
    out
}

thread_local! {
    /// A thread's patch buffer, kept between calls so that a tile neither allocates nor faults
    /// in fresh pages.
    static PATCHES: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's buffer for one tile's patches (or the gradients of a tile's
/// patches) of shape `s`.
fn with_patches<R>(s: &ConvShape, f: impl FnOnce(&mut [f32]) -> R) -> R {
    let (_, wo) = s.convolved();
    let len = s.tile_rows() * wo * s.column_rows();
    PATCHES.with_borrow_mut(|patches| {
        if patches.len() < len {
            patches.resize(len, 0.0);
        }
        f(&mut patches[..len])
    })
}

/// The patches of `tile`'s pixels in the channels-last sample `x`.
fn unfold(x: &[f32], s: &ConvShape, tile: Tile, patches_out: &mut [f32]) {
    patches(x, s, tile.first_row, tile.rows, patches_out);
}

/// A band of convolved rows whose patches fit in L2 beside the weights; `gemm` then streams
/// them from there instead of from memory.
#[derive(Debug, Clone, Copy)]
struct Tile {
    first_row: usize,
    rows: usize,
    /// First pixel and pixel count in the convolved plane.
    first: usize,
    pixels: usize,
}

fn tiles(s: &ConvShape) -> impl Iterator<Item = Tile> {
    let (ho, wo) = s.convolved();
    let step = s.tile_rows();
    (0..ho).step_by(step).map(move |first_row| {
        let rows = step.min(ho - first_row);
        Tile {
            first_row,
            rows,
            first: first_row * wo,
            pixels: rows * wo,
        }
    })
}

/// The output gradient's rows for `tile`: the `[pixels, out]` block of one sample's
/// `[plane, out]` map.
fn tile_gradient<'a>(dz: &'a [f32], s: &ConvShape, tile: Tile) -> View<'a> {
    let c_out = s.channels_out;
    View::rows(
        &dz[tile.first * c_out..(tile.first + tile.pixels) * c_out],
        tile.pixels,
        c_out,
    )
}

/// The convolution without its epilogue: `z[n] = W · im2col(x[n])`, single-threaded products
/// per tile, each straight into its rows of the output, samples across threads. Also returns
/// the output's per-channel moments over the batch, read off each tile while it is in cache
/// and merged in sample order (so they do not depend on how the threads split the batch).
pub fn conv_forward(x: &[f32], batch: usize, weight: &[f32], s: &ConvShape) -> (Vec<f32>, Moments) {
    let (plane, k2, c_out) = (s.convolved_plane(), s.column_rows(), s.channels_out);
    // `[(ky, kx, in), out]`: in this layout gemm reads the weight as it is instead of packing
    // it again for every tile.
    let mut weight_kc = vec![0.0; weight.len()];
    transpose(&taps_last(weight, s), c_out, k2, &mut weight_kc);
    if on_tiles(s) {
        let tiles = amx::pack_weights(&weight_kc, s.kernel, s.channels_in, c_out);
        return amx::conv(x, batch, &tiles, s);
    }
    let (z, per_sample) = par_written(batch * c_out * plane, c_out * plane, |n, mut sink| {
        let xn = &x[n * s.input_len()..][..s.input_len()];
        let mut moments = Moments::empty(c_out);
        with_patches(s, |patches| {
            for tile in tiles(s) {
                unfold(xn, s, tile, patches);
                let rows = sink.write_with(tile.pixels * c_out, |out| {
                    matmul_into(
                        View::rows(patches, tile.pixels, k2),
                        View::rows(&weight_kc, k2, c_out),
                        out,
                        1,
                    )
                });
                moments.merge(&Moments::of_pixels(rows, c_out));
            }
        });
        (sink.finish(), moments)
    });
    (z, Moments::merged(c_out, &per_sample))
}

/// Whether the forward convolution runs on the matrix tiles ([`amx`]): where the CPU has them,
/// the shape suits them and `TWINPICK_AMX` does not turn them off. Their split-bf16 products
/// are within about 2^-16 of f32; the gradients stay in f32.
fn on_tiles(s: &ConvShape) -> bool {
    !s.pool
        && !VECTOR_UNITS_ONLY.get()
        && amx::available()
        && amx::fits(s.kernel, s.channels_in, s.channels_out)
}

thread_local! {
    static VECTOR_UNITS_ONLY: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` with the training convolutions it calls on this thread kept off the tiles. Their
/// rounding is enough to tip near-ties in max pooling, which route whole gradients elsewhere:
/// comparisons with f32 references need the vector units.
pub fn on_vector_units<R>(f: impl FnOnce() -> R) -> R {
    let before = VECTOR_UNITS_ONLY.replace(true);
    let result = f();
    VECTOR_UNITS_ONLY.set(before);
    result
}

/// How many contiguous groups of samples a batch splits into, one per thread.
fn sample_groups(batch: usize) -> usize {
    rayon::current_num_threads().clamp(1, batch.max(1))
}

/// `dW = Σ_n dz[n] · im2col(x[n])ᵀ`, each thread summing its own group of samples.
pub fn conv_weight_grad(x: &[f32], dz: &[f32], batch: usize, s: &ConvShape) -> Vec<f32> {
    let (k2, c_out) = (s.column_rows(), s.channels_out);
    let n_out = c_out * s.convolved_plane();
    if batch == 0 {
        return vec![0.0; c_out * k2];
    }
    let per_group = batch.div_ceil(sample_groups(batch));
    let partials: Vec<Vec<f32>> = (0..batch.div_ceil(per_group))
        .into_par_iter()
        .map(|g| {
            let mut dw = vec![0.0; c_out * k2];
            let mut accumulate = false;
            with_patches(s, |patches| {
                for n in g * per_group..((g + 1) * per_group).min(batch) {
                    let xn = &x[n * s.input_len()..(n + 1) * s.input_len()];
                    let dzn = &dz[n * n_out..(n + 1) * n_out];
                    for tile in tiles(s) {
                        unfold(xn, s, tile, patches);
                        matmul(
                            tile_gradient(dzn, s, tile).t(),
                            View::rows(patches, tile.pixels, k2),
                            &mut dw,
                            accumulate,
                            1,
                        );
                        accumulate = true;
                    }
                }
            });
            dw
        })
        .collect();
    let mut total = vec![0.0; c_out * k2];
    for part in partials {
        for (t, p) in total.iter_mut().zip(part) {
            *t += p;
        }
    }
    taps_first(&total, s)
}

/// `dx[n] = col2im(Wᵀ · dz[n])`, channels-last: each patch's gradient is added back onto the
/// input pixels it was copied from.
pub fn conv_input_grad(weight: &[f32], dz: &[f32], batch: usize, s: &ConvShape) -> Vec<f32> {
    let (_, wo) = s.convolved();
    let (k2, c_out) = (s.column_rows(), s.channels_out);
    let (k, c_in, w) = (s.kernel, s.channels_in, s.width);
    let weight = taps_last(weight, s);
    let n_out = c_out * s.convolved_plane();
    let (dx, _) = par_written(batch * s.input_len(), s.input_len(), |n, mut sink| {
        let dzn = &dz[n * n_out..][..n_out];
        let len = sink.remaining();
        let dxn = sink.write_with(len, |part| filled(part, 0.0));
        let run = k * c_in;
        with_patches(s, |grads_buffer| {
            for tile in tiles(s) {
                matmul(
                    tile_gradient(dzn, s, tile),
                    View::rows(&weight, c_out, k2),
                    grads_buffer,
                    false,
                    1,
                );
                let mut grads = grads_buffer.chunks_exact(run);
                for oy in tile.first_row..tile.first_row + tile.rows {
                    for ox in 0..wo {
                        for ky in 0..k {
                            let start = ((oy + ky) * w + ox) * c_in;
                            if let Some(g) = grads.next() {
                                let dst = &mut dxn[start..start + run];
                                for (d, v) in dst.iter_mut().zip(g) {
                                    *d += v;
                                }
                            }
                        }
                    }
                }
            }
        });
        (sink.finish(), ())
    });
    dx
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conv::direct_convolution;

    /// `[batch, channels, plane]` as `[batch, plane, channels]`.
    fn channels_last(x: &[f32], batch: usize, channels: usize) -> Vec<f32> {
        let per_sample = x.len() / batch;
        let mut out = vec![0.0; x.len()];
        for (src, dst) in x
            .chunks_exact(per_sample)
            .zip(out.chunks_exact_mut(per_sample))
        {
            transpose(src, channels, per_sample / channels, dst);
        }
        out
    }

    /// The definition, sample by sample, from a channel-major `x`; channels-last out, as the
    /// kernels write it.
    fn direct(x: &[f32], w: &[f32], batch: usize, s: &ConvShape) -> Vec<f32> {
        let z: Vec<f32> = (0..batch)
            .flat_map(|n| direct_convolution(&x[n * s.input_len()..(n + 1) * s.input_len()], w, s))
            .collect();
        channels_last(&z, batch, s.channels_out)
    }

    fn dot(a: &[f32], b: &[f32]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum()
    }

    /// The forward against the definition; both gradients through the adjoint identities
    /// `<dz, conv(x, V)> = <dW, V>` and `<dz, conv(U, W)> = <dx, U>`, which hold exactly for a
    /// map linear in each argument, in random directions `U` and `V` (a wrong entry anywhere
    /// breaks them). The second shape's patches span several tiles; the third's forward runs
    /// on the matrix tiles where the CPU has them.
    #[test]
    fn forward_matches_the_definition_and_gradients_are_its_adjoints() {
        let mut rng = twinpick_rng::SplitMix64::new(4);
        let mut random =
            |n: usize| -> Vec<f32> { (0..n).map(|_| rng.between(-1.0, 1.0) as f32).collect() };
        for (channels_in, channels_out, height, width, kernel) in [
            (3, 5, 9, 8, 3),
            (16, 2, 40, 38, 5),
            (32, 64, 14, 13, 5),
            (3, 32, 12, 11, 5),
            (1, 32, 13, 10, 5),
        ] {
            let s = ConvShape {
                channels_in,
                channels_out,
                height,
                width,
                kernel,
                pool: false,
            };
            let batch = 3;
            let x = random(batch * s.input_len());
            let w = random(s.channels_out * s.column_rows());
            let dz = random(batch * s.channels_out * s.convolved_plane());
            let x_last = channels_last(&x, batch, channels_in);
            let (z, moments) = conv_forward(&x_last, batch, &w, &s);
            let expected = direct(&x, &w, batch, &s);
            for (a, b) in z.iter().zip(&expected) {
                assert!((a - b).abs() < 1e-3, "{a} vs {b}");
            }
            let pixels = (batch * s.convolved_plane()) as f64;
            for c in 0..channels_out {
                let of_c = || {
                    expected
                        .iter()
                        .skip(c)
                        .step_by(channels_out)
                        .map(|&v| f64::from(v))
                };
                let mean = of_c().sum::<f64>() / pixels;
                let variance = of_c().map(|v| (v - mean).powi(2)).sum::<f64>() / pixels;
                assert!(
                    (moments.mean()[c] - mean).abs() < 1e-4,
                    "mean of channel {c}"
                );
                assert!(
                    (moments.variance()[c] - variance).abs() < 1e-4 * variance.max(1.0),
                    "variance of channel {c}"
                );
            }
            let dw = conv_weight_grad(&x_last, &dz, batch, &s);
            let dx = conv_input_grad(&w, &dz, batch, &s);
            for _ in 0..3 {
                let v = random(w.len());
                let expected = dot(&dz, &direct(&x, &v, batch, &s));
                assert!(
                    (dot(&dw, &v) - expected).abs() < 1e-3 * expected.abs().max(1.0),
                    "dW"
                );
                let u = random(x.len());
                let expected = dot(&dz, &direct(&u, &w, batch, &s));
                let u_last = channels_last(&u, batch, channels_in);
                assert!(
                    (dot(&dx, &u_last) - expected).abs() < 1e-3 * expected.abs().max(1.0),
                    "dx"
                );
            }
        }
    }
}
