//! `racer`: the native command line of ensemble-racer. Thin: it parses arguments (clap; the
//! training options come from the configuration's schema, `train::schema::FIELDS`), calls the
//! library and prints JSON on stdout; progress and errors go to stderr. Bad input exits 2 with
//! one line, a failed run exits 1.

use std::io::{BufRead, Write};
use std::path::Path;
use std::process::ExitCode;

use clap::{Arg, ArgAction, ArgMatches, Command};
use serde_json::Value;

use ensemble_racer::env::track::Track;
use ensemble_racer::env::{Action, Env, EnvConfig};
use ensemble_racer::experiment::{Event, Outcome, Plan};
use ensemble_racer::files::{check_writable, write_atomic, PartialFile};
use ensemble_racer::text::excerpt;
use ensemble_racer::train::checkpoint::{
    train_to_end, BestKeeper, ValidationPoint, DEFAULT_VALIDATION_SEED,
};
use ensemble_racer::train::config::{
    config_from_value, fill_dependent_defaults, json_object, MAX_JSON_BYTES,
};
use ensemble_racer::train::features::FeatureSet;
use ensemble_racer::train::progress::{episode_line, recent_means, validation_line};
use ensemble_racer::train::schema::{self, FIELDS};
use ensemble_racer::train::stages::cap_warning;
use ensemble_racer::train::{
    evaluate, AgentFile, Driver, EpisodeLog, EvalConfig, Method, TrainConfig, Trainer,
};

/// What a command ends with when it does not succeed: a usage or input error (exit 2) or a
/// run-time failure such as diverged training or a file that cannot be written (exit 1).
enum CliError {
    Usage(String),
    Failed(String),
}

impl From<ensemble_racer::train::TrainError> for CliError {
    fn from(e: ensemble_racer::train::TrainError) -> Self {
        use ensemble_racer::train::TrainError;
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
        // The reader of our output has gone away (`racer rollout … | head -1`): stop quietly.
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        CliError::Failed(e.to_string())
    }
}

impl From<serde_json::Error> for CliError {
    fn from(e: serde_json::Error) -> Self {
        CliError::Failed(e.to_string())
    }
}

impl From<ensemble_racer::nn::NnError> for CliError {
    fn from(e: ensemble_racer::nn::NnError) -> Self {
        CliError::Failed(e.to_string())
    }
}

impl From<ensemble_racer::env::EnvError> for CliError {
    fn from(e: ensemble_racer::env::EnvError) -> Self {
        CliError::Usage(e.to_string())
    }
}

/// One line on standard output. A reader that has gone away (`racer … | head -1`) ends the
/// command quietly, as it would end `cat`: no panic, no message.
macro_rules! out {
    ($($arg:tt)*) => {
        if let Err(e) = writeln!(std::io::stdout(), $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
            return Err(CliError::Failed(format!("standard output: {e}")));
        }
    };
}

/// A usage or input error.
fn usage(msg: impl Into<String>) -> CliError {
    CliError::Usage(msg.into())
}

// ---------------------------------------------------------------------------------------------
// The command line's shape.

/// An option that takes a value. Negative numbers are taken as values, so that `--seed -4` is
/// refused by the number's own check ("--seed '-4': …"), not as an unknown option.
fn opt(name: &'static str, value: &'static str, help: impl Into<String>) -> Arg {
    Arg::new(name)
        .long(name)
        .value_name(value)
        .help(help.into())
        .allow_negative_numbers(true)
}

/// An option that takes no value.
fn flag(name: &'static str, help: &'static str) -> Arg {
    Arg::new(name)
        .long(name)
        .help(help)
        .action(ArgAction::SetTrue)
}

fn names<T: Copy>(all: &[T], name: fn(T) -> &'static str) -> String {
    all.iter().map(|&x| name(x)).collect::<Vec<_>>().join(", ")
}

