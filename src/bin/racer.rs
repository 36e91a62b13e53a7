//! `racer`: the native command line of ensemble-racer. Thin: it parses arguments, calls the
//! library and prints JSON on stdout; progress and errors go to stderr; bad input exits 2.

use std::collections::BTreeMap;
use std::process::ExitCode;

use ensemble_racer::env::track::Track;

const USAGE: &str = "usage: racer <command> [options]
commands:
  track   --seed S                       one track's summary as JSON
";

/// A user error: printed to stderr, exit code 2.
struct UsageError(String);

impl<E: std::fmt::Display> From<E> for UsageError {
    fn from(e: E) -> Self {
        UsageError(e.to_string())
    }
}

/// `--name value` and `--flag` options after the command word.
struct Options {
    values: BTreeMap<String, Option<String>>,
}

impl Options {
    /// Parses `args`; `flags` are the options that take no value.
    fn parse(args: &[String], flags: &[&str]) -> Result<Options, UsageError> {
        let mut values = BTreeMap::new();
        let mut i = 0;
        while i < args.len() {
            let name = args[i]
                .strip_prefix("--")
                .ok_or_else(|| UsageError(format!("unexpected argument '{}'", args[i])))?;
            if flags.contains(&name) {
                values.insert(name.to_string(), None);
                i += 1;
            } else {
                let value = args
                    .get(i + 1)
                    .ok_or_else(|| UsageError(format!("--{name} needs a value")))?;
                values.insert(name.to_string(), Some(value.clone()));
                i += 2;
            }
        }
        Ok(Options { values })
    }

    /// Rejects any option not in `known`.
    fn only(&self, known: &[&str]) -> Result<(), UsageError> {
        match self.values.keys().find(|k| !known.contains(&k.as_str())) {
            Some(k) => Err(UsageError(format!(
                "unknown option --{k} (known: {})",
                known
                    .iter()
                    .map(|k| format!("--{k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
            None => Ok(()),
        }
    }

    fn flag(&self, name: &str) -> bool {
        self.values.contains_key(name)
    }

    fn str(&self, name: &str) -> Option<&str> {
        self.values.get(name).and_then(|v| v.as_deref())
    }

    /// A parsed value, or `default` when the option is absent.
    fn get<T: std::str::FromStr>(&self, name: &str, default: T) -> Result<T, UsageError>
    where
        T::Err: std::fmt::Display,
    {
        match self.str(name) {
            None => Ok(default),
            Some(s) => s
                .parse()
                .map_err(|e| UsageError(format!("--{name} '{s}': {e}"))),
        }
    }

    /// A parsed value that must be given.
    fn required<T: std::str::FromStr>(&self, name: &str) -> Result<T, UsageError>
    where
        T::Err: std::fmt::Display,
    {
        let s = self
            .str(name)
            .ok_or_else(|| UsageError(format!("--{name} is required")))?;
        s.parse()
            .map_err(|e| UsageError(format!("--{name} '{s}': {e}")))
    }
}

fn cmd_track(opts: &Options) -> Result<(), UsageError> {
    opts.only(&["seed"])?;
    let seed: u64 = opts.required("seed")?;
    let track = Track::generate(seed);
    let (start, angle) = track.start();
    let out = serde_json::json!({
        "seed": seed,
        "tiles": track.len(),
        "length": track.length_m(),
        "start": {"x": start.x, "y": start.y, "angle": angle},
        "kerb_tiles": track.kerbs.len(),
    });
    println!("{out}");
    Ok(())
}

fn run(args: &[String]) -> Result<(), UsageError> {
    let (command, rest) = args
        .split_first()
        .ok_or_else(|| UsageError("no command given".into()))?;
    match command.as_str() {
        "track" => cmd_track(&Options::parse(rest, &[])?),
        "help" | "--help" | "-h" => {
            print!("{USAGE}");
            Ok(())
        }
        other => Err(UsageError(format!("unknown command '{other}'"))),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(UsageError(msg)) => {
            eprintln!("racer: {msg}\n\n{USAGE}");
            ExitCode::from(2)
        }
    }
}
