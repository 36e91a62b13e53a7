//! `racer train`: trains to the end (keeping the best validated agent with `--keep-best`),
//! reports progress on stderr, writes the `--log` lines as they happen and the agent file
//! atomically at the end.

use std::io::Write;
use std::path::Path;

use clap::ArgMatches;

use crate::args::{count, distinct, output, read_agent, text};
use crate::clock::now_s;
use crate::error::{usage, CliError};
use crate::train_options;
use ensemble_racer::config::stages::cap_warning;
use ensemble_racer::config::TrainConfig;
use ensemble_racer::env::track::Track;
use ensemble_racer::files::{write_atomic, PartialFile};
use ensemble_racer::text::excerpt;
use ensemble_racer::train::checkpoint::{
    train_to_end, BestKeeper, ValidationPoint, DEFAULT_VALIDATION_SEED,
};
use ensemble_racer::train::episode::train_track_seed;
use ensemble_racer::train::progress::{episode_line, recent_means, validation_line};
use ensemble_racer::train::{EpisodeLog, Trainer};

/// `racer train`.
pub fn run(m: &ArgMatches) -> Result<(), CliError> {
    // Found now, not after the training: an --out or --log that cannot be written.
    let out_path = output(m, "out")?.ok_or_else(|| usage("--out is required"))?;
    let log_path = output(m, "log")?;
    if let Some(log) = &log_path {
        distinct("out", &out_path, "log", log)?;
    }
    let cfg = train_options::config(m)?;
    // What the options leave out comes from the method's recipe: say which values those are.
    for (flag, value) in [("seed", cfg.seed), ("episodes", u64::from(cfg.episodes))] {
        if m.get_one::<String>(flag).is_none() {
            eprintln!(
                "--{flag} not given: {value}, the {} preset's",
                cfg.method.name()
            );
        }
    }
    warn_about_caps(&cfg);
    let total = cfg.episodes;
    let mut keeper = keeper(m, total, cfg.method.recipe_keep_best())?;
    let mut trainer = match text(m, "init") {
        Some(path) => {
            let (file, policy) = read_agent(&path, "--init")?;
            // The agent and the run it is asked to go on with must agree: input, not a failure.
            Trainer::from_agent(cfg, &file, policy)
                .map_err(|e| usage(format!("--init {}: {e}", excerpt(&path))))?
        }
        None => Trainer::new(cfg)?,
    };
    if let (Some(k), Some(_)) = (keeper.as_mut(), text(m, "init")) {
        let p = k.validate(&trainer)?;
        eprintln!("validation of the --init agent: {}", scores(p));
    }
    // Created last, so that no input error leaves a temporary log behind.
    let mut log_file = match &log_path {
        Some(path) => Some(
            PartialFile::create(Path::new(path))
                .map_err(|e| usage(format!("--log '{}': {e}", excerpt(path))))?,
        ),
        None => None,
    };
    let start = now_s();
    let trained = train_to_end(&mut trainer, keeper.as_mut(), |trainer, log, validation| {
        progress(log, trainer.history(), total, now_s() - start);
        if let Some(f) = log_file.as_mut() {
            writeln!(f, "{}", episode_line(log, trainer, now_s() - start))?;
            f.flush()?;
        }
        if let Some(p) = validation {
            eprintln!("\nvalidation after {} episodes: {}", p.episodes, scores(p));
            if let Some(f) = log_file.as_mut() {
                writeln!(f, "{}", validation_line(p, now_s() - start))?;
                f.flush()?;
            }
        }
        Ok::<(), CliError>(())
    });
    eprintln!();
    if let Err(e) = trained {
        if let Some(f) = &log_file {
            eprintln!(
                "racer: the log so far is in {} (--log is left as it was)",
                f.temporary_path().display()
            );
        }
        return Err(e);
    }
    let file = match keeper
        .as_ref()
        .and_then(|k| Some((k.best()?, k.eval_config())))
    {
        Some(((p, file), val)) => {
            eprintln!(
                "keeping the agent after {} episodes: validation gym score {:.1} on {} tracks from seed {}",
                p.episodes, p.gym_score, val.episodes, val.seed_start
            );
            file.clone()
        }
        None => trainer.agent_file()?,
    };
    write_atomic(Path::new(&out_path), file.to_json()?.as_bytes())
        .map_err(|e| CliError::Failed(format!("--out {out_path}: {e}")))?;
    if let Some(f) = log_file {
        f.commit()?;
    }
    eprintln!(
        "trained {} episodes, {} steps, {} updates in {:.1}s → {out_path}",
        total,
        trainer.total_steps(),
        trainer.updates(),
        now_s() - start
    );
    Ok(())
}