/// `racer train`: its own options, then one option per field of the configuration's schema.
fn train_command() -> Command {
    let mut cmd = Command::new("train")
        .about("Train an agent and write its file (progress on stderr)")
        .arg(
            opt(
                "method",
                "M",
                format!(
                    "The method and its preset: {} (laps is ours: TD3, track features, progress reward)",
                    names(&Method::ALL, Method::name)
                ),
            )
            .required(true),
        )
        .arg(opt("out", "FILE", "Where the agent file goes (written atomically)").required(true))
        .arg(opt(
            "config",
            "FILE",
            "A partial configuration (JSON object): fields left out come from the method's preset; options below override it",
        ))
        .arg(opt("log", "FILE", "One JSON line per episode (and per validation), flushed as written; replaces FILE when the run succeeds"))
        .arg(opt("init", "AGENT", "Go on training this agent file (its weights and learner state)"))
        .arg(opt("backbone", "B", "Learning algorithm: ddpg or td3"))
        .arg(opt("features", "F", format!("What the nets see: {}", names(&FeatureSet::ALL, FeatureSet::name))))
        .arg(opt("ensemble-weights", "W", "How the ensemble combines its actors: mean or learned"))
        .arg(opt("track-seed", "T", "Seed of the first training track [default: --seed + 1]"))
        .arg(opt("keep-best", "E", "Drive the validation tracks every E episodes (no grass termination) and write the best agent to --out"))
        .arg(opt("validate-episodes", "N", "Validation tracks [default: 20]"))
        .arg(opt("validate-seed", "S", format!("Seed of the first validation track [default: {DEFAULT_VALIDATION_SEED}]")));
    for f in FIELDS {
        let value = match (f.unit, f.int) {
            ("", true) => "N",
            ("", false) => "X",
            (unit, _) => unit,
        };
        let mut arg = opt(f.flag, value, f.help());
        if f.flag == "episodes" || f.flag == "seed" {
            arg = arg.required(true);
        }
        cmd = cmd.arg(arg);
    }
    cmd
}

fn cli() -> Command {
    Command::new("racer")
        .version(env!("CARGO_PKG_VERSION"))
        .about("ensemble-racer's command line: the CarRacing environment, training, evaluation, benchmarks and Table V")
        .subcommand_required(true)
        .arg_required_else_help(true)
        .subcommand(
            Command::new("track")
                .about("One track's summary as JSON")
                .arg(opt("seed", "S", "Track seed").required(true)),
        )
        .subcommand(
            Command::new("rollout")
                .about("Step one car through CSV actions (steer,gas,brake per line); one JSON object per step, written as it happens")
                .arg(opt("seed", "S", "Track seed").required(true))
                .arg(opt("actions", "FILE", "The actions [default: standard input]")),
        )
        .subcommand(train_command())
        .subcommand(
            Command::new("eval")
                .about("Evaluate an agent file on unseen tracks, without exploration noise")
                .arg(opt("agent", "FILE", "The agent file").required(true))
                .arg(opt("episodes", "N", "Tracks [default: 100]"))
                .arg(opt("seed", "S", "Seed of the first track [default: 0]"))
                .arg(flag("json", "The summary as one JSON object"))
                .arg(flag("per-episode", "One JSON line per episode before the summary"))
                .arg(flag("no-grass-termination", "Episodes go on when the car leaves the road (as gym scores them)")),
        )
        .subcommand(
            Command::new("bench")
                .about("The environment's or the learner's speed on this machine")
                .arg(
                    Arg::new("what")
                        .required(true)
                        .value_parser(["env", "learn"])
                        .help("env or learn"),
                )
                .arg(flag("json", "One JSON object"))
                .arg(opt("seconds", "T", "How long each measurement runs [default: 3]")),
        )
        .subcommand(
            Command::new("plot")
                .about("Validation gym score and laps against wall time of `racer train --keep-best --log` runs, as a PNG")
                .arg(opt("logs", "A.jsonl,B.jsonl", "The runs' logs").required(true))
                .arg(opt("out", "FILE.png", "The image").required(true))
                .arg(opt("names", "a,b", "The runs' names in the legend [default: the paths]")),
        )
        .subcommand(
            Command::new("table5")
                .about("Train and evaluate every method over several seeds and write docs/table5.md; finished runs are cached in <out>/runs/ and reused")
                .arg(opt("seeds", "N", "Training seeds of each paper row [default: 3]"))
                .arg(opt("extension-seeds", "N", "Training seeds of each row that is not the paper's [default: 1]"))
                .arg(opt("episodes", "N", "Training episodes of the paper rows (the CNN gets 5/8, laps 5/2) [default: 400]"))
                .arg(opt("eval-episodes", "N", "Evaluation tracks [default: 100]"))
                .arg(opt("methods", "a,b,..", "Only these rows"))
                .arg(opt("out", "DIR", "Where table5.md and runs/ are [default: docs]"))
                .arg(opt("threads", "N", "Jobs run at once [default: 2]"))
                .arg(flag("report-only", "Train nothing: build the report from the cached runs and name the missing ones"))
                .arg(flag("list-jobs", "Print one line per job (name, cache file, state) and stop"))
                .arg(opt("job", "NAME", "Run only this job (method:seed, as --list-jobs names it) and write its cache entry; no report")),
        )
}

