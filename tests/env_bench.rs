//! Throughput of the env. Ignored by default; run with
//! `cargo test --release --test env_bench -- --ignored --nocapture`.

/// CPU time of this process in seconds from /proc (so that other work on a shared machine does
/// not count against the env), or wall time where /proc is missing.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

#[test]
#[ignore]
fn bench_sensor_steps_per_second() {
    let t0 = std::time::Instant::now();
    let wall = move || t0.elapsed().as_secs_f64();
    if cpu_seconds().is_some() {
        let cpu = || cpu_seconds().unwrap_or(0.0);
        let rate = ensemble_racer::bench::env::sensor_steps_per_s(3.0, &cpu);
        println!("env sensor-only steps per CPU second: {rate:.0}");
    }
    let rate = ensemble_racer::bench::env::sensor_steps_per_s(3.0, &wall);
    println!("env sensor-only steps per wall second: {rate:.0}");
}
