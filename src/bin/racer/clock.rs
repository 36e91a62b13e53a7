//! The clocks the library's benchmarks and the progress output read: wall time, and this
//! thread's CPU time for `racer bench --clock cpu` (so that other work on a shared machine does
//! not count against a benchmark).

/// Seconds since the first call, for the library's benchmark and progress clocks.
pub fn now_s() -> f64 {
    use std::sync::OnceLock;
    use std::time::Instant;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

/// This thread's CPU time in seconds (Linux's `/proc/thread-self/schedstat`), or `None` where
/// the system does not say.
pub fn thread_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
