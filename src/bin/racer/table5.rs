//! `racer table5`: the plan of Table V's jobs from the options, listed (`--list-jobs`), run
//! here on a few threads or one at a time (`--job`), and the report written from the results.
//! `--out` is checked before any job starts; `--report-only` with jobs missing from the cache
//! writes no report and exits 1 unless `--allow-missing` is given.

use std::path::{Path, PathBuf};

use clap::ArgMatches;

use crate::args::{count, text};
use crate::clock::now_s;
use crate::error::{out, usage, CliError};
use ensemble_racer::agent::{
    evaluate, AgentFile, Driver, EvalConfig, DEVELOPMENT_TRACKS, TEST_SET,
};
use ensemble_racer::config::preset::MAX_EPISODES;
use ensemble_racer::experiment::{Event, Outcome, Plan, Run, Table, Variant};
use ensemble_racer::files::check_writable;
use ensemble_racer::report::table5::{write_results, write_test_set_results, TEST_SET_REPORT};
use ensemble_racer::text::excerpt;

/// What a `racer table5` invocation does.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    /// `--list-jobs`: read the cache, write nothing.
    List,
    /// `--job NAME`: train one job into `runs/`, no report.
    One,
    /// `--report-only`: train nothing, write the report.
    ReportOnly,
    /// Every job, then the report.
    All,
}

