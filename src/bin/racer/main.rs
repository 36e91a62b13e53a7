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
use error::{one_line, usage, CliError};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let matches = match cli()
        .try_get_matches_from(std::iter::once("racer".to_string()).chain(args.iter().cloned()))
    {
        Ok(m) => m,
        Err(e) => {
            use clap::error::ErrorKind;
            return match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
                    let _ = e.print();
                    ExitCode::SUCCESS
                }
                ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                    let _ = e.print();
                    ExitCode::from(2)
                }
                _ => {
                    // Point at the command's own help when the command word was right.
                    let command = args
                        .first()
                        .filter(|a| cli().get_subcommands().any(|c| c.get_name() == a.as_str()))
                        .map_or(String::new(), |a| format!("{a} "));
                    eprintln!("racer: {} (racer {command}--help for usage)", one_line(&e));
                    ExitCode::from(2)
                }
            };
        }
    };
    // clap requires a subcommand (`subcommand_required`), so the else is never taken.
    let Some((command, m)) = matches.subcommand() else {
        eprintln!("racer: no command given (racer --help for usage)");
        return ExitCode::from(2);
    };
    let result = match command {
        "track" => env::track(m),
        "rollout" => env::rollout(m),
        "train" => train::run(m),
        "eval" => eval::run(m),
        "bench" => bench::run(m),
        "plot" => plot::run(m),
        "table5" => table5::run(m, &args[1..]),
        other => Err(usage(format!("unknown command '{other}'"))),
    };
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