/// The `--keep-best` validation the options ask for, else the method's recipe's (`recipe`),
/// `None` for neither or `--keep-best 0`.
fn keeper(m: &ArgMatches, total: u32, recipe: Option<u32>) -> Result<Option<BestKeeper>, CliError> {
    let every = match (m.get_one::<String>("keep-best"), recipe) {
        (Some(_), _) => count(m, "keep-best", 0, 0, total as u64)?,
        (None, Some(every)) => {
            eprintln!("--keep-best not given: every {every} episodes, the method's recipe");
            u64::from(every.min(total))
        }
        (None, None) => 0,
    };
    if every == 0 {
        if m.get_one::<String>("validate-episodes").is_some()
            || m.get_one::<String>("validate-seed").is_some()
        {
            return Err(usage(
                "--validate-episodes and --validate-seed need --keep-best E",
            ));
        }
        return Ok(None);
    }
    let episodes = count(m, "validate-episodes", 20, 1, 10_000)?;
    let seed = count(
        m,
        "validate-seed",
        DEFAULT_VALIDATION_SEED,
        0,
        (1 << 63) - 1,
    )?;
    Ok(Some(BestKeeper::new(every as u32, episodes as u32, seed)?))
}

/// A note on stderr for each speed cap too slow to finish a lap of the first training track.
fn warn_about_caps(cfg: &TrainConfig) {
    let seed = train_track_seed(cfg.track_seed, 0);
    let length = Track::generate(seed).length_m();
    for (name, cap) in [
        ("--speed-cap", cfg.stages.speed_cap),
        ("stage-2 speed cap", cfg.stages.stage2_speed_cap),
    ] {
        if let Some(w) = cap.and_then(|c| cap_warning(c, cfg.max_steps, length)) {
            eprintln!("note: {name}: {w} (the first training track)");
        }
    }
}

/// One progress line on stderr: episode, last score, moving average, ETA.
fn progress(log: &EpisodeLog, history: &[EpisodeLog], total: u32, elapsed_s: f64) {
    let (avg_reward, avg_len) = recent_means(history, log.episode, 20);
    let done = log.episode + 1;
    let eta = elapsed_s / done as f64 * (total - done) as f64;
    let width = 24;
    let filled = (done as usize * width) / total.max(1) as usize;
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        // Not a terminal (a cluster log, a pipe): a plain line every 10th episode and the last.
        if done.is_multiple_of(10) || done == total {
            eprintln!(
                "episode {done}/{total}: reward {:.0}, length {}, mean of the last 20: reward {avg_reward:.0}, length {avg_len:.1}, {elapsed_s:.0} s, ETA {eta:.0} s",
                log.stage_reward, log.length
            );
        }
        return;
    }
    eprint!(
        "\r[{}{}] ep {done}/{total}  reward {:>9.0}  len {:>4}  avg20 reward {:>9.0} len {:>6.1}  ETA {:>5.0}s ",
        "#".repeat(filled),
        ".".repeat(width - filled),
        log.stage_reward,
        log.length,
        avg_reward,
        avg_len,
        eta
    );
}

/// A validation's result as the progress output prints it.
fn scores(p: &ValidationPoint) -> String {
    format!(
        "gym score {:.1}, laps {:.0}%",
        p.gym_score,
        p.laps_completed * 100.0
    )
}
