//! The first convolutions (3 or 1 input channels, 32 filters, pooled) as a direct kernel on
//! AVX-512, with no patches. A matrix product over patches of 75 or 25 values runs these
//! skinny layers at a fraction of the cores' speed. Here each task takes two convolved rows
//! (one pooled row), and each block of four pixels of them, with both rows, keeps its
//! 8 x 32 sums in sixteen vector registers: one multiply-add of a broadcast input value by a
//! tap's 32 weights per pixel and tap. Shift, ReLU and 2x2 pooling follow in registers.
//! Weights are `[(ky, kx, in), 32]`, as [`crate::conv`] takes them.

use crate::shape::ConvShape;
use rayon::prelude::*;

/// Output channels: two 16-lane vectors.
const CHANNELS: usize = 32;
/// Pooled rows per rayon task.
const ROWS_PER_TASK: usize = 2;

/// Whether this kernel runs the layer here: AVX-512, a first layer's few input channels, 32
/// filters, pooled.
pub fn fits(s: &ConvShape) -> bool {
    crate::dense::available() && s.channels_in <= 4 && s.channels_out == CHANNELS && s.pool
}

/// The fused layer (convolution, shift, ReLU, 2x2 pooling) over a channels-last batch;
/// `[batch, ho / 2, wo / 2, 32]` out.
pub fn conv_shift_relu(
    x: &[f32],
    batch: usize,
    weight: &[f32],
    shift: &[f32],
    s: &ConvShape,
) -> Vec<f32> {
    let (ph, pw) = s.output();
    let taps = s.kernel * s.kernel * s.channels_in;
    assert!(
        fits(s)
            && x.len() >= batch * s.input_len()
            && weight.len() == taps * CHANNELS
            && shift.len() == CHANNELS,
        "direct convolution operands do not match their shapes"
    );
    let row_len = pw * CHANNELS;
    let mut out = vec![0.0; batch * ph * row_len];
    out.par_chunks_mut((ROWS_PER_TASK * row_len).max(1))
        .enumerate()
        .for_each(|(t, rows)| {
            for (i, row) in rows.chunks_exact_mut(row_len.max(1)).enumerate() {
                let pooled_row = t * ROWS_PER_TASK + i;
                let (n, py) = (pooled_row / ph, pooled_row % ph);
                let sample = &x[n * s.input_len()..(n + 1) * s.input_len()];
                pooled_row_of(sample, weight, shift, s, py, row);
            }
        });
    out
}

/// Pooled row `py` of one sample: blocks of two pooled pixels, then one if the row is odd.
fn pooled_row_of(
    x: &[f32],
    weight: &[f32],
    shift: &[f32],
    s: &ConvShape,
    py: usize,
    out: &mut [f32],
) {
    let pairs = out.len() / (2 * CHANNELS);
    for b in 0..pairs {
        block::<4>(x, weight, shift, s, py, 2 * b, &mut out[2 * b * CHANNELS..]);
    }
    if !out.len().is_multiple_of(2 * CHANNELS) {
        let px = 2 * pairs;
        block::<2>(x, weight, shift, s, py, px, &mut out[px * CHANNELS..]);
    }
}

