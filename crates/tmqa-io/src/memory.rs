//! How the process's allocator treats freed memory. By default glibc returns a freed block of
//! more than 128 KiB (a threshold it raises as it goes) to the kernel at once, so that the next
//! one of that size is faulted in again, zeroed: Lavapipe allocates and frees about 26 MB in
//! every frame (6,500 page faults a frame at 100k faces, a fifth of its CPU), and Draco's
//! decoder and the mesh readers do the same with their temporaries (a 1M-face Draco GLB loads
//! in about 9 % less CPU with freed memory kept).

/// Keeps up to 64 MiB of freed memory in the heap and serves blocks of up to 32 MiB from it
/// (glibc's `mallopt`; process-wide, set once). The `tmqa` executable calls it at its start,
/// a renderer when it opens (so that a library caller's frames get it too).
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::ffi::c_int;
        extern "C" {
            fn mallopt(param: c_int, value: c_int) -> c_int;
        }
        const M_TRIM_THRESHOLD: c_int = -1;
        const M_MMAP_THRESHOLD: c_int = -3;
        static ONCE: std::sync::Once = std::sync::Once::new();
        // SAFETY: mallopt only sets the allocator's tunables; both values are in range.
        ONCE.call_once(|| unsafe {
            mallopt(M_TRIM_THRESHOLD, 64 << 20);
            mallopt(M_MMAP_THRESHOLD, 32 << 20);
        });
    }
}
