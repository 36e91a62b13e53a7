//! `racer`: the native command line of ensemble-racer. Thin: it parses arguments, calls the
//! library and prints JSON on stdout; progress and errors go to stderr; bad input exits 2.

use std::collections::BTreeMap;
use std::process::ExitCode;

use std::io::{BufRead, Write};

use ensemble_racer::env::track::Track;
use ensemble_racer::env::{Action, Env, EnvConfig};
use ensemble_racer::train::checkpoint::{
    train_to_end, BestKeeper, ValidationPoint, DEFAULT_VALIDATION_SEED,
};
use ensemble_racer::train::config::{config_from_json, excerpt, MAX_JSON_BYTES};
use ensemble_racer::train::stages::cap_warning;
use ensemble_racer::train::{
    evaluate, AgentFile, Driver, EpisodeLog, EvalConfig, Method, TrainConfig, Training,
};

const USAGE: &str = "usage: racer <command> [options]
commands:
  track    --seed S                      one track's summary as JSON
  rollout  --seed S [--actions FILE]     step one car through CSV actions (steer,gas,brake per line;
                                         stdin without --actions); one JSON object per step
  train    --method M --episodes N --seed S --out FILE [--config FILE] [--log FILE.jsonl] [--init AGENT]
           [--backbone ddpg|td3] [--ensemble-size K] [--ensemble-weights mean|learned]
           [--features paper|lookahead|track] [--speed-cap V] [--stage-switch E] [--track-seed T]
           [--keep-best E [--validate-episodes 20] [--validate-seed 1000000]]
                                         methods: sensor, bootstrap, multistage, ensemble, cnn,
                                         laps (ours: TD3, track features, progress reward);
                                         --keep-best: drive the validation tracks every E episodes
                                         (no grass termination) and write the best agent to --out
  eval     --agent FILE [--episodes 100] [--seed S] [--json] [--per-episode] [--no-grass-termination]
                                         --per-episode: one JSON line per episode first
  bench    env|learn [--json] [--seconds T]
  plot     --logs A.jsonl,B.jsonl --out F.png [--names a,b]
                                         validation gym score and laps against wall time of
                                         racer train --keep-best --log runs
  table5   [--seeds 3] [--extension-seeds 1] [--episodes 400] [--eval-episodes 100]
           [--methods a,b,..] [--out docs] [--threads 2] [--report-only]
                                         trains and evaluates every method, writes docs/table5.md;
                                         finished runs are cached in docs/runs/ and reused
";

/// A user error (usage or input): printed to stderr, exit code 2.
struct UsageError(String);

/// What a command ends with when it does not succeed: a usage or input error (exit 2) or a
/// run-time failure such as diverged training or a file that cannot be written (exit 1).
enum CliError {
    Usage(String),
    Failed(String),
}