/// `racer table5`; `args` are its arguments, which the report quotes as its command.
pub fn run(m: &ArgMatches, args: &[String]) -> Result<(), CliError> {
    let seeds = count(m, "seeds", 3, 1, 1000)?;
    let extension_seeds = count(m, "extension-seeds", 1, 0, 1000)?;
    let episodes = count(m, "episodes", 400, 1, MAX_EPISODES as u64 / 3)? as u32;
    let eval = EvalConfig {
        episodes: count(
            m,
            "eval-episodes",
            DEVELOPMENT_TRACKS.episodes.into(),
            1,
            100_000,
        )? as u32,
        ..EvalConfig::default()
    };
    let threads = count(m, "threads", 2, 1, 256)? as usize;
    let methods = text(m, "methods");
    let wanted: Option<Vec<&str>> = methods
        .as_deref()
        .map(|l| l.split(',').map(str::trim).collect());
    let mode = match (
        m.get_flag("list-jobs"),
        text(m, "job").is_some(),
        m.get_flag("report-only"),
    ) {
        (true, _, _) => Mode::List,
        (_, true, true) => {
            return Err(usage(
                "--job runs one job; --report-only runs none: give one of them",
            ))
        }
        (_, true, false) => Mode::One,
        (_, false, true) => Mode::ReportOnly,
        (_, false, false) => Mode::All,
    };
    let out_dir = check_out(&text(m, "out").unwrap_or_else(|| "docs".into()), mode)?;
    let plan = Plan::new(
        episodes,
        seeds,
        extension_seeds,
        wanted.as_deref(),
        eval.clone(),
        &out_dir,
    )
    .map_err(usage)?
    .with_row_seeds(&row_seeds(m)?, seeds, extension_seeds)
    .map_err(usage)?;
    let jobs = match (mode, text(m, "job")) {
        (Mode::List, _) => return list_jobs(&plan),
        (_, Some(name)) => vec![plan.find(&name).map_err(usage)?],
        (_, None) => plan.jobs.clone(),
    };
    let start = now_s();
    let outcomes = plan.run(
        &jobs,
        threads,
        mode != Mode::ReportOnly,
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
    if mode != Mode::One {
        report(
            &table,
            total,
            &out_dir,
            args,
            &eval,
            m.get_flag("allow-missing"),
            m.get_flag("test-set"),
        )?;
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

/// `--row-seeds KEY=N,…`: rows trained with their own number of training seeds.
fn row_seeds(m: &ArgMatches) -> Result<Vec<(String, u64)>, CliError> {
    let Some(list) = text(m, "row-seeds") else {
        return Ok(Vec::new());
    };
    list.split(',')
        .map(|item| {
            let (key, n) = item
                .trim()
                .split_once('=')
                .ok_or_else(|| usage(format!("--row-seeds: '{}' is not KEY=N", excerpt(item))))?;
            let n = n
                .trim()
                .parse::<u64>()
                .ok()
                .filter(|n| (1..=1000).contains(n))
                .ok_or_else(|| {
                    usage(format!(
                        "--row-seeds: {}'s seeds must be a whole number from 1 to 1000, got '{}'",
                        excerpt(key),
                        excerpt(n)
                    ))
                })?;
            Ok((key.trim().to_string(), n))
        })
        .collect()
}

/// `--list-jobs`: one line per job, its name, cache file and state.
fn list_jobs(plan: &Plan) -> Result<(), CliError> {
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
    Ok(())
}

/// `--out` as a folder `mode` can use, refused (exit 2) before any job starts: empty, a file,
/// a `runs/` in it that is a file, or a folder this process cannot write in where `mode`
/// writes (`runs/` for a job, the folder itself for the report). A missing folder is made.
fn check_out(given: &str, mode: Mode) -> Result<PathBuf, CliError> {
    if given.trim().is_empty() {
        return Err(usage(
            "--out is empty: give the folder where table5.md and runs/ are",
        ));
    }
    let dir = PathBuf::from(given);
    let runs = dir.join("runs");
    for (path, what) in [(&dir, "--out"), (&runs, "--out's runs/")] {
        if path.exists() && !path.is_dir() {
            return Err(usage(format!(
                "{what} {} is a file, not a folder",
                path.display()
            )));
        }
    }
    let writes: &[&Path] = match mode {
        Mode::List => &[],
        Mode::One => &[&runs],
        Mode::ReportOnly => &[&dir],
        Mode::All => &[&runs, &dir],
    };
    for folder in writes {
        std::fs::create_dir_all(folder)
            .and_then(|()| check_writable(&folder.join("table5.check")))
            .map_err(|e| usage(format!("--out: cannot write in {}: {e}", folder.display())))?;
    }
    Ok(dir)
}

/// The report of a whole table or `--report-only`: written unless jobs are missing from the
/// cache, which (without `allow_missing`) is a failure that names them and writes nothing.
fn report(
    table: &Table,
    total: usize,
    out_dir: &Path,
    args: &[String],
    eval: &EvalConfig,
    allow_missing: bool,
    test_set: bool,
) -> Result<(), CliError> {
    let runs = out_dir.join("runs");
    if !table.missing.is_empty() {
        if !allow_missing {
            const SHOWN: usize = 5;
            let mut names = table.missing[..table.missing.len().min(SHOWN)].join(", ");
            if table.missing.len() > SHOWN {
                names.push_str(&format!(" and {} more", table.missing.len() - SHOWN));
            }
            return Err(CliError::Failed(format!(
                "{} of {total} jobs are not in {} ({names}); table5.md not written (--allow-missing writes it without them)",
                table.missing.len(),
                runs.display()
            )));
        }
        eprintln!(
            "racer: left out of the report, not in {}: {}",
            runs.display(),
            table.missing.join(", ")
        );
    }
    let command = format!("racer table5 {}", args.join(" "));
    if !test_set {
        write_results(out_dir, &table.rows, command.trim(), eval).map_err(CliError::Failed)?;
        eprintln!("wrote {}", out_dir.join("table5.md").display());
        return Ok(());
    }
    let eval = EvalConfig {
        seed_start: TEST_SET.seed_start,
        episodes: TEST_SET.episodes,
        ..eval.clone()
    };
    let rows = on_the_test_set(&table.rows, &eval)?;
    write_test_set_results(out_dir, &rows, command.trim(), &eval).map_err(CliError::Failed)?;
    eprintln!("wrote {}", out_dir.join(TEST_SET_REPORT).display());
    Ok(())
}

/// Every run of `rows` with its agent evaluated again under `eval` (the test set).
fn on_the_test_set(
    rows: &[(Variant, Vec<Run>)],
    eval: &EvalConfig,
) -> Result<Vec<(Variant, Vec<Run>)>, CliError> {
    let start = now_s();
    let mut out = Vec::with_capacity(rows.len());
    for (variant, runs) in rows {
        let mut again = Vec::with_capacity(runs.len());
        for run in runs {
            let (file, policy) = AgentFile::from_json(&run.agent_json)
                .map_err(|e| CliError::Failed(format!("{} seed {}: {e}", variant.key, run.seed)))?;
            let mut driver = Driver::from_file(&file, policy);
            let report = evaluate(&mut driver, eval)?;
            eprintln!(
                "[{:>6.0}s] {}:{} on the test set: length {:.1}, gym {:.1}",
                now_s() - start,
                variant.key,
                run.seed,
                report.avg_length,
                report.avg_gym_score
            );
            again.push(Run {
                eval: report,
                eval_config: eval.clone(),
                ..run.clone()
            });
        }
        out.push((variant.clone(), again));
    }
    Ok(out)
}
