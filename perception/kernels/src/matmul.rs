//! The one matrix product the project's kernels are built on: `gemm`, the crate flex itself
//! uses, over strided views, so that transposed operands cost nothing.

use crate::memory::par_written;
use std::mem::MaybeUninit;

/// A read-only matrix view: element `(r, c)` is `data[r * row_stride + c * col_stride]`.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub row_stride: usize,
    pub col_stride: usize,
}

impl<'a> View<'a> {
    /// A row-major `rows x cols` matrix.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize) -> Self {
        View {
            data,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose, as a view of the same storage.
    pub fn t(self) -> Self {
        View {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
        }
    }

    /// Whether every element the view can address lies inside `data`.
    fn in_bounds(&self) -> bool {
        self.rows == 0
            || self.cols == 0
            || (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride
                < self.data.len()
    }
}

fn parallelism(threads: usize) -> gemm::Parallelism {
    if threads > 1 {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    }
}

/// `out = a · b` (or `out += a · b` with `accumulate`), `out` row-major `a.rows x b.cols`, on
/// `threads` threads (1: the calling one).
#[allow(unsafe_code)]
pub fn matmul(a: View<'_>, b: View<'_>, out: &mut [f32], accumulate: bool, threads: usize) {
    check(a, b, out.len());
    // SAFETY: `check` passed, and `out` is an exclusive borrow of at least m x n values.
    unsafe { product(a, b, out.as_mut_ptr(), accumulate, threads) }
}

/// `a · b` into `out`'s first `a.rows x b.cols` values, row-major, on `threads` threads,
/// without reading `out` first; returns them written.
#[allow(unsafe_code)]
pub fn matmul_into<'o>(
    a: View<'_>,
    b: View<'_>,
    out: &'o mut [MaybeUninit<f32>],
    threads: usize,
) -> &'o mut [f32] {
    check(a, b, out.len());
    let out = &mut out[..a.rows * b.cols];
    if a.cols == 0 {
        // An empty sum; gemm may leave the destination alone then.
        return crate::memory::filled(out, 0.0);
    }
    // SAFETY: `check` passed, and `out` is an exclusive borrow of exactly m x n values, which
    // gemm, told not to read them, writes every one of when the sum is not empty.
    unsafe {
        product(a, b, out.as_mut_ptr().cast::<f32>(), false, threads);
        out.assume_init_mut()
    }
}

/// `a · b` as a new row-major vector, on `threads` threads, written without being zeroed first.
pub fn matmul_new(a: View<'_>, b: View<'_>, threads: usize) -> Vec<f32> {
    let len = a.rows * b.cols;
    let (values, _) = par_written(len, len, |_, mut sink| {
        sink.write_with(len, |out| matmul_into(a, b, out, threads));
        (sink.finish(), ())
    });
    values
}

/// Panics unless `a · b` is defined, both views lie inside their slices and the product fits
/// in `out_len` values.
fn check(a: View<'_>, b: View<'_>, out_len: usize) {
    assert!(
        b.rows == a.cols && a.in_bounds() && b.in_bounds() && out_len >= a.rows * b.cols,
        "matmul operands do not match their shapes"
    );
}

/// # Safety
/// [`check`] must have passed for `a`, `b` and the destination, and `out` must point to
/// `a.rows x b.cols` values, row-major, that nothing else reads or writes meanwhile (and that
/// are initialised, with `accumulate`). gemm touches nothing else, and without `accumulate`
/// does not read the destination.
#[allow(unsafe_code)]
unsafe fn product(a: View<'_>, b: View<'_>, out: *mut f32, accumulate: bool, threads: usize) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    // SAFETY: the caller's guarantees, as above.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out,
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.col_stride as isize,
            a.row_stride as isize,
            b.data.as_ptr(),
            b.col_stride as isize,
            b.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism(threads),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transposed_views_and_accumulation_match_the_definition() {
        // a is 2x3, b^T is stored as 4x3 (so b is 3x4).
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let bt: Vec<f32> = (0..12).map(|i| i as f32 - 5.0).collect();
        let mut out = vec![1.0; 8];
        matmul(
            View::rows(&a, 2, 3),
            View::rows(&bt, 4, 3).t(),
            &mut out,
            true,
            1,
        );
        for r in 0..2 {
            for c in 0..4 {
                let dot: f32 = (0..3).map(|i| a[r * 3 + i] * bt[c * 3 + i]).sum();
                assert_eq!(out[r * 4 + c], 1.0 + dot, "({r}, {c})");
            }
        }
        let mut fresh = vec![MaybeUninit::new(f32::NAN); 9];
        let written = matmul_into(
            View::rows(&a, 2, 3),
            View::rows(&bt, 4, 3).t(),
            &mut fresh,
            1,
        );
        for (w, o) in written.iter().zip(&out) {
            assert_eq!(*w + 1.0, *o);
        }
    }
}
