//! Throughput of the env (ignored: run with
//! `cargo test --release --test env_bench -- --ignored --nocapture`).

#[test]
#[ignore]
fn bench_sensor_steps_per_second() {
    let t0 = std::time::Instant::now();
    let now = move || t0.elapsed().as_secs_f64();
    let rate = ensemble_racer::env::bench_env_sensor(3.0, &now);
    println!("env sensor-only steps/s: {rate:.0}");
}
