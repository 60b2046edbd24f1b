//! Process-wide allocator settings.

/// Blocks from this size up get their own mapping from glibc's malloc, returned to the system
/// when freed.
const MMAP_THRESHOLD: i32 = 64 * 1024;

/// Makes glibc's malloc give every large block (64 KiB and up: the per-grain and per-pair arrays
/// from about 3000 grains) its own mapping and return it to the system when it is freed. By
/// default the threshold grows to the largest block freed so far, so later arrays come from the
/// heap, whose freed middle is kept: the resident size then stays at the largest transient
/// (e.g. the neighbor-list build or the survey of a packing) for the rest of the run. Does
/// nothing outside Linux with glibc. Call it first thing in `main`, before any thread starts.
pub fn return_freed_blocks() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn mallopt(param: i32, value: i32) -> i32;
        }
        /// glibc's `M_MMAP_THRESHOLD` (malloc.h); setting it also fixes the trim threshold.
        const M_MMAP_THRESHOLD: i32 = -3;
        // SAFETY: mallopt only sets a malloc tunable, and it is called before other threads exist.
        unsafe {
            mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        }
    }
}
