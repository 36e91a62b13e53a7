//! `racer bench env|learn|kernels`: the library's benchmarks, printed as a table or one JSON
//! object, timed by the wall clock or (`--clock cpu`) by this thread's CPU time.

use clap::ArgMatches;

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
        _ => ensemble_racer::bench::bench_env(seconds, now),
    };
    if m.get_flag("json") {
        out!("{result}");
    } else {
        for (k, v) in result.as_object().into_iter().flatten() {
            out!("{k:<28} {v}");
        }
    }
    Ok(())
}
