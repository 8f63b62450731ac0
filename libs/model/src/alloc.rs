//! An opt-in allocator setting for processes that run the model in a loop.
//!
//! Each layer allocates tensors of a few hundred kB. With glibc's default thresholds such blocks
//! are mapped fresh and returned to the system on free, so every inference pays page faults for
//! them (measured here: about twice the time of an inference on warm memory). Keeping freed
//! memory in the process avoids that; a binary calls [`keep_freed_memory`] once at start-up (or
//! sets `GLIBC_TUNABLES=glibc.malloc.mmap_threshold=…:glibc.malloc.trim_threshold=…`, or uses a
//! global allocator that keeps its pages).

/// Size up to which allocations come from the heap and freed memory stays in the process.
pub const KEEP_BYTES: i32 = 256 << 20;

/// Raises glibc's mmap and trim thresholds to [`KEEP_BYTES`]; returns whether both took effect
/// (always `false` off glibc, where it does nothing).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes allocator parameters; any value is accepted or refused.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, KEEP_BYTES) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, KEEP_BYTES) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}
