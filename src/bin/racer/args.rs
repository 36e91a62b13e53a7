//! Reading option values: parsed by their type's own `FromStr` (whole numbers exactly, as
//! integers), with messages that name the option and quote at most an excerpt of the value;
//! input files read through one bounded reader; output paths checked before any work.

use std::path::Path;

use clap::ArgMatches;

use crate::error::{usage, CliError};
use ensemble_racer::agent::{AgentFile, Policy};
use ensemble_racer::config::json::MAX_JSON_BYTES;
use ensemble_racer::files::{check_writable, read_bounded, same_target, Content};
use ensemble_racer::text::excerpt;

/// Longest `--logs` file `racer plot` reads, bytes: the log of a run of the most episodes a
/// configuration allows (a million episode lines of about 360 bytes) fits.
pub const MAX_LOG_BYTES: u64 = 512 << 20;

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

/// The whole number option `name` gives, read exactly (as an integer, never through a float)
/// and refused outside `lo..=hi`; `None` when it is absent.
pub fn whole(m: &ArgMatches, name: &str, lo: u64, hi: u64) -> Result<Option<u64>, CliError> {
    let Some(s) = m.get_one::<String>(name) else {
        return Ok(None);
    };
    match s.parse::<i128>() {
        Ok(n) if (lo as i128..=hi as i128).contains(&n) => Ok(Some(n as u64)),
        _ => Err(usage(format!(
            "--{name} must be a whole number from {lo} to {hi}, got {}",
            excerpt(s)
        ))),
    }
}

/// A count in `lo..=hi`, `default` when absent.
pub fn count(m: &ArgMatches, name: &str, default: u64, lo: u64, hi: u64) -> Result<u64, CliError> {
    Ok(whole(m, name, lo, hi)?.unwrap_or(default))
}

/// The text of option `name`, as given.
pub fn text(m: &ArgMatches, name: &str) -> Option<String> {
    m.get_one::<String>(name).cloned()
}

/// The text of the input file `path`, given as option `flag`: read through
/// [`read_bounded`], so at most `limit` bytes are read and a first byte that cannot start JSON
/// stops the read (every file the command line reads is JSON or JSON lines).
pub fn read_input(path: &str, flag: &str, limit: u64) -> Result<String, CliError> {
    read_bounded(Path::new(path), limit, Content::Json)
        .map_err(|e| usage(format!("{flag} {}: {e}", excerpt(path))))
}

/// A configuration or agent file, read with the bound [`MAX_JSON_BYTES`].
pub fn read_json(path: &str, flag: &str) -> Result<String, CliError> {
    read_input(path, flag, MAX_JSON_BYTES as u64)
}

/// The agent file `path`, given as option `flag`, read and checked: anything wrong with its
/// content (not JSON, wrong weights or sizes, contradictions) is an input error.
pub fn read_agent(path: &str, flag: &str) -> Result<(AgentFile, Policy), CliError> {
    let text = read_json(path, flag)?;
    AgentFile::from_json(&text).map_err(|e| usage(format!("{flag} {}: {e}", excerpt(path))))
}

/// The path output option `name` gives, checked now ([`check_writable`]: not empty, not a
/// folder, in a folder where a file can be created), so that a long run does not fail at its
/// end; `None` when the option is absent.
pub fn output(m: &ArgMatches, name: &str) -> Result<Option<String>, CliError> {
    let Some(path) = text(m, name) else {
        return Ok(None);
    };
    check_writable(Path::new(&path))
        .map_err(|e| usage(format!("--{name} '{}': {e}", excerpt(&path))))?;
    Ok(Some(path))
}

/// Refuses two options that name the same file, one written over the other.
pub fn distinct(a_flag: &str, a: &str, b_flag: &str, b: &str) -> Result<(), CliError> {
    if same_target(Path::new(a), Path::new(b)) {
        return Err(usage(format!(
            "--{a_flag} and --{b_flag} name the same file, '{}'",
            excerpt(a)
        )));
    }
    Ok(())
}
