//! `racer bench env|learn`: the library's benchmarks, printed as a table or one JSON object.

use clap::ArgMatches;

use crate::args::value;
use crate::clock::now_s;
use crate::error::{out, usage, CliError};

/// `racer bench`.
pub fn run(m: &ArgMatches) -> Result<(), CliError> {
    let seconds: f64 = value(m, "seconds")?.unwrap_or(3.0);
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        return Err(usage(format!(
            "--seconds must be in (0, 3600], got {seconds}"
        )));
    }
    let result = match m.get_one::<String>("what").map(String::as_str) {
        Some("learn") => ensemble_racer::bench::bench_learn(seconds, &now_s)?,
        _ => ensemble_racer::bench::bench_env(seconds, &now_s),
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
