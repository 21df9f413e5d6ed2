//! Memory set-up of latency-critical processes (`platoon solve`, vehicle agents), as
//! real-time control software does it.
//!
//! A page fault in the middle of a solve costs microseconds each; a fresh process takes
//! hundreds of them (code pages of the solver, heap pages of its matrices). At process
//! start, before any timed work: keep freed heap memory instead of returning it to the
//! system (so the heap is faulted in once), lock every mapped and future page in RAM
//! (`mlockall`, which also faults them in now), and grow the heap once to the size the
//! process's timed work needs. Failing any of it (no privilege to lock) costs only speed.
//!
//! The reserve is sized per process, not generously: the kernel zeroes every page it
//! faults in, and zeroing megabytes right before a solve evicts from the caches what the
//! solve is about to read (its own code, which a run of short processes on the same
//! binary finds there otherwise). A one-shot `platoon solve` with an 8 MB reserve took
//! about 5 % longer than with 1 MB, and faulting the reserve in bottom up about 2 %
//! longer than top down (docs/benchmarks.md). Outgrowing the reserve is safe: with
//! `MCL_FUTURE` the heap's growth is faulted in when it happens, once.

/// Heap a one-shot step solve reserves (bytes): the largest solve of the benchmark
/// corpora peaks at about 0.4 MB of heap, JSON parsing included.
pub const SOLVE_HEAP_RESERVE: usize = 1 << 20;

/// Heap a vehicle agent reserves (bytes). An agent runs for many ticks, so what the
/// reserve evicts at its start slows its first tick only; a generous reserve keeps the
/// GP fits and logs of the later ones from growing the heap.
pub const AGENT_HEAP_RESERVE: usize = 8 << 20;

/// Prepares the process's memory for real-time work (see the module docs), faulting in
/// `heap_reserve` bytes of heap.
pub fn lock_for_real_time(heap_reserve: usize) {
    // SAFETY: mallopt and mlockall take plain integers; the reserve is written through a
    // slice of a Vec this function owns.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
        libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE);
    }
    let mut reserve = vec![0u8; heap_reserve];
    // Top down: the allocator hands out the lowest addresses first, so the pages a
    // solve is given first are the ones faulted in last, still in the caches.
    for page in reserve.chunks_mut(4096).rev() {
        page[0] = 1;
    }
    std::hint::black_box(&reserve);
}
