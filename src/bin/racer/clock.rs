//! The clock the library's benchmarks and the progress output read.

/// Seconds since the first call, for the library's benchmark and progress clocks.
pub fn now_s() -> f64 {
    use std::sync::OnceLock;
    use std::time::Instant;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}
