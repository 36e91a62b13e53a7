//! Reading option values: parsed by their type's own `FromStr`, with messages that name the
//! option and quote at most an excerpt of the value; input files read with a bound on their size.

use clap::ArgMatches;

use crate::error::{usage, CliError};
use ensemble_racer::config::json::MAX_JSON_BYTES;
use ensemble_racer::text::excerpt;

/// The value of option `name`, parsed; `None` when it is absent.
pub fn value<T: std::str::FromStr>(m: &ArgMatches, name: &str) -> Result<Option<T>, CliError>
where
    T::Err: std::fmt::Display,
{
    match m.get_one::<String>(name) {
        None => Ok(None),
        Some(s) => s
            .parse()
            .map(Some)
            .map_err(|e| usage(format!("--{name} '{}': {e}", excerpt(s)))),
    }
}

/// The value of an option that must be given.
pub fn required<T: std::str::FromStr>(m: &ArgMatches, name: &str) -> Result<T, CliError>
where
    T::Err: std::fmt::Display,
{
    value(m, name)?.ok_or_else(|| usage(format!("--{name} is required")))
}

/// A count in `lo..=hi`, `default` when absent.
pub fn count(m: &ArgMatches, name: &str, default: u64, lo: u64, hi: u64) -> Result<u64, CliError> {
    let n: i128 = value(m, name)?.unwrap_or(default as i128);
    if n < lo as i128 || n > hi as i128 {
        return Err(usage(format!("--{name} must be {lo}..={hi}, got {n}")));
    }
    Ok(n as u64)
}

/// The text of option `name`, as given.
pub fn text(m: &ArgMatches, name: &str) -> Option<String> {
    m.get_one::<String>(name).cloned()
}

/// The text of the file at `path`, refused past [`MAX_JSON_BYTES`] before it is read.
pub fn read_bounded(path: &str, flag: &str) -> Result<String, CliError> {
    let len = std::fs::metadata(path)
        .map_err(|e| usage(format!("{flag} {path}: {e}")))?
        .len();
    if len > MAX_JSON_BYTES as u64 {
        return Err(usage(format!(
            "{flag} {path}: {len} bytes is longer than the {MAX_JSON_BYTES} bytes this reads"
        )));
    }
    std::fs::read_to_string(path).map_err(|e| usage(format!("{flag} {path}: {e}")))
}
