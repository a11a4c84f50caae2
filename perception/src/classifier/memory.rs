//! The allocator policy the classifier's kernels want. Every operation returns fresh buffers
//! (the largest, the first layer's map at batch 64, is 30 MB), and glibc gives buffers above
//! its threshold back to the kernel on free and maps new zero pages for the next one: the page
//! faults cost about 7 % of a training step here (`perf record` on the `train_step_times`
//! example). Raising the threshold to its maximum and no longer trimming the heap lets freed
//! buffers be reused.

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
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_the_settings() {
        assert!(super::reuse_freed_buffers());
    }
}