// ---------------------------------------------------------------------------------------------
// Reading option values.

/// The value of option `name`, parsed; `None` when it is absent.
fn value<T: std::str::FromStr>(m: &ArgMatches, name: &str) -> Result<Option<T>, CliError>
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
fn required<T: std::str::FromStr>(m: &ArgMatches, name: &str) -> Result<T, CliError>
where
    T::Err: std::fmt::Display,
{
    value(m, name)?.ok_or_else(|| usage(format!("--{name} is required")))
}

/// A count in `lo..=hi`, `default` when absent.
fn count(m: &ArgMatches, name: &str, default: u64, lo: u64, hi: u64) -> Result<u64, CliError> {
    let n: i128 = value(m, name)?.unwrap_or(default as i128);
    if n < lo as i128 || n > hi as i128 {
        return Err(usage(format!("--{name} must be {lo}..={hi}, got {n}")));
    }
    Ok(n as u64)
}

fn text(m: &ArgMatches, name: &str) -> Option<String> {
    m.get_one::<String>(name).cloned()
}

/// The text of the file at `path`, refused past [`MAX_JSON_BYTES`] before it is read.
fn read_bounded(path: &str, flag: &str) -> Result<String, CliError> {
    let len = std::fs::metadata(path)
        .map_err(|e| usage(format!("{flag} {path}: {e}")))?
        .len();
    if len > MAX_JSON_BYTES as u64 {
        return Err(usage(format!(
            "{flag} {path}: {len} bytes is longer than the {MAX_JSON_BYTES} bytes this reads"
        )));
    }
    std::fs::read_to_string(path).map_err(|e| usage(format!("{flag} {path}: {e}")))
}

// ---------------------------------------------------------------------------------------------
// Commands.