/// `P / 2` pooled pixels from pooled pixel `px`: `P` convolved pixels of both rows.
#[allow(unsafe_code)]
fn block<const P: usize>(
    x: &[f32],
    weight: &[f32],
    shift: &[f32],
    s: &ConvShape,
    py: usize,
    px: usize,
    out: &mut [f32],
) {
    let (k, c, w) = (s.kernel, s.channels_in, s.width);
    // The block's last input value: bottom row, last pixel, last tap.
    let last = ((2 * py + 1 + k - 1) * w + 2 * px + P - 1 + k - 1) * c + c - 1;
    assert!(
        last < x.len()
            && weight.len() >= k * k * c * CHANNELS
            && shift.len() >= CHANNELS
            && out.len() >= P / 2 * CHANNELS
    );
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `fits` (asserted by the caller) found AVX-512; the bounds are asserted above.
    unsafe {
        block_avx512::<P>(x, weight, shift, s, py, px, out)
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("fits() is false off x86_64")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(unsafe_code)]
unsafe fn block_avx512<const P: usize>(
    x: &[f32],
    weight: &[f32],
    shift: &[f32],
    s: &ConvShape,
    py: usize,
    px: usize,
    out: &mut [f32],
) {
    use std::arch::x86_64::*;
    let (k, c, w) = (s.kernel, s.channels_in, s.width);
    let mut acc = [[[_mm512_setzero_ps(); 2]; P]; 2];
    let (xp, wp) = (x.as_ptr(), weight.as_ptr());
    // Under one kernel row, a pixel's taps `(kx, in)` are `k * in` consecutive input values,
    // in the order the weights hold them.
    let run = k * c;
    for ky in 0..k {
        for j in 0..run {
            let tap = (ky * run + j) * CHANNELS;
            // SAFETY: the caller asserted the weights hold every tap's 32 values.
            let (w0, w1) = unsafe {
                (
                    _mm512_loadu_ps(wp.add(tap)),
                    _mm512_loadu_ps(wp.add(tap + 16)),
                )
            };
            for (r, row) in acc.iter_mut().enumerate() {
                let first = ((2 * py + r + ky) * w + 2 * px) * c + j;
                for (p, a) in row.iter_mut().enumerate() {
                    // SAFETY: the caller asserted that the block's last input value, the
                    // furthest of these, lies inside `x`.
                    let v = _mm512_set1_ps(unsafe { *xp.add(first + p * c) });
                    a[0] = _mm512_fmadd_ps(v, w0, a[0]);
                    a[1] = _mm512_fmadd_ps(v, w1, a[1]);
                }
            }
        }
    }
    // SAFETY: the caller asserted `shift` holds 32 values.
    let shift = unsafe {
        [
            _mm512_loadu_ps(shift.as_ptr()),
            _mm512_loadu_ps(shift.as_ptr().add(16)),
        ]
    };
    let zero = _mm512_setzero_ps();
    for (j, o) in out.chunks_exact_mut(CHANNELS).take(P / 2).enumerate() {
        for half in 0..2 {
            let m = _mm512_max_ps(
                _mm512_max_ps(acc[0][2 * j][half], acc[0][2 * j + 1][half]),
                _mm512_max_ps(acc[1][2 * j][half], acc[1][2 * j + 1][half]),
            );
            // Max before shift and ReLU: both are monotonic, so the order does not matter.
            let v = _mm512_max_ps(_mm512_add_ps(m, shift[half]), zero);
            // SAFETY: `o` is 32 f32.
            unsafe { _mm512_storeu_ps(o.as_mut_ptr().add(16 * half), v) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conv::direct_convolution;

    #[test]
    fn matches_the_definition_on_the_first_layers_and_odd_maps() {
        if !crate::dense::available() {
            eprintln!("skipped: this CPU has no AVX-512");
            return;
        }
        let mut rng = twinpick_rng::SplitMix64::new(8);
        // The classifier's two first layers, then a map whose pooled rows are odd (a block of
        // one pooled pixel ends each) and whose last convolved row and column pooling drops.
        for (channels_in, height, width) in [(3, 64, 64), (1, 64, 64), (2, 12, 11)] {
            let s = ConvShape {
                channels_in,
                channels_out: CHANNELS,
                height,
                width,
                kernel: 5,
                pool: true,
            };
            assert!(fits(&s));
            let batch = 2;
            let taps = s.column_rows();
            let x: Vec<f32> = (0..batch * s.input_len())
                .map(|_| rng.between(-1.0, 1.0) as f32)
                .collect();
            // `[out, (in, ky, kx)]` for the definition, `[(ky, kx, in), out]` for the kernel.
            let w: Vec<f32> = (0..CHANNELS * taps)
                .map(|_| rng.between(-0.3, 0.3) as f32)
                .collect();
            let mut w_last = vec![0.0; w.len()];
            for o in 0..CHANNELS {
                for ch in 0..channels_in {
                    for t in 0..25 {
                        w_last[(t * channels_in + ch) * CHANNELS + o] = w[o * taps + ch * 25 + t];
                    }
                }
            }
            let shift: Vec<f32> = (0..CHANNELS).map(|o| 0.03 * o as f32 - 0.4).collect();
            let got = conv_shift_relu(&x, batch, &w_last, &shift, &s);
            let (ho, wo) = s.convolved();
            let (ph, pw) = s.output();
            for n in 0..batch {
                // The definition takes channel-major input.
                let sample = &x[n * s.input_len()..(n + 1) * s.input_len()];
                let mut planar = vec![0.0; sample.len()];
                for (p, pixel) in sample.chunks_exact(channels_in).enumerate() {
                    for (ch, &v) in pixel.iter().enumerate() {
                        planar[ch * height * width + p] = v;
                    }
                }
                let conv = direct_convolution(&planar, &w, &s);
                for o in 0..CHANNELS {
                    for y in 0..ph {
                        for xx in 0..pw {
                            let at = |dy: usize, dx: usize| {
                                conv[(o * ho + 2 * y + dy) * wo + 2 * xx + dx]
                            };
                            let m = at(0, 0).max(at(0, 1)).max(at(1, 0)).max(at(1, 1));
                            let expected = (m + shift[o]).max(0.0);
                            let g = got[((n * ph + y) * pw + xx) * CHANNELS + o];
                            assert!(
                                (g - expected).abs() < 1e-4,
                                "{s:?} ({y}, {xx}, {o}): {g} vs {expected}"
                            );
                        }
                    }
                }
            }
        }
    }
}
