//! Memory set-up of latency-critical processes (`platoon solve`, vehicle agents), as
//! real-time control software does it.
//!
//! A page fault in the middle of a solve costs microseconds each; a fresh process takes
//! hundreds of them (code pages of the solver, heap pages of its matrices). At process
//! start, before any timed work: keep freed heap memory instead of returning it to the
//! system (so the heap is faulted in once), lock every mapped and future page in RAM
//! (`mlockall`, which also faults them in now), and grow the heap once to a size a step
//! solve never exceeds. Failing any of it (no privilege to lock) costs only speed.

/// Heap reserved and faulted in at start (bytes).
const HEAP_RESERVE: usize = 8 << 20;

/// Prepares the process's memory for real-time work (see the module docs).
pub fn lock_for_real_time() {
    // SAFETY: mallopt and mlockall take plain integers; the reserve is written through a
    // slice of a Vec this function owns.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
        libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE);
    }
    let mut reserve = vec![0u8; HEAP_RESERVE];
    for page in reserve.chunks_mut(4096) {
        page[0] = 1;
    }
    std::hint::black_box(&reserve);
}
