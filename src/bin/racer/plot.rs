//! `racer plot`: the validations in the `--log` files of `racer train --keep-best` runs,
//! charted against wall time as a PNG.

use std::path::Path;

use clap::ArgMatches;

use crate::args::{distinct, output, read_input, required, text, MAX_LOG_BYTES};
use crate::error::{usage, CliError};
use ensemble_racer::report::runs::{read_validations, validation_charts};

/// `racer plot`.
pub fn run(m: &ArgMatches) -> Result<(), CliError> {
    let logs: String = required(m, "logs")?;
    let out = output(m, "out")?.ok_or_else(|| usage("--out is required"))?;
    let paths: Vec<&str> = logs.split(',').filter(|p| !p.is_empty()).collect();
    for path in &paths {
        distinct("out", &out, "logs", path)?;
    }
    let names: Vec<String> = match text(m, "names") {
        Some(n) => n.split(',').map(str::to_string).collect(),
        None => paths.iter().map(|p| p.to_string()).collect(),
    };
    if names.len() != paths.len() {
        return Err(usage(format!(
            "--names gives {} names for {} logs",
            names.len(),
            paths.len()
        )));
    }
    let mut runs = Vec::new();
    for (path, name) in paths.iter().zip(names) {
        let text = read_input(path, "--logs", MAX_LOG_BYTES)?;
        let samples = read_validations(&text).map_err(|e| usage(format!("{path}: {e}")))?;
        if samples.is_empty() {
            return Err(usage(format!(
                "{path}: no validation lines (train with --keep-best and --log)"
            )));
        }
        runs.push((name, samples));
    }
    // --out was checked before the logs were read: a failure now is the run's.
    validation_charts(&runs)
        .save_png(Path::new(&out))
        .map_err(CliError::Failed)?;
    eprintln!("wrote {out}");
    Ok(())
}
