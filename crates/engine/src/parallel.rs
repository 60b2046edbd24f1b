//! Running engine work on a rayon worker thread.
//!
//! A parallel iterator started from a thread outside any pool hands its work to the pool and
//! sleeps until it is done: a wake-up per call, and a time step makes five or more such calls. On a
//! pool's own thread the caller works too and nothing sleeps: `crossdem bench` measured the step
//! twice as fast there at N = 10^4 (1 thread: 75 against 175 ns per grain, frictionless).

/// Run `f` on a rayon pool of `rayon::current_num_threads()` threads (inline if already on one).
pub fn in_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    if rayon::current_thread_index().is_some() {
        return f();
    }
    match rayon::ThreadPoolBuilder::new()
        .num_threads(rayon::current_num_threads())
        .build()
    {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}
