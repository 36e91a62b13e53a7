//! How a command fails and what it says: [`CliError`] (exit 2 for bad input, 1 for a failed
//! run), the [`out!`] macro for standard output, and clap's errors cut to [`one_line`]. A reader
//! of our output that goes away (`racer rollout … | head -1`) ends the command quietly; a
//! standard output that was closed when `racer` started (`racer track >&-`) is an error.

use ensemble_racer::config::TrainError;
use ensemble_racer::env::EnvError;
use ensemble_racer::nn::NnError;
use ensemble_racer::text::excerpt;

/// What a command ends with when it does not succeed: a usage or input error (exit 2) or a
/// run-time failure such as diverged training or a file that cannot be written (exit 1).
pub enum CliError {
    /// The input is wrong: exit 2, with a pointer to the command's help.
    Usage(String),
    /// The run failed: exit 1.
    Failed(String),
}

impl From<TrainError> for CliError {
    fn from(e: TrainError) -> Self {
        match e {
            // What the input asked for is wrong: an input error.
            TrainError::Config(_) | TrainError::AgentFile(_) | TrainError::Env(_) => {
                CliError::Usage(e.to_string())
            }
            // The run itself failed.
            TrainError::Nn(_) | TrainError::Diverged { .. } => CliError::Failed(e.to_string()),
        }
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        end_quietly_if_broken_pipe(&e);
        CliError::Failed(e.to_string())
    }
}

impl From<serde_json::Error> for CliError {
    fn from(e: serde_json::Error) -> Self {
        CliError::Failed(e.to_string())
    }
}

impl From<NnError> for CliError {
    fn from(e: NnError) -> Self {
        CliError::Failed(e.to_string())
    }
}

impl From<EnvError> for CliError {
    fn from(e: EnvError) -> Self {
        CliError::Usage(e.to_string())
    }
}

/// The reader of our output has gone away (`racer … | head -1`): the command ends as `cat`
/// would, with no panic and no message.
pub fn end_quietly_if_broken_pipe(e: &std::io::Error) {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        std::process::exit(0);
    }
}

/// Whether file descriptor 1 was closed when the process started, as recorded by
/// [`RECORD_STDOUT`] before Rust's runtime starts. The runtime then opens `/dev/null` in its
/// place (and its standard output ignores `EBADF` in any case), so writes would succeed and the
/// output vanish; this is the one place the closed descriptor can still be seen.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Records whether descriptor 1 is open, by duplicating it (which fails with `EBADF` only when
/// it is closed). Run from `.init_array`, before `main` and before the runtime's own set-up.
#[cfg(target_os = "linux")]
extern "C" fn record_stdout() {
    // SAFETY: descriptor 1 is only borrowed for the duplication, which does not close it or
    // change it; whether it is open is what is being found out.
    let fd = unsafe { std::os::fd::BorrowedFd::borrow_raw(1) };
    if let Err(e) = fd.try_clone_to_owned() {
        if e.raw_os_error() == Some(9) {
            STDOUT_CLOSED.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    }
}

/// [`record_stdout`], run by the loader with the program's other initialisers.
#[cfg(target_os = "linux")]
#[used]
#[link_section = ".init_array"]
static RECORD_STDOUT: extern "C" fn() = record_stdout;

/// Fails when standard output was closed at start: what is printed would be lost.
pub fn stdout_open() -> Result<(), CliError> {
    if STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(CliError::Failed(
            "standard output is closed: Bad file descriptor (os error 9)".into(),
        ));
    }
    Ok(())
}

/// One line on standard output, from a function that returns `Result<_, CliError>`.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::error::stdout_open()?;
        if let Err(e) = {
            use std::io::Write as _;
            writeln!(std::io::stdout(), $($arg)*)
        } {
            $crate::error::end_quietly_if_broken_pipe(&e);
            return Err($crate::error::CliError::Failed(format!("standard output: {e}")));
        }
    };
}
pub(crate) use out;

/// A usage or input error.
pub fn usage(msg: impl Into<String>) -> CliError {
    CliError::Usage(msg.into())
}

/// A clap error as one line: what it says before its usage block, each quoted piece of the
/// input cut to an excerpt, so a huge argument is never echoed whole.
pub fn one_line(e: &clap::Error) -> String {
    let text = e.to_string();
    let parts: Vec<&str> = text
        .lines()
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let joined = parts.join(" ");
    let line = joined.strip_prefix("error: ").unwrap_or(&joined);
    let line = line.replace(": tip:", "; tip:").replace(" tip: ", "; ");
    let mut out = String::new();
    for (i, piece) in line.split('\'').enumerate() {
        if i > 0 {
            out.push('\'');
        }
        out.push_str(&if i % 2 == 1 {
            excerpt(piece)
        } else {
            piece.to_string()
        });
    }
    out
}