impl From<UsageError> for CliError {
    fn from(e: UsageError) -> Self {
        CliError::Usage(e.0)
    }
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
            let name = args[i].strip_prefix("--").ok_or_else(|| {
                UsageError(format!("unexpected argument '{}'", excerpt(&args[i])))
            })?;
            if values.contains_key(name) {
                return Err(UsageError(format!("--{name} is given twice")));
            }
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

fn cmd_track(opts: &Options) -> Result<(), CliError> {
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

/// Parses one CSV action line `steer,gas,brake`; `line_no` is 1-based for the message.
fn parse_action(line: &str, line_no: usize) -> Result<Action, UsageError> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != 3 {
        return Err(UsageError(format!(
            "actions line {line_no}: expected 3 numbers steer,gas,brake, got {} fields: '{}'",
            fields.len(),
            excerpt(line)
        )));
    }
    let mut v = [0.0f64; 3];
    for (slot, (field, name)) in v
        .iter_mut()
        .zip(fields.iter().zip(["steer", "gas", "brake"]))
    {
        let x: f64 = field.parse().map_err(|_| {
            UsageError(format!(
                "actions line {line_no}: {name} '{}' is not a number",
                excerpt(field)
            ))
        })?;
        let (lo, hi) = if name == "steer" {
            (-1.0, 1.0)
        } else {
            (0.0, 1.0)
        };
        if !(lo..=hi).contains(&x) {
            return Err(UsageError(format!(
                "actions line {line_no}: {name} is {x}; it must be in [{lo}, {hi}]"
            )));
        }
        *slot = x;
    }
    Ok(Action {
        steer: v[0],
        gas: v[1],
        brake: v[2],
    })
}

fn cmd_rollout(opts: &Options) -> Result<(), CliError> {
    opts.only(&["seed", "actions"])?;
    let seed: u64 = opts.required("seed")?;
    let reader: Box<dyn BufRead> = match opts.str("actions") {
        Some(path) => Box::new(std::io::BufReader::new(
            std::fs::File::open(path).map_err(|e| UsageError(format!("--actions {path}: {e}")))?,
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
        let action = parse_action(&line, i + 1)?;
        if env.is_done() {
            eprintln!(
                "racer: the episode ended at step {step}; actions from line {} on are ignored",
                i + 1
            );
            break;
        }
        let outcome = env
            .step(&[action])
            .map_err(|e| UsageError(format!("actions line {}: {e}", i + 1)))?;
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
) -> Result<Option<String>, UsageError> {
    let mut buf = Vec::new();
    let inner: &mut dyn BufRead = &mut **reader;
    let read = std::io::Read::take(inner, MAX_ACTION_LINE as u64 + 1)
        .read_until(b'\n', &mut buf)
        .map_err(|e| UsageError(format!("reading actions: {e}")))?;
    if read == 0 {
        return Ok(None);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
    } else if buf.len() > MAX_ACTION_LINE {
        return Err(UsageError(format!(
            "actions line {line_no}: longer than {MAX_ACTION_LINE} bytes"
        )));
    }
    String::from_utf8(buf)
        .map(Some)
        .map_err(|_| UsageError(format!("actions line {line_no}: not UTF-8 text")))
}

/// Seconds since the first call, for the library's benchmark and progress clocks.
fn now_s() -> f64 {
    use std::sync::OnceLock;
    use std::time::Instant;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

fn cmd_bench(rest: &[String]) -> Result<(), CliError> {
    let (what, rest) = rest
        .split_first()
        .ok_or_else(|| UsageError("bench needs 'env' or 'learn'".into()))?;
    let opts = Options::parse(rest, &["json"])?;
    opts.only(&["json", "seconds"])?;
    let seconds: f64 = opts.get("seconds", 3.0)?;
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(CliError::Usage(format!(
            "--seconds must be > 0, got {seconds}"
        )));
    }
    let result = match what.as_str() {
        "env" => ensemble_racer::bench::bench_env(seconds, &now_s),
        "learn" => ensemble_racer::bench::bench_learn(seconds, &now_s)?,
        other => {
            return Err(CliError::Usage(format!(
                "unknown benchmark '{other}' (env or learn)"
            )))
        }
    };
    if opts.flag("json") {
        println!("{result}");
    } else {
        for (k, v) in result.as_object().into_iter().flatten() {
            println!("{k:<28} {v}");
        }
    }
    Ok(())
}

/// Overrides from the command line on top of a preset or config file.
fn train_config(opts: &Options) -> Result<TrainConfig, UsageError> {
    let method: Method = opts.required("method")?;
    let mut cfg = match opts.str("config") {
        // Fields the file leaves out come from the method's preset; unknown keys are refused.
        Some(path) => config_from_json(&read_bounded(path, "--config")?, Some(method))
            .map_err(|e| UsageError(format!("--config {path}: {e}")))?,
        None => TrainConfig::preset(method),
    };
    let episodes: i64 = opts.required("episodes")?;
    if episodes <= 0 || episodes > u32::MAX as i64 {
        return Err(UsageError(format!(
            "--episodes must be a positive count, got {episodes}"
        )));
    }
    cfg.episodes = episodes as u32;
    if cfg.method == Method::Multistage && opts.str("stage-switch").is_none() {
        cfg.stages.stage_switch = Some(cfg.episodes / 2);
    }
    cfg.seed = opts.required("seed")?;
    cfg.track_seed = opts.get("track-seed", cfg.seed.wrapping_add(1))?;
    if cfg.method == Method::Laps {
        for flag in ["ensemble-size", "ensemble-weights", "stage-switch"] {
            if opts.str(flag).is_some() {
                return Err(UsageError(format!(
                    "--method laps trains one TD3 learner in one stage: drop --{flag}"
                )));
            }
        }
    }
    cfg.policy.backbone = opts.get("backbone", cfg.policy.backbone)?;
    cfg.policy.ensemble_size = opts.get("ensemble-size", cfg.policy.ensemble_size)?;
    cfg.policy.ensemble_weights = opts.get("ensemble-weights", cfg.policy.ensemble_weights)?;
    cfg.features = opts.get("features", cfg.features)?;
    if let Some(v) = opts.str("speed-cap") {
        let cap: f64 = v
            .parse()
            .map_err(|e| UsageError(format!("--speed-cap '{v}': {e}")))?;
        cfg.stages.speed_cap = Some(cap);
    }
    if let Some(v) = opts.str("stage-switch") {
        let sw: u32 = v
            .parse()
            .map_err(|e| UsageError(format!("--stage-switch '{v}': {e}")))?;
        cfg.stages.stage_switch = Some(sw);
    }
    cfg.validate()?;
    Ok(cfg)
}

/// A note on stderr for each speed cap too slow to finish a lap of the first training track.
fn warn_about_caps(cfg: &TrainConfig) {
    let seed = ensemble_racer::train::trainer::train_track_seed(cfg.track_seed, 0);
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

/// Fills the fields of `value` that `defaults` has and `value` lacks, recursively.
/// The text of the file at `path`, refused past [`MAX_JSON_BYTES`] before it is read.
fn read_bounded(path: &str, flag: &str) -> Result<String, UsageError> {
    let len = std::fs::metadata(path)
        .map_err(|e| UsageError(format!("{flag} {path}: {e}")))?
        .len();
    if len > MAX_JSON_BYTES as u64 {
        return Err(UsageError(format!(
            "{flag} {path}: {len} bytes is longer than the {MAX_JSON_BYTES} bytes this reads"
        )));
    }
    std::fs::read_to_string(path).map_err(|e| UsageError(format!("{flag} {path}: {e}")))
}

/// One progress line on stderr: episode, last score, moving average, ETA.
fn progress(log: &EpisodeLog, history: &[EpisodeLog], total: u32, elapsed_s: f64) {
    // The 20 episodes up to this one (a chunk of steps may have ended several).
    let upto = (log.episode as usize + 1).min(history.len());
    let tail = &history[upto.saturating_sub(20)..upto];
    let avg_len = tail.iter().map(|l| l.length as f64).sum::<f64>() / tail.len().max(1) as f64;
    let avg_reward = tail.iter().map(|l| l.stage_reward).sum::<f64>() / tail.len().max(1) as f64;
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

fn cmd_train(opts: &Options) -> Result<(), CliError> {
    opts.only(&[
        "method",
        "episodes",
        "seed",
        "out",
        "config",
        "log",
        "backbone",
        "ensemble-size",
        "ensemble-weights",
        "features",
        "speed-cap",
        "stage-switch",
        "track-seed",
        "init",
        "keep-best",
        "validate-episodes",
        "validate-seed",
    ])?;
    let out_path: String = opts.required("out")?;
    let cfg = train_config(opts)?;
    warn_about_caps(&cfg);
    let mut log_file = match opts.str("log") {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| UsageError(format!("--log {path}: {e}")))?,
        )),
        None => None,
    };
    let total = cfg.episodes;
    let mut trainer = match opts.str("init") {
        Some(path) => {
            let text = read_bounded(path, "--init")?;
            let (file, policy) = AgentFile::from_json(&text)?;
            Training::from_agent(cfg, &file, policy)?
        }
        None => Training::new(cfg)?,
    };
    let mut keeper = match opts.str("keep-best") {
        Some(_) => {
            let every: i64 = opts.required("keep-best")?;
            let episodes: i64 = opts.get("validate-episodes", 20)?;
            if every <= 0 || every > total as i64 {
                return Err(CliError::Usage(format!(
                    "--keep-best must be 1..={total} episodes, got {every}"
                )));
            }
            if episodes <= 0 || episodes > 10_000 {
                return Err(CliError::Usage(format!(
                    "--validate-episodes must be 1..=10000, got {episodes}"
                )));
            }
            let seed = opts.get("validate-seed", DEFAULT_VALIDATION_SEED)?;
            Some(BestKeeper::new(every as u32, episodes as u32, seed)?)
        }
        None => {
            if opts.str("validate-episodes").is_some() || opts.str("validate-seed").is_some() {
                return Err(CliError::Usage(
                    "--validate-episodes and --validate-seed need --keep-best E".into(),
                ));
            }
            None
        }
    };
    if let (Some(k), Some(_)) = (keeper.as_mut(), opts.str("init")) {
        let p = k.validate(&trainer)?;
        eprintln!("validation of the --init agent: {}", scores(p));
    }
    let start = now_s();
    train_to_end(&mut trainer, keeper.as_mut(), |trainer, log, validation| {
        progress(log, trainer.history(), total, now_s() - start);
        if let Some(f) = log_file.as_mut() {
            // The episode's log plus where the run stood: env steps, updates, wall time.
            let mut line = serde_json::to_value(log)?;
            line["total_steps"] = trainer.total_steps().into();
            line["updates"] = trainer.updates().into();
            line["wall_s"] = (now_s() - start).into();
            writeln!(f, "{line}")?;
            f.flush()?;
        }
        if let Some(p) = validation {
            eprintln!("\nvalidation after {} episodes: {}", p.episodes, scores(p));
            if let Some(f) = log_file.as_mut() {
                let line = serde_json::json!({
                    "validation": p, "wall_s": now_s() - start,
                });
                writeln!(f, "{line}")?;
            }
        }
        Ok::<(), CliError>(())
    })?;
    eprintln!();
    if let Some(mut f) = log_file {
        f.flush()?;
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
    ensemble_racer::files::write_atomic(
        std::path::Path::new(&out_path),
        file.to_json()?.as_bytes(),
    )
    .map_err(|e| CliError::Failed(format!("--out {out_path}: {e}")))?;
    eprintln!(
        "trained {} episodes, {} steps, {} updates in {:.1}s → {out_path}",
        total,
        trainer.total_steps(),
        trainer.updates(),
        now_s() - start
    );
    Ok(())
}

fn cmd_eval(opts: &Options) -> Result<(), CliError> {
    opts.only(&[
        "agent",
        "episodes",
        "seed",
        "json",
        "per-episode",
        "no-grass-termination",
    ])?;
    let path: String = opts.required("agent")?;
    let text = read_bounded(&path, "--agent")?;
    let (file, policy) = AgentFile::from_json(&text)?;
    let episodes: i64 = opts.get("episodes", 100)?;
    if episodes <= 0 || episodes > u32::MAX as i64 {
        return Err(CliError::Usage(format!(
            "--episodes must be a positive count, got {episodes}"
        )));
    }
    let cfg = EvalConfig {
        episodes: episodes as u32,
        seed_start: opts.get("seed", 0)?,
        grass_terminates: !opts.flag("no-grass-termination"),
        ..EvalConfig::default()
    };
    let mut driver = Driver::from_file(&file, policy);
    let report = evaluate(&mut driver, &cfg)?;
    if opts.flag("per-episode") {
        for e in &report.per_episode {
            println!("{}", serde_json::to_string(e)?);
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
    if opts.flag("json") {
        println!("{summary}");
    } else {
        println!(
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

/// `racer plot --logs A.jsonl,B.jsonl --out F.png [--names a,b]`: the runs' validations against
/// wall time.
fn cmd_plot(opts: &Options) -> Result<(), CliError> {
    use ensemble_racer::report::runs::{read_validations, validation_charts};
    opts.only(&["logs", "names", "out"])?;
    let logs: String = opts.required("logs")?;
    let out: String = opts.required("out")?;
    let paths: Vec<&str> = logs.split(',').filter(|p| !p.is_empty()).collect();
    let names: Vec<String> = match opts.str("names") {
        Some(n) => n.split(',').map(str::to_string).collect(),
        None => paths.iter().map(|p| p.to_string()).collect(),
    };
    if names.len() != paths.len() {
        return Err(CliError::Usage(format!(
            "--names gives {} names for {} logs",
            names.len(),
            paths.len()
        )));
    }
    let mut runs = Vec::new();
    for (path, name) in paths.iter().zip(names) {
        let text =
            std::fs::read_to_string(path).map_err(|e| UsageError(format!("--logs {path}: {e}")))?;
        let samples = read_validations(&text).map_err(|e| UsageError(format!("{path}: {e}")))?;
        if samples.is_empty() {
            return Err(CliError::Usage(format!(
                "{path}: no validation lines (train with --keep-best and --log)"
            )));
        }
        runs.push((name, samples));
    }
    validation_charts(&runs)
        .save_png(std::path::Path::new(&out))
        .map_err(UsageError)?;
    eprintln!("wrote {out}");
    Ok(())
}

fn cmd_table5(opts: &Options, args: &[String]) -> Result<(), CliError> {
    use ensemble_racer::report::table5::{
        load_cached_run, save_run, train_and_evaluate, variants, write_results,
    };
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    opts.only(&[
        "seeds",
        "extension-seeds",
        "episodes",
        "eval-episodes",
        "methods",
        "out",
        "threads",
        "report-only",
    ])?;
    let seeds: u64 = opts.get("seeds", 3)?;
    let extension_seeds: u64 = opts.get("extension-seeds", 1)?;
    let report_only = opts.flag("report-only");
    let episodes: u32 = opts.get("episodes", 400)?;
    let eval_episodes: u32 = opts.get("eval-episodes", 100)?;
    let threads: usize = opts.get("threads", 2)?;
    if seeds == 0 || episodes == 0 || eval_episodes == 0 || threads == 0 {
        return Err(CliError::Usage(
            "--seeds, --episodes, --eval-episodes and --threads must be positive".into(),
        ));
    }
    let out_dir = std::path::PathBuf::from(opts.str("out").unwrap_or("docs"));
    let mut all = variants(episodes);
    if let Some(list) = opts.str("methods") {
        let wanted: Vec<&str> = list.split(',').map(str::trim).collect();
        if let Some(bad) = wanted.iter().find(|w| !all.iter().any(|v| v.key == **w)) {
            return Err(CliError::Usage(format!(
                "--methods: unknown '{bad}' (known: {})",
                all.iter()
                    .map(|v| v.key.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        all.retain(|v| wanted.contains(&v.key.as_str()));
    }
    let eval = EvalConfig {
        episodes: eval_episodes,
        ..EvalConfig::default()
    };
    // Paper rows get every seed; our extensions fewer (they are the slowest to train).
    let jobs: Vec<(usize, u64)> = (0..seeds)
        .flat_map(|s| (0..all.len()).map(move |v| (v, s)))
        .filter(|&(v, s)| all[v].paper.is_some() || s < extension_seeds)
        .collect();
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let start = now_s();
    std::thread::scope(|scope| {
        for _ in 0..threads.min(jobs.len()) {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::SeqCst);
                let Some(&(v, seed)) = jobs.get(j) else { break };
                let variant = &all[v];
                let cached = load_cached_run(&out_dir, variant, seed, &eval).unwrap_or_else(|why| {
                    eprintln!("racer: not reusing the cached run: {why}");
                    None
                });
                let run = match cached {
                    Some(r) => Ok(r),
                    None if report_only => continue,
                    None => {
                        let run = train_and_evaluate(variant, seed, &eval, &now_s);
                        if let Ok(r) = &run {
                            if let Err(e) = save_run(&out_dir, &variant.key, r) {
                                eprintln!("racer: could not cache {} seed {seed}: {e}", variant.key);
                            }
                        }
                        run
                    }
                };
                if let Ok(r) = &run {
                    eprintln!(
                        "[{:>6.0}s] {} seed {seed}: length {:.1}, reward {:.0}, speed {:.1}, gym {:.1} (trained in {:.0}s)",
                        now_s() - start,
                        variant.key,
                        r.eval.avg_length,
                        r.eval.avg_reward,
                        r.eval.avg_speed,
                        r.eval.avg_gym_score,
                        r.train_s
                    );
                }
                if let Ok(mut guard) = results.lock() {
                    guard.push((v, seed, run));
                }
            });
        }
    });
    let mut results = results
        .into_inner()
        .map_err(|_| UsageError("a worker thread panicked".into()))?;
    results.sort_by_key(|(v, s, _)| (*v, *s));
    let mut grouped = Vec::new();
    let mut failed = 0;
    for (i, variant) in all.iter().enumerate() {
        let mut runs = Vec::new();
        for (v, seed, run) in results.iter().filter(|(v, _, _)| *v == i) {
            match run {
                Ok(r) => runs.push(r.clone()),
                Err(e) => {
                    failed += 1;
                    eprintln!("racer: {} seed {seed} failed: {e}", all[*v].key);
                }
            }
        }
        if !runs.is_empty() {
            grouped.push((variant.clone(), runs));
        }
    }
    let command = format!("racer table5 {}", args.join(" "));
    write_results(&out_dir, &grouped, command.trim(), &eval).map_err(UsageError)?;
    eprintln!("wrote {}", out_dir.join("table5.md").display());
    if failed > 0 {
        // What succeeded is written; the failures make the run a failure (exit 1).
        eprintln!("racer: {failed} of {} runs failed", results.len());
        std::process::exit(1);
    }
    Ok(())
}

fn run(args: &[String]) -> Result<(), CliError> {
    let (command, rest) = args
        .split_first()
        .ok_or_else(|| UsageError("no command given".into()))?;
    match command.as_str() {
        "track" => cmd_track(&Options::parse(rest, &[])?),
        "rollout" => cmd_rollout(&Options::parse(rest, &[])?),
        "train" => cmd_train(&Options::parse(rest, &[])?),
        "eval" => cmd_eval(&Options::parse(
            rest,
            &["json", "per-episode", "no-grass-termination"],
        )?),
        "bench" => cmd_bench(rest),
        "table5" => cmd_table5(&Options::parse(rest, &["report-only"])?, rest),
        "plot" => cmd_plot(&Options::parse(rest, &[])?),
        "help" | "--help" | "-h" => {
            print!("{USAGE}");
            Ok(())
        }
        "--version" | "-V" => {
            println!("racer {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        other => Err(CliError::Usage(format!("unknown command '{other}'"))),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `racer <command> --help` (or -h) prints the usage whatever else is given.
    if args.len() > 1 && args[1..].iter().any(|a| a == "--help" || a == "-h") {
        print!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Usage(msg)) => {
            // One line, and where the usage is; never the whole input echoed back.
            eprintln!("racer: {msg} (racer --help for usage)");
            ExitCode::from(2)
        }
        Err(CliError::Failed(msg)) => {
            eprintln!("racer: {msg}");
            ExitCode::from(1)
        }
    }
}
