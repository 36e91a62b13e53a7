//! `racer bench env|learn|kernels|profile`: the library's benchmarks, printed as a table or one JSON
//! object, timed by the wall clock or (`--clock cpu`) by this thread's CPU time, with what they
//! ran on: the CPU's vector features and the kernel path the products took (`RACER_KERNELS`
//! forces one).

use clap::ArgMatches;
use ensemble_racer::nn::matmul::KernelPath;
use serde_json::{json, Value};

use crate::args::value;
use crate::clock::{now_s, thread_cpu_s};
use crate::error::{out, usage, CliError};

/// `racer bench`.
pub fn run(m: &ArgMatches) -> Result<(), CliError> {
    let seconds: f64 = value(m, "seconds")?.unwrap_or(3.0);
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        return Err(usage(format!(
            "--seconds must be in (0, 3600], got {seconds}"
        )));
    }
    let cpu = || thread_cpu_s().unwrap_or(f64::NAN);
    let now: &dyn Fn() -> f64 = match m.get_one::<String>("clock").map(String::as_str) {
        Some("cpu") if thread_cpu_s().is_none() => {
            return Err(usage(
                "--clock cpu needs /proc/thread-self/schedstat (Linux); use --clock wall",
            ));
        }
        Some("cpu") => &cpu,
        _ => &now_s,
    };
    let result = match m.get_one::<String>("what").map(String::as_str) {
        Some("learn") => ensemble_racer::bench::bench_learn(seconds, now)?,
        Some("kernels") => ensemble_racer::bench::bench_kernels(seconds, now)?,
        Some("profile") if !ensemble_racer::nn::profile::ENABLED => {
            return Err(usage(
                "racer bench profile needs a build with the profile feature on x86_64 (make profile, or cargo build --release --features profile)",
            ));
        }
        Some("profile") => ensemble_racer::bench::bench_profile(seconds, now)?,
        _ => ensemble_racer::bench::bench_env(seconds, now),
    };
    let machine = machine();
    if m.get_flag("json") {
        let mut result = result;
        if let Some(fields) = result.as_object_mut() {
            fields.extend(machine);
        }
        out!("{result}");
    } else {
        for (k, v) in result.as_object().into_iter().flatten() {
            out!("{k:<28} {v}");
        }
        for (k, v) in &machine {
            out!("{k:<28} {}", describe(v));
        }
    }
    Ok(())
}

/// What the numbers were measured on: `cpu` (model, logical cores, and the vector features the
/// kernels look for, as detected) and `kernels` (the path the products took).
fn machine() -> serde_json::Map<String, Value> {
    let model = cpu_model();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let mut cpu = serde_json::Map::new();
    cpu.insert("model".into(), json!(model));
    cpu.insert("logical_cores".into(), json!(cores));
    for (name, has) in cpu_features() {
        cpu.insert(name.into(), json!(has));
    }
    let mut out = serde_json::Map::new();
    out.insert("cpu".into(), Value::Object(cpu));
    out.insert("kernels".into(), json!(KernelPath::active().name()));
    out
}

/// The CPU's name as Linux's `/proc/cpuinfo` gives it (its first megabyte read at most), or
/// `None` where that says nothing.
fn cpu_model() -> Option<String> {
    use std::io::Read;
    let mut info = String::new();
    std::fs::File::open("/proc/cpuinfo")
        .ok()?
        .take(1 << 20)
        .read_to_string(&mut info)
        .ok()?;
    info.lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, name)| name.trim().to_string())
}

/// The vector features the kernels are chosen by, and FMA (which they never use), as detected.
fn cpu_features() -> [(&'static str, bool); 3] {
    #[cfg(target_arch = "x86_64")]
    return [
        ("avx2", std::is_x86_feature_detected!("avx2")),
        ("fma", std::is_x86_feature_detected!("fma")),
        ("avx512f", std::is_x86_feature_detected!("avx512f")),
    ];
    #[cfg(not(target_arch = "x86_64"))]
    [("avx2", false), ("fma", false), ("avx512f", false)]
}

/// A machine field for the table: text as it is, the CPU as "model, N logical cores, features".
fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Object(cpu) => {
            let model = cpu
                .get("model")
                .and_then(Value::as_str)
                .unwrap_or("unknown CPU");
            let cores = cpu
                .get("logical_cores")
                .and_then(Value::as_u64)
                .unwrap_or(0);
            let features: Vec<&str> = cpu
                .iter()
                .filter(|(_, has)| has.as_bool() == Some(true))
                .map(|(name, _)| name.as_str())
                .collect();
            let features = if features.is_empty() {
                "none of avx2, fma, avx512f".to_string()
            } else {
                features.join(" ")
            };
            format!("{model}, {cores} logical cores, {features}")
        }
        other => other.to_string(),
    }
}
