//! `racer eval`: an agent file driven on unseen tracks without exploration noise, its summary
//! printed as a sentence or JSON (and each episode with `--per-episode`).

use clap::ArgMatches;

use crate::args::{count, read_agent, required};
use crate::error::{out, CliError};
use ensemble_racer::agent::{evaluate, Driver, EvalConfig, DEVELOPMENT_TRACKS, TEST_SET};

/// `racer eval`.
pub fn run(m: &ArgMatches) -> Result<(), CliError> {
    let path: String = required(m, "agent")?;
    // The development tracks by default; `--test-set` the published numbers' tracks.
    let tracks = if m.get_flag("test-set") {
        TEST_SET
    } else {
        DEVELOPMENT_TRACKS
    };
    let cfg = EvalConfig {
        episodes: count(m, "episodes", tracks.episodes.into(), 1, u32::MAX as u64)? as u32,
        seed_start: count(m, "seed", tracks.seed_start, 0, (1 << 63) - 1)?,
        grass_terminates: !m.get_flag("no-grass-termination"),
        ..EvalConfig::default()
    };
    let (file, policy) = read_agent(&path, "--agent")?;
    let mut driver = Driver::from_file(&file, policy);
    let report = evaluate(&mut driver, &cfg)?;
    if m.get_flag("per-episode") {
        for e in &report.per_episode {
            out!("{}", ensemble_racer::json::to_string(e));
        }
    }
    let summary = serde_json::json!({
        "avg_reward": report.avg_reward,
        "avg_length": report.avg_length,
        "avg_speed": report.avg_speed,
        "avg_gym_score": report.avg_gym_score,
        "laps_completed": report.laps_completed,
        "episodes": report.episodes,
        "terminations": report.terminations,
    });
    if m.get_flag("json") {
        out!("{summary}");
    } else {
        out!(
            "{} on {}, {}: avg reward {:.0}, avg length {:.1} ticks, avg speed {:.1} m/s, gym score {:.1}, laps {:.0}%",
            file.config.method.name(),
            cfg.tracks().describe(),
            if cfg.grass_terminates {
                "grass ends a run"
            } else {
                "grass does not end a run"
            },
            report.avg_reward,
            report.avg_length,
            report.avg_speed,
            report.avg_gym_score,
            report.laps_completed * 100.0
        );
    }
    Ok(())
}
