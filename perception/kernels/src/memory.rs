//! The allocator policy the classifier's kernels want. Every operation returns fresh buffers
//! (the largest, the first layer's map at batch 64, is 30 MB), and glibc gives buffers above
//! its threshold back to the kernel on free and maps new zero pages for the next one: the page
//! faults cost about 7 % of a training step here (`perf record` on the `train_step_times`
//! example). Raising the threshold to its maximum and no longer trimming the heap lets freed
//! buffers be reused.

use rayon::prelude::*;
use std::mem::MaybeUninit;

/// A vector of `len` values written chunk by chunk across rayon's threads without being
/// zero-filled first. glibc's `calloc` cannot skip the zeroing for reused heap memory (see
/// [`reuse_freed_buffers`]), and one thread zeroing the maps a step allocates took about 5 % of
/// it. `write(i, sink)` writes chunk `i` (`chunk` values; the last may be shorter) front to
/// back through `sink` and returns [`Sink::finish`]'s slice with a result of its own.
pub fn par_written<R, F>(len: usize, chunk: usize, write: F) -> (Vec<f32>, Vec<R>)
where
    R: Send,
    F: for<'a> Fn(usize, Sink<'a>) -> (&'a mut [f32], R) + Sync,
{
    let mut values = Vec::with_capacity(len);
    let results = values.spare_capacity_mut()[..len]
        .par_chunks_mut(chunk.max(1))
        .enumerate()
        .map(|(i, part)| {
            let (start, count) = (part.as_ptr() as usize, part.len());
            let (done, result) = write(i, Sink::new(part));
            assert!(
                done.as_ptr() as usize == start && done.len() == count,
                "chunk {i} was not written in full"
            );
            result
        })
        .collect();
    #[allow(unsafe_code)]
    // SAFETY: the chunks cover the first `len` values of the capacity, and each came back as a
    // `&mut [f32]` over exactly its own memory, which only a finished sink hands out.
    unsafe {
        values.set_len(len);
    }
    (values, results)
}

/// Uninitialised memory written front to back; it reads as values once every one is written.
#[derive(Debug)]
pub struct Sink<'a> {
    part: &'a mut [MaybeUninit<f32>],
    written: usize,
}

impl<'a> Sink<'a> {
    pub fn new(part: &'a mut [MaybeUninit<f32>]) -> Self {
        Sink { part, written: 0 }
    }

    /// Values still to write.
    pub fn remaining(&self) -> usize {
        self.part.len() - self.written
    }

    /// Appends `values`; panics past the end.
    pub fn extend(&mut self, values: &[f32]) {
        let Sink { part, written } = self;
        part[*written..][..values.len()].write_copy_of_slice(values);
        *written += values.len();
    }

    /// Appends `n` values that `write` puts into the memory it is given and hands back written
    /// (as [`crate::matmul::matmul_into`] does); returns them.
    pub fn write_with(
        &mut self,
        n: usize,
        write: impl FnOnce(&mut [MaybeUninit<f32>]) -> &mut [f32],
    ) -> &mut [f32] {
        let Sink { part, written } = self;
        let region = &mut part[*written..][..n];
        let start = region.as_ptr() as usize;
        let done = write(region);
        assert!(
            done.as_ptr() as usize == start && done.len() == n,
            "write_with: {n} values were not written in place"
        );
        *written += n;
        done
    }

    /// Every value, once all are written; panics before.
    pub fn finish(self) -> &'a mut [f32] {
        assert_eq!(self.written, self.part.len(), "sink finished early");
        #[allow(unsafe_code)]
        // SAFETY: `extend` and `write_with` wrote `written` values front to back, and that is
        // all of them.
        unsafe {
            self.part.assume_init_mut()
        }
    }
}

/// `part` with every value set to `value`.
pub fn filled(part: &mut [MaybeUninit<f32>], value: f32) -> &mut [f32] {
    for v in part.iter_mut() {
        v.write(value);
    }
    #[allow(unsafe_code)]
    // SAFETY: the loop wrote every element.
    unsafe {
        part.assume_init_mut()
    }
}

/// Keeps freed buffers of up to 32 MB in the process for reuse (glibc on Linux; elsewhere
/// nothing changes). Process-wide: the binary calls it once at start, as do the benches and
/// examples that time the kernels. Returns whether the allocator took the settings.
pub fn reuse_freed_buffers() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // glibc refuses mmap thresholds above 32 MB on 64-bit targets.
        const MMAP_THRESHOLD: libc::c_int = 32 << 20;
        const TRIM_THRESHOLD: libc::c_int = 1 << 30;
        #[allow(unsafe_code)]
        // SAFETY: mallopt changes two of glibc's allocator parameters under the allocator's own
        // lock; it reads and writes no memory of ours, and any value is memory-safe (glibc
        // rejects what it does not accept, returning 0).
        let taken = unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
        };
        taken
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn par_written_returns_what_each_chunk_wrote_and_the_results_in_order() {
        let (values, firsts) = par_written(10, 4, |i, mut sink| {
            let first = i * 4;
            sink.extend(&[first as f32 + 0.5]);
            let rest = sink.remaining();
            sink.write_with(rest, |part| filled(part, first as f32));
            (sink.finish(), first)
        });
        assert_eq!(firsts, [0, 4, 8]);
        assert_eq!(values, [0.5, 0.0, 0.0, 0.0, 4.5, 4.0, 4.0, 4.0, 8.5, 8.0]);
    }

    #[test]
    #[should_panic(expected = "finished early")]
    fn a_sink_cannot_finish_before_it_is_full() {
        par_written(8, 4, |_, mut sink| {
            sink.extend(&[1.0]);
            (sink.finish(), ())
        });
    }

    #[test]
    #[should_panic(expected = "not written in full")]
    fn par_written_refuses_a_chunk_handed_back_short() {
        par_written(8, 4, |_, mut sink| {
            sink.extend(&[1.0; 4]);
            (&mut sink.finish()[1..], ())
        });
    }

    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_the_settings() {
        assert!(reuse_freed_buffers());
    }
}
