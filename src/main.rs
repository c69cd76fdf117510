//! The `wingdyn` command line; each command lives in `cli/`.
mod cli;

fn main() -> std::process::ExitCode {
    keep_freed_memory();
    cli::main()
}

/// Keep freed memory in the process's heap for the next allocation instead of
/// returning it to the kernel. The UVLM's wake, its treecode and their velocity
/// buffers grow a little every step; above glibc's dynamic mmap threshold each such
/// block is mapped afresh, freed with `munmap` (a TLB shootdown on every core) and
/// faulted in again page by page at the next step: 0.18-0.30 s of system time in a
/// 1.1 s free-wake run of `cases/aero-ar4-impulsive.toml`, 0.03-0.05 s with the
/// thresholds fixed (docs/performance-aero.md).
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // Blocks up to 32 MiB (glibc's largest threshold on 64-bit) come from the
        // heap, and up to 2 GiB of free memory at its top stays there.
        const MMAP_THRESHOLD: libc::c_int = 32 << 20;
        const TRIM_THRESHOLD: libc::c_int = i32::MAX;
        // SAFETY: mallopt only sets allocator parameters; it is called before any
        // other thread exists.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
            libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
        }
    }
}
