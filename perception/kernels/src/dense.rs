//! Each stream's FC at the batches the cell runs (one frame's objects): there the layer is a
//! stream through its 10,368 x 512 weights, so its time is what it reads. The weights are laid
//! out once, when folding, as one contiguous stream per 32 outputs (`[outputs / 32][inputs]
//! [32]`), blocks spread over the threads, each read front to back once per eight rows of the
//! batch, whose sums stay in sixteen vector registers, asking for its weights 8 KiB ahead.
//!
//! When every weight is an f16 value already (a model stored in half precision, as the shipped
//! one is), the weights stay in f16: the same products and f32 sums as from f32, from half the
//! bytes (10.6 MB against 21 MB).

use half::f16;
use rayon::prelude::*;

/// Outputs per block: two 16-lane vectors.
const BLOCK: usize = 32;
/// How far ahead of its reads a block's loop asks for weights. With the hardware's prefetching
/// alone, the two streams' FCs read at about half the speed they reach on weights already in
/// cache; 8 KiB ahead they came near it.
const PREFETCH_BYTES: usize = 8 * 1024;
/// Batch rows one pass over a block serves.
const ROWS: usize = 8;

/// Whether this CPU runs the kernel (AVX-512, whose conversion reads f16 directly).
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether a layer with this many outputs runs here.
pub fn fits(outputs: usize) -> bool {
    available() && outputs.is_multiple_of(BLOCK)
}

/// Whether f16 holds every weight exactly.
pub fn exact_in_f16(weight: &[f32]) -> bool {
    weight.iter().all(|&w| f16::from_f32(w).to_f32() == w)
}

/// A weight type the kernel reads: f32, or f16 widened as it is loaded.
pub trait Weight: Copy + Send + Sync {
    fn from_f32(v: f32) -> Self;

    /// The 32 weights at `at` as two 16-lane vectors.
    ///
    /// # Safety
    /// AVX-512 must be available and 32 values readable from `at`.
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    unsafe fn load(at: *const Self) -> [std::arch::x86_64::__m512; 2];
}

impl Weight for f32 {
    fn from_f32(v: f32) -> Self {
        v
    }

    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    #[inline(always)]
    unsafe fn load(at: *const Self) -> [std::arch::x86_64::__m512; 2] {
        use std::arch::x86_64::_mm512_loadu_ps;
        // SAFETY: the caller's contract.
        unsafe { [_mm512_loadu_ps(at), _mm512_loadu_ps(at.add(16))] }
    }
}

impl Weight for f16 {
    fn from_f32(v: f32) -> Self {
        f16::from_f32(v)
    }

    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    #[inline(always)]
    unsafe fn load(at: *const Self) -> [std::arch::x86_64::__m512; 2] {
        use std::arch::x86_64::{__m256i, _mm256_loadu_si256, _mm512_cvtph_ps};
        let halves = at.cast::<__m256i>();
        // SAFETY: the caller's contract; f16 is a u16 in memory.
        unsafe {
            [
                _mm512_cvtph_ps(_mm256_loadu_si256(halves)),
                _mm512_cvtph_ps(_mm256_loadu_si256(halves.add(1))),
            ]
        }
    }
}

/// `[inputs, outputs]` weights as blocks of 32 outputs, each block `[inputs][32]`.
pub fn pack<W: Weight>(weight: &[f32], outputs: usize) -> Vec<W> {
    let inputs = weight.len() / outputs.max(1);
    let mut packed = vec![W::from_f32(0.0); weight.len()];
    for (b, block) in packed.chunks_exact_mut(inputs * BLOCK).enumerate() {
        for (i, row) in block.chunks_exact_mut(BLOCK).enumerate() {
            let from = &weight[i * outputs + b * BLOCK..][..BLOCK];
            for (d, &w) in row.iter_mut().zip(from) {
                *d = W::from_f32(w);
            }
        }
    }
    packed
}

/// `relu(x · W + b)` for `x` `[batch, inputs]` and `W` from [`pack`]; blocks are rayon's tasks.
pub fn dense_relu<W: Weight>(x: &[f32], batch: usize, packed: &[W], bias: &[f32]) -> Vec<f32> {
    let outputs = bias.len();
    let inputs = packed.len() / outputs.max(1);
    assert!(
        available()
            && outputs.is_multiple_of(BLOCK)
            && packed.len() == inputs * outputs
            && x.len() >= batch * inputs,
        "dense operands do not match their shapes"
    );
    let blocks = outputs / BLOCK;
    // Each block's sums, `[block][batch][32]`, then laid out as rows.
    let mut sums = vec![0.0f32; blocks * batch * BLOCK];
    sums.par_chunks_mut(batch * BLOCK)
        .zip(packed.par_chunks(inputs * BLOCK))
        .for_each(|(s, w)| {
            for (rows, (xs, ss)) in x[..batch * inputs]
                .chunks(ROWS * inputs)
                .zip(s.chunks_mut(ROWS * BLOCK))
                .map(|(xs, ss)| (xs.len() / inputs, (xs, ss)))
            {
                block_sums(xs, rows, inputs, w, ss);
            }
        });
    let mut out = vec![0.0; batch * outputs];
    for (b, s) in sums.chunks_exact(batch * BLOCK).enumerate() {
        for (r, sr) in s.chunks_exact(BLOCK).enumerate() {
            let dst = &mut out[r * outputs + b * BLOCK..][..BLOCK];
            for ((d, &v), &bias) in dst.iter_mut().zip(sr).zip(&bias[b * BLOCK..]) {
                *d = (v + bias).max(0.0);
            }
        }
    }
    out
}

