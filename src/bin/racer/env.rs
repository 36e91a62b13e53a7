//! `racer track` and `racer rollout`: the environment on its own, one track's summary and one
//! car stepped through actions read as CSV lines.

use std::io::{BufRead, Write};

use clap::ArgMatches;

use crate::args::{text, whole};
use crate::error::{out, usage, CliError};
use ensemble_racer::env::track::Track;
use ensemble_racer::env::{Action, Env, EnvConfig};

/// `racer track`: the summary of the track with `--seed`, as one JSON object.
pub fn track(m: &ArgMatches) -> Result<(), CliError> {
    let seed = track_seed(m)?;
    let track = Track::generate(seed);
    let (start, angle) = track.start();
    let out = serde_json::json!({
        "seed": seed,
        "tiles": track.len(),
        "length": track.length_m(),
        "start": {"x": start.x, "y": start.y, "angle": angle},
        "kerb_tiles": track.kerbs.len(),
    });
    out!("{out}");
    Ok(())
}

/// The `--seed` of a track: any whole number a track seed can be, read exactly.
fn track_seed(m: &ArgMatches) -> Result<u64, CliError> {
    whole(m, "seed", 0, u64::MAX)?.ok_or_else(|| usage("--seed is required"))
}

/// `racer rollout`: one JSON object per action line, written as the step happens.
pub fn rollout(m: &ArgMatches) -> Result<(), CliError> {
    let seed = track_seed(m)?;
    let reader: Box<dyn BufRead> = match text(m, "actions") {
        Some(path) => Box::new(std::io::BufReader::new(
            std::fs::File::open(&path).map_err(|e| usage(format!("--actions {path}: {e}")))?,
        )),
        None => Box::new(std::io::BufReader::new(std::io::stdin())),
    };
    let mut env = Env::new(EnvConfig::default())?;
    env.reset(seed);
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut step = 0u32;
    let mut reader = reader;
    for i in 0.. {
        let Some(line) = read_line_bounded(&mut reader, i + 1)? else {
            break;
        };
        if line.trim().is_empty() {
            continue;
        }
        let action =
            Action::from_csv(&line).map_err(|e| usage(format!("actions line {}: {e}", i + 1)))?;
        if env.is_done() {
            eprintln!(
                "racer: the episode ended at step {step}; actions from line {} on are ignored",
                i + 1
            );
            break;
        }
        let outcome = env
            .step(&[action])
            .map_err(|e| usage(format!("actions line {}: {e}", i + 1)))?;
        step += 1;
        let car = env.car(0);
        let s = env.sensors(0);
        let p = car.position();
        let json = serde_json::json!({
            "step": step,
            "x": p.x,
            "y": p.y,
            "angle": car.angle(),
            "speed": car.speed(),
            "reward": outcome.rewards[0],
            "visited": env.visited_count(0),
            "done": outcome.done,
            "sensors": s.to_array(),
        });
        writeln!(out, "{json}")?;
        // One line out per line in, as it happens, so a program on the other end of a pipe
        // can act on each step.
        out.flush()?;
    }
    out.flush()?;
    Ok(())
}

/// Longest action line `racer rollout` reads, bytes.
const MAX_ACTION_LINE: usize = 4096;

/// The next line (without its newline), `None` at the end; a line past [`MAX_ACTION_LINE`]
/// bytes is refused without reading the rest of it.
fn read_line_bounded(
    reader: &mut Box<dyn BufRead>,
    line_no: usize,
) -> Result<Option<String>, CliError> {
    let mut buf = Vec::new();
    let inner: &mut dyn BufRead = &mut **reader;
    let read = std::io::Read::take(inner, MAX_ACTION_LINE as u64 + 1)
        .read_until(b'\n', &mut buf)
        .map_err(|e| usage(format!("reading actions: {e}")))?;
    if read == 0 {
        return Ok(None);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
    } else if buf.len() > MAX_ACTION_LINE {
        return Err(usage(format!(
            "actions line {line_no}: longer than {MAX_ACTION_LINE} bytes"
        )));
    }
    String::from_utf8(buf)
        .map(Some)
        .map_err(|_| usage(format!("actions line {line_no}: not UTF-8 text")))
}
