//! `racer table5`: the plan of Table V's jobs from the options, listed (`--list-jobs`), run
//! here on a few threads or one at a time (`--job`), and the report written from the results.

use clap::ArgMatches;

use crate::args::{count, text};
use crate::clock::now_s;
use crate::error::{out, usage, CliError};
use ensemble_racer::agent::{EvalConfig, TEST_TRACKS};
use ensemble_racer::config::preset::MAX_EPISODES;
use ensemble_racer::experiment::{Event, Outcome, Plan};
use ensemble_racer::report::table5::write_results;

/// `racer table5`; `args` are its arguments, which the report quotes as its command.
pub fn run(m: &ArgMatches, args: &[String]) -> Result<(), CliError> {
    let seeds = count(m, "seeds", 3, 1, 1000)?;
    let extension_seeds = count(m, "extension-seeds", 1, 0, 1000)?;
    let episodes = count(m, "episodes", 400, 1, MAX_EPISODES as u64 / 3)? as u32;
    let eval = EvalConfig {
        episodes: count(m, "eval-episodes", TEST_TRACKS.episodes.into(), 1, 100_000)? as u32,
        ..EvalConfig::default()
    };
    let threads = count(m, "threads", 2, 1, 256)? as usize;
    let out_dir = std::path::PathBuf::from(text(m, "out").unwrap_or_else(|| "docs".into()));
    let methods = text(m, "methods");
    let wanted: Option<Vec<&str>> = methods
        .as_deref()
        .map(|l| l.split(',').map(str::trim).collect());
    let plan = Plan::new(
        episodes,
        seeds,
        extension_seeds,
        wanted.as_deref(),
        eval.clone(),
        &out_dir,
    )
    .map_err(usage)?;
    if m.get_flag("list-jobs") {
        for &job in &plan.jobs {
            let state = match plan.cached(job) {
                Ok(Some(_)) => "cached".to_string(),
                Ok(None) => "missing".to_string(),
                Err(why) => format!("stale ({why})"),
            };
            out!(
                "{}\t{}\t{state}",
                plan.name(job),
                plan.cache_path(job).display()
            );
        }
        return Ok(());
    }
    let (jobs, one) = match text(m, "job") {
        Some(name) => (vec![plan.find(&name).map_err(usage)?], true),
        None => (plan.jobs.clone(), false),
    };
    let report_only = m.get_flag("report-only");
    if one && report_only {
        return Err(usage(
            "--job runs one job; --report-only runs none: give one of them",
        ));
    }
    let start = now_s();
    let outcomes = plan.run(
        &jobs,
        threads,
        !report_only,
        &now_s,
        &|job, event| match event {
            Event::Retraining(why) => eprintln!("racer: not reusing the cached run: {why}"),
            Event::Finished(Outcome::Done(r)) => eprintln!(
            "[{:>6.0}s] {}: length {:.1}, reward {:.0}, speed {:.1}, gym {:.1} (trained in {:.0}s)",
            now_s() - start,
            plan.name(job),
            r.eval.avg_length,
            r.eval.avg_reward,
            r.eval.avg_speed,
            r.eval.avg_gym_score,
            r.train_s
        ),
            Event::Finished(_) => {}
        },
    );
    let total = outcomes.len();
    let table = plan.table(outcomes);
    for (name, why) in &table.failed {
        eprintln!("racer: {name} failed: {why}");
    }
    if !one {
        if !table.missing.is_empty() {
            eprintln!(
                "racer: left out of the report, not in {}: {}",
                out_dir.join("runs").display(),
                table.missing.join(", ")
            );
        }
        let command = format!("racer table5 {}", args.join(" "));
        write_results(&out_dir, &table.rows, command.trim(), &eval).map_err(CliError::Failed)?;
        eprintln!("wrote {}", out_dir.join("table5.md").display());
    }
    if !table.failed.is_empty() {
        // What succeeded is written; the failures make the run a failure.
        return Err(CliError::Failed(format!(
            "{} of {total} runs failed",
            table.failed.len()
        )));
    }
    Ok(())
}