/// One block's sums for `rows` (at most [`ROWS`]) rows of `x`.
fn block_sums<W: Weight>(x: &[f32], rows: usize, inputs: usize, w: &[W], out: &mut [f32]) {
    match rows {
        1 => sums_of::<1, W>(x, inputs, w, out),
        2 => sums_of::<2, W>(x, inputs, w, out),
        3 => sums_of::<3, W>(x, inputs, w, out),
        4 => sums_of::<4, W>(x, inputs, w, out),
        5 => sums_of::<5, W>(x, inputs, w, out),
        6 => sums_of::<6, W>(x, inputs, w, out),
        7 => sums_of::<7, W>(x, inputs, w, out),
        _ => sums_of::<ROWS, W>(x, inputs, w, out),
    }
}

#[allow(unsafe_code)]
fn sums_of<const R: usize, W: Weight>(x: &[f32], inputs: usize, w: &[W], out: &mut [f32]) {
    assert!(x.len() >= R * inputs && w.len() >= inputs * BLOCK && out.len() >= R * BLOCK);
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `dense_relu` only runs where `available` found AVX-512; the lengths are asserted.
    unsafe {
        sums_avx512::<R, W>(x, inputs, w, out)
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("available() is false off x86_64")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(unsafe_code)]
unsafe fn sums_avx512<const R: usize, W: Weight>(
    x: &[f32],
    inputs: usize,
    w: &[W],
    out: &mut [f32],
) {
    use std::arch::x86_64::*;
    let mut acc = [[_mm512_setzero_ps(); 2]; R];
    for i in 0..inputs {
        // SAFETY: input `i`'s 32 weights lie inside `w` (its length is asserted by the caller).
        let [w0, w1] = unsafe { W::load(w.as_ptr().add(i * BLOCK)) };
        let ahead = w
            .as_ptr()
            .cast::<i8>()
            .wrapping_add((i * BLOCK) * std::mem::size_of::<W>() + PREFETCH_BYTES);
        for line in (0..BLOCK * std::mem::size_of::<W>()).step_by(64) {
            // A prefetch faults on no address, so one past the end is harmless.
            _mm_prefetch::<_MM_HINT_T0>(ahead.wrapping_add(line));
        }
        for (r, a) in acc.iter_mut().enumerate() {
            let xb = _mm512_set1_ps(x[r * inputs + i]);
            a[0] = _mm512_fmadd_ps(xb, w0, a[0]);
            a[1] = _mm512_fmadd_ps(xb, w1, a[1]);
        }
    }
    for (a, o) in acc.iter().zip(out.chunks_exact_mut(BLOCK)) {
        // SAFETY: `o` is 32 f32, two 512-bit stores.
        unsafe {
            _mm512_storeu_ps(o.as_mut_ptr(), a[0]);
            _mm512_storeu_ps(o.as_mut_ptr().add(16), a[1]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conv;

    #[test]
    fn the_blocked_layer_is_the_product_from_f32_or_f16_at_every_batch_size() {
        if !available() {
            eprintln!("skipped: this CPU has no AVX-512");
            return;
        }
        let mut rng = twinpick_rng::SplitMix64::new(3);
        let (inputs, outputs) = (200, 64);
        // Weights that f16 holds exactly, as a model stored in half precision has.
        let w: Vec<f32> = (0..inputs * outputs)
            .map(|_| f16::from_f32(rng.between(-0.3, 0.3) as f32).to_f32())
            .collect();
        assert!(fits(outputs) && exact_in_f16(&w));
        let bias: Vec<f32> = (0..outputs).map(|o| 0.02 * o as f32 - 0.5).collect();
        let (halves, singles) = (pack::<f16>(&w, outputs), pack::<f32>(&w, outputs));
        for batch in [1, 3, 8, 11] {
            let x: Vec<f32> = (0..batch * inputs)
                .map(|_| rng.between(-1.0, 1.0) as f32)
                .collect();
            let expected = conv::dense_relu(&x, batch, &w, &bias);
            for got in [
                dense_relu(&x, batch, &halves, &bias),
                dense_relu(&x, batch, &singles, &bias),
            ] {
                for (g, e) in got.iter().zip(&expected) {
                    assert!((g - e).abs() < 1e-4, "batch {batch}: {g} vs {e}");
                }
            }
        }
    }

    #[test]
    fn only_weights_that_f16_holds_count_as_exact() {
        assert!(exact_in_f16(&[0.5, -0.25, 1024.0, 0.0]));
        assert!(!exact_in_f16(&[0.5, 0.1]), "0.1 is no f16 value");
    }
}