fn cmd_track(m: &ArgMatches) -> Result<(), CliError> {
    let seed: u64 = required(m, "seed")?;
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

fn cmd_rollout(m: &ArgMatches) -> Result<(), CliError> {
    let seed: u64 = required(m, "seed")?;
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

/// Seconds since the first call, for the library's benchmark and progress clocks.
fn now_s() -> f64 {
    use std::sync::OnceLock;
    use std::time::Instant;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

fn cmd_bench(m: &ArgMatches) -> Result<(), CliError> {
    let seconds: f64 = value(m, "seconds")?.unwrap_or(3.0);
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        return Err(usage(format!(
            "--seconds must be in (0, 3600], got {seconds}"
        )));
    }
    let result = match m.get_one::<String>("what").map(String::as_str) {
        Some("learn") => ensemble_racer::bench::bench_learn(seconds, &now_s)?,
        _ => ensemble_racer::bench::bench_env(seconds, &now_s),
    };
    if m.get_flag("json") {
        out!("{result}");
    } else {
        for (k, v) in result.as_object().into_iter().flatten() {
            out!("{k:<28} {v}");
        }
    }
    Ok(())
}

/// `--config` (or nothing) with the options on top, resolved against the method's preset by
/// the library's one function for partial configurations.
fn train_config(m: &ArgMatches) -> Result<TrainConfig, CliError> {
    let method: Method = required(m, "method")?;
    let file = text(m, "config");
    let mut partial = match &file {
        Some(path) => json_object(&read_bounded(path, "--config")?)
            .map_err(|e| usage(format!("--config {path}: {e}")))?,
        None => Value::Object(Default::default()),
    };
    if method == Method::Laps {
        for name in ["ensemble-size", "ensemble-weights", "stage-switch"] {
            if m.get_one::<String>(name).is_some() {
                return Err(usage(format!(
                    "--method laps trains one TD3 learner in one stage: drop --{name}"
                )));
            }
        }
    }
    // Every schema field given as an option, checked against its range by its option's name.
    for f in FIELDS {
        if let Some(x) = value::<f64>(m, f.flag)? {
            if !x.is_finite() {
                return Err(usage(format!(
                    "--{} must be a finite number, got {x}",
                    f.flag
                )));
            }
            let off = f.optional && x == 0.0;
            if !off {
                f.check_value(x, &format!("--{}", f.flag), "0")
                    .map_err(usage)?;
            }
            schema::set(&mut partial, f, x);
        }
    }
    if m.get_one::<String>("track-seed").is_some() {
        let t: u64 = required(m, "track-seed")?;
        partial["track_seed"] = t.into();
    }
    if let Some(b) = value::<ensemble_racer::train::preset::Backbone>(m, "backbone")? {
        schema::set_at(
            &mut partial,
            &["policy", "backbone"],
            serde_json::to_value(b)?,
        );
    }
    if let Some(w) = value::<ensemble_racer::train::preset::EnsembleWeights>(m, "ensemble-weights")?
    {
        schema::set_at(
            &mut partial,
            &["policy", "ensemble_weights"],
            serde_json::to_value(w)?,
        );
    }
    if let Some(f) = value::<FeatureSet>(m, "features")? {
        partial["features"] = serde_json::to_value(f)?;
    }
    fill_dependent_defaults(&mut partial, method);
    config_from_value(partial, Some(method)).map_err(|e| match &file {
        Some(path) => usage(format!("--config {path}: {e}")),
        None => CliError::from(e),
    })
}

/// A note on stderr for each speed cap too slow to finish a lap of the first training track.
fn warn_about_caps(cfg: &TrainConfig) {
    let seed = ensemble_racer::train::episode::train_track_seed(cfg.track_seed, 0);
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

fn cmd_train(m: &ArgMatches) -> Result<(), CliError> {
    let out_path: String = required(m, "out")?;
    let cfg = train_config(m)?;
    // Found now, not after the training: an --out or --log that cannot be written.
    check_writable(Path::new(&out_path)).map_err(|e| usage(format!("--out {out_path}: {e}")))?;
    let mut log_file = match text(m, "log") {
        Some(path) => Some(
            PartialFile::create(Path::new(&path))
                .map_err(|e| usage(format!("--log {path}: {e}")))?,
        ),
        None => None,
    };
    warn_about_caps(&cfg);
    let total = cfg.episodes;
    let mut trainer = match text(m, "init") {
        Some(path) => {
            let text = read_bounded(&path, "--init")?;
            let (file, policy) = AgentFile::from_json(&text)?;
            Trainer::from_agent(cfg, &file, policy)?
        }
        None => Trainer::new(cfg)?,
    };
    let mut keeper = match m.get_one::<String>("keep-best") {
        Some(_) => {
            let every = count(m, "keep-best", 0, 1, total as u64)?;
            let episodes = count(m, "validate-episodes", 20, 1, 10_000)?;
            let seed = value(m, "validate-seed")?.unwrap_or(DEFAULT_VALIDATION_SEED);
            Some(BestKeeper::new(every as u32, episodes as u32, seed)?)
        }
        None => {
            if m.get_one::<String>("validate-episodes").is_some()
                || m.get_one::<String>("validate-seed").is_some()
            {
                return Err(usage(
                    "--validate-episodes and --validate-seed need --keep-best E",
                ));
            }
            None
        }
    };
    if let (Some(k), Some(_)) = (keeper.as_mut(), text(m, "init")) {
        let p = k.validate(&trainer)?;
        eprintln!("validation of the --init agent: {}", scores(p));
    }
    let start = now_s();
    let trained = train_to_end(&mut trainer, keeper.as_mut(), |trainer, log, validation| {
        progress(log, trainer.history(), total, now_s() - start);
        if let Some(f) = log_file.as_mut() {
            writeln!(f, "{}", episode_line(log, trainer, now_s() - start)?)?;
            f.flush()?;
        }
        if let Some(p) = validation {
            eprintln!("\nvalidation after {} episodes: {}", p.episodes, scores(p));
            if let Some(f) = log_file.as_mut() {
                writeln!(f, "{}", validation_line(p, now_s() - start)?)?;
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

fn cmd_eval(m: &ArgMatches) -> Result<(), CliError> {
    let path: String = required(m, "agent")?;
    let text = read_bounded(&path, "--agent")?;
    let (file, policy) = AgentFile::from_json(&text)?;
    let cfg = EvalConfig {
        episodes: count(m, "episodes", 100, 1, u32::MAX as u64)? as u32,
        seed_start: value(m, "seed")?.unwrap_or(0),
        grass_terminates: !m.get_flag("no-grass-termination"),
        ..EvalConfig::default()
    };
    let mut driver = Driver::from_file(&file, policy);
    let report = evaluate(&mut driver, &cfg)?;
    if m.get_flag("per-episode") {
        for e in &report.per_episode {
            out!("{}", serde_json::to_string(e)?);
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
            "{} on {} unseen tracks: avg reward {:.0}, avg length {:.1} ticks, avg speed {:.1} m/s, gym score {:.1}, laps {:.0}%",
            file.config.method.name(),
            report.episodes,
            report.avg_reward,
            report.avg_length,
            report.avg_speed,
            report.avg_gym_score,
            report.laps_completed * 100.0
        );
    }
    Ok(())
}

fn cmd_plot(m: &ArgMatches) -> Result<(), CliError> {
    use ensemble_racer::report::runs::{read_validations, validation_charts};
    let logs: String = required(m, "logs")?;
    let out: String = required(m, "out")?;
    let paths: Vec<&str> = logs.split(',').filter(|p| !p.is_empty()).collect();
    let names: Vec<String> = match text(m, "names") {
        Some(n) => n.split(',').map(str::to_string).collect(),
        None => paths.iter().map(|p| p.to_string()).collect(),
    };
    if names.len() != paths.len() {
        return Err(usage(format!(
            "--names gives {} names for {} logs",
            names.len(),
            paths.len()
        )));
    }
    let mut runs = Vec::new();
    for (path, name) in paths.iter().zip(names) {
        let text = read_bounded(path, "--logs")?;
        let samples = read_validations(&text).map_err(|e| usage(format!("{path}: {e}")))?;
        if samples.is_empty() {
            return Err(usage(format!(
                "{path}: no validation lines (train with --keep-best and --log)"
            )));
        }
        runs.push((name, samples));
    }
    validation_charts(&runs)
        .save_png(Path::new(&out))
        .map_err(usage)?;
    eprintln!("wrote {out}");
    Ok(())
}

fn cmd_table5(m: &ArgMatches, args: &[String]) -> Result<(), CliError> {
    use ensemble_racer::report::table5::write_results;
    let seeds = count(m, "seeds", 3, 1, 1000)?;
    let extension_seeds = count(m, "extension-seeds", 1, 0, 1000)?;
    let episodes = count(
        m,
        "episodes",
        400,
        1,
        ensemble_racer::train::preset::MAX_EPISODES as u64 / 3,
    )? as u32;
    let eval = EvalConfig {
        episodes: count(m, "eval-episodes", 100, 1, 100_000)? as u32,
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

// ---------------------------------------------------------------------------------------------

/// A clap error as one line: what it says before its usage block, each quoted piece of the
/// input cut to an excerpt, so a huge argument is never echoed whole.
fn one_line(e: &clap::Error) -> String {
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
        "track" => cmd_track(m),
        "rollout" => cmd_rollout(m),
        "train" => cmd_train(m),
        "eval" => cmd_eval(m),
        "bench" => cmd_bench(m),
        "plot" => cmd_plot(m),
        "table5" => cmd_table5(m, &args[1..]),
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
