//! `racer`: the native command line of ensemble-racer. Thin: it parses arguments (clap; the
//! training options come from the configuration's schema, `config::schema::FIELDS`), calls the
//! library and prints JSON on stdout; progress and errors go to stderr. Bad input exits 2 with
//! one line, a failed run exits 1.
//!
//! One module a job: [`cli`] declares the commands and options, [`args`] reads their values,
//! [`error`] says how a command fails; each command (or pair of commands) has its own module.

mod args;
mod bench;
mod cli;
mod clock;
mod env;
mod error;
mod eval;
mod plot;
mod table5;
mod train;
mod train_options;

use std::process::ExitCode;

use cli::cli;
use ensemble_racer::text::excerpt;
use error::{one_line, stdout_open, usage, CliError};

/// The arguments after the program's name, each of which must be UTF-8 text; the error names
/// the first that is not.
fn utf8_args() -> Result<Vec<String>, String> {
    std::env::args_os()
        .skip(1)
        .enumerate()
        .map(|(i, a)| {
            a.into_string().map_err(|a| {
                format!(
                    "argument {} is not UTF-8 text: {}",
                    i + 1,
                    excerpt(&format!("{a:?}"))
                )
            })
        })
        .collect()
}

/// What `racer` with no arguments prints: two lines, the commands and where the help is.
fn short_usage() -> String {
    let cli = cli();
    let commands: Vec<&str> = cli
        .get_subcommands()
        .map(|c| c.get_name())
        .filter(|&c| c != "help")
        .collect();
    format!(
        "Usage: racer <command> [options], <command> one of {}\n\
         racer --help says what each command does, racer <command> --help lists its options",
        commands.join(", ")
    )
}

fn main() -> ExitCode {
    let args = match utf8_args() {
        Ok(args) => args,
        Err(msg) => {
            eprintln!("racer: {msg} (racer --help for usage)");
            return ExitCode::from(2);
        }
    };
    if args.is_empty() {
        eprintln!("{}", short_usage());
        return ExitCode::from(2);
    }
    let matches = match cli()
        .try_get_matches_from(std::iter::once("racer".to_string()).chain(args.iter().cloned()))
    {
        Ok(m) => m,
        Err(e) => return clap_error(&e, &args),
    };
    // clap requires a subcommand (`subcommand_required`), so the else is never taken.
    let Some((command, m)) = matches.subcommand() else {
        eprintln!("racer: no command given (racer --help for usage)");
        return ExitCode::from(2);
    };
    // A kernel path forced through RACER_KERNELS that this machine cannot run (or that does
    // not exist) is refused before any work.
    if let Err(e) = ensemble_racer::nn::matmul::KernelPath::requested() {
        eprintln!("racer: {e}");
        return ExitCode::from(2);
    }
    // The commands whose output is standard output fail at once when it is closed.
    let prints = matches!(command, "track" | "rollout" | "eval" | "bench");
    let result = if prints { stdout_open() } else { Ok(()) }.and_then(|()| match command {
        "track" => env::track(m),
        "rollout" => env::rollout(m),
        "train" => train::run(m),
        "eval" => eval::run(m),
        "bench" => bench::run(m),
        "plot" => plot::run(m),
        "table5" => table5::run(m, &args[1..]),
        other => Err(usage(format!("unknown command '{other}'"))),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Usage(msg)) => {
            // One line, and where the usage is; never the whole input echoed back.
            eprintln!("racer: {msg} (racer {command} --help for usage)");
            ExitCode::from(2)
        }
        Err(CliError::Failed(msg)) => {
            eprintln!("racer: {msg}");
            ExitCode::from(1)
        }
    }
}

/// How `racer` ends when clap refuses the arguments or answers `--help` / `--version`.
fn clap_error(e: &clap::Error, args: &[String]) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            if let Err(CliError::Failed(msg)) = stdout_open() {
                eprintln!("racer: {msg}");
                return ExitCode::from(1);
            }
            let _ = e.print();
            ExitCode::SUCCESS
        }
        _ => {
            // Point at the command's own help when the command word was right.
            let command = args
                .first()
                .filter(|a| cli().get_subcommands().any(|c| c.get_name() == a.as_str()))
                .map_or(String::new(), |a| format!("{a} "));
            eprintln!("racer: {} (racer {command}--help for usage)", one_line(e));
            ExitCode::from(2)
        }
    }
}
