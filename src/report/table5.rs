//! `racer table5`: trains every method of the paper's Table V (and our extensions) over several
//! training seeds, evaluates each agent on the same unseen tracks, and writes docs/table5.md
//! with the paper's numbers beside ours, the learning curves (Fig. 8–10) and the state→action
//! panels (Fig. 4–7) as PNG images.

use std::fmt::Write as _;
use std::path::Path;

use super::{hstack, BinChart, Canvas, LineChart, Series, PALETTE};
use crate::train::agent::{Backbone, EnsembleWeights, Method};
use crate::train::checkpoint::{train_to_end, BestKeeper, DEFAULT_VALIDATION_SEED};
use crate::train::eval::Driver;
use crate::train::features::FeatureSet;
use crate::train::insight::{Binned, Insight};
use crate::train::{
    evaluate, EpisodeLog, EvalConfig, EvalReport, Policy, TrainConfig, TrainError, Training,
};

/// One row of the table: a method and its settings.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Short file-safe name (`sensor`, `ensemble-td3-lookahead`, …).
    pub key: String,
    /// The row label.
    pub label: String,
    /// The paper's row (reward, length, speed), if it has one.
    pub paper: Option<(f64, f64, f64)>,
    /// Training configuration (seed fields are overwritten per run).
    pub config: TrainConfig,
    /// Track seed of training seed S: `track_seed_base + S`.
    pub track_seed_base: u64,
    /// Keep the best agent on validation tracks (as `racer train --keep-best`), if set.
    pub keep_best: Option<KeepBest>,
}

/// `racer train --keep-best E --validate-episodes V --validate-seed S` as a table row's setting.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeepBest {
    /// Validate every this many episodes.
    pub every: u32,
    /// Validation tracks.
    pub episodes: u32,
    /// Seed of the first validation track.
    pub seed_start: u64,
}

/// The paper's five rows plus the §VII extensions and the laps recipe. `episodes` is the paper
/// rows' budget (400 by default); two rows scale it: the CNN, which trains ~20× slower per step,
/// gets 5/8 of it (250 at the default) and the laps recipe 5/2 (its 1000).
pub fn variants(episodes: u32) -> Vec<Variant> {
    let with = |m: Method| {
        let mut c = TrainConfig::preset(m);
        c.episodes = episodes;
        if m == Method::Multistage {
            c.stages.stage_switch = Some(episodes / 2);
        }
        c
    };
    let mut td3 = with(Method::Ensemble);
    td3.policy.backbone = Backbone::Td3;
    let mut learned = with(Method::Ensemble);
    learned.policy.ensemble_weights = EnsembleWeights::Learned;
    let mut td3_look = td3.clone();
    td3_look.features = FeatureSet::Lookahead;
    let row =
        |key: &str, label: &str, paper: Option<(f64, f64, f64)>, config: TrainConfig| Variant {
            key: key.into(),
            label: label.into(),
            paper,
            config,
            track_seed_base: 1000,
            keep_best: None,
        };
    // The laps recipe as docs/results.md trains it with `racer train --method laps --episodes
    // 1000 --seed S --keep-best 25`, with `racer train`'s track seed S + 1, so at the default
    // budget the table's runs are those agents.
    let mut laps = TrainConfig::preset(Method::Laps);
    laps.episodes = episodes.saturating_mul(5) / 2;
    vec![
        row(
            "cnn",
            "CNN baseline",
            Some((23313.0, 104.0, 25.6)),
            TrainConfig {
                episodes: (episodes.saturating_mul(5) / 8).max(1),
                ..with(Method::Cnn)
            },
        ),
        row(
            "sensor",
            "Sensor net baseline",
            Some((40593.0, 201.0, 35.0)),
            with(Method::Sensor),
        ),
        row(
            "bootstrap",
            "Bootstrapping",
            Some((42536.0, 220.0, 36.0)),
            with(Method::Bootstrap),
        ),
        row(
            "multistage",
            "Multistage training + bootstrapping",
            Some((50277.0, 306.0, 28.0)),
            with(Method::Multistage),
        ),
        row(
            "ensemble",
            "Ensemble + bootstrapping",
            Some((77162.0, 331.0, 28.0)),
            with(Method::Ensemble),
        ),
        row(
            "ensemble-td3",
            "Ensemble + bootstrapping, TD3 backbone (ours)",
            None,
            td3,
        ),
        row(
            "ensemble-learned",
            "Ensemble + bootstrapping, learned weights (ours)",
            None,
            learned,
        ),
        row(
            "ensemble-td3-lookahead",
            "Ensemble + TD3 + lookahead sensors (ours, not in the paper)",
            None,
            td3_look,
        ),
        Variant {
            track_seed_base: 1,
            keep_best: Some(KeepBest {
                every: 25,
                episodes: 20,
                seed_start: DEFAULT_VALIDATION_SEED,
            }),
            ..row(
                "laps",
                "Laps recipe: TD3 + track features + progress reward (ours, not in the paper)",
                None,
                laps,
            )
        },
    ]
}

/// One trained and evaluated agent.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Run {
    /// Training seed.
    pub seed: u64,
    /// Every training episode.
    pub history: Vec<EpisodeLog>,
    /// Evaluation on the unseen tracks.
    pub eval: EvalReport,
    /// Wall time of training, s.
    pub train_s: f64,
    /// The evaluation settings the run was evaluated with (runs cached before this field was
    /// recorded used the default: 100 tracks from seed 0 with grass termination).
    #[serde(default)]
    pub eval_config: EvalConfig,
    /// The validation the agent was kept by, if the row keeps the best (`None` in runs cached
    /// before this field was recorded: those rows kept none).
    #[serde(default)]
    pub keep_best: Option<KeepBest>,
    /// The trained agent file (JSON), so the best runs can be shipped as pretrained agents.
    #[serde(skip)]
    pub agent_json: String,
}

/// Trains `variant` with `seed` and evaluates it.
pub fn train_and_evaluate(
    variant: &Variant,
    seed: u64,
    eval: &EvalConfig,
    now: &dyn Fn() -> f64,
) -> Result<Run, TrainError> {
    let cfg = run_config(variant, seed);
    let start = now();
    let mut trainer = Training::new(cfg.clone())?;
    let mut keeper = match variant.keep_best {
        Some(k) => Some(BestKeeper::new(k.every, k.episodes, k.seed_start)?),
        None => None,
    };
    train_to_end(&mut trainer, keeper.as_mut(), |_, _, _| {
        Ok::<(), TrainError>(())
    })?;
    let train_s = now() - start;
    let (mut file, mut driver) = match keeper.as_ref().and_then(|k| k.best()) {
        Some((_, kept)) => {
            let policy = Policy::from_weights(&kept.weights)?;
            (kept.clone(), Driver::from_file(kept, policy))
        }
        None => (trainer.agent_file()?, trainer.driver()?),
    };
    let report = evaluate(&mut driver, eval)?;
    let mut summary_eval = report.clone();
    summary_eval.per_episode.clear();
    file.summary.evaluation = Some(summary_eval);
    Ok(Run {
        seed,
        history: trainer.history().to_vec(),
        eval: report,
        train_s,
        eval_config: eval.clone(),
        keep_best: variant.keep_best,
        agent_json: file.to_json()?,
    })
}

/// The training configuration `variant` resolves to for `seed`: what the cache must match.
pub fn run_config(variant: &Variant, seed: u64) -> TrainConfig {
    let mut cfg = variant.config.clone();
    cfg.seed = seed;
    cfg.track_seed = variant.track_seed_base + seed;
    cfg
}

/// Mean and sample standard deviation (n − 1; 0 for a single value).
fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len().max(1) as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt())
}

/// A 95 % percentile bootstrap interval of the mean of `xs`: 10,000 resamples of the seeds with
/// replacement, from a fixed generator (the same runs always print the same interval).
pub fn bootstrap_mean_interval(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = crate::rng::Rng::new(0x626f_6f74);
    let mut means: Vec<f64> = (0..10_000)
        .map(|_| {
            let sum: f64 = (0..xs.len())
                .map(|_| xs[(rng.next_u64() % xs.len() as u64) as usize])
                .sum();
            sum / xs.len() as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    (means[249], means[9_749])
}

/// "mean ± std [lo, hi]": sample std over seeds and the bootstrap interval of the mean.
fn cell(xs: &[f64], digits: usize) -> String {
    let (m, s) = mean_std(xs);
    let (lo, hi) = bootstrap_mean_interval(xs);
    format!("{m:.digits$} ± {s:.digits$} [{lo:.digits$}, {hi:.digits$}]")
}

/// A mean curve and its ±std band.
type Curve = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// Mean and ±std band of a per-episode quantity over runs, smoothed over `window` episodes.
fn curve(runs: &[Run], window: usize, f: &dyn Fn(&EpisodeLog) -> f64) -> Curve {
    let len = runs.iter().map(|r| r.history.len()).min().unwrap_or(0);
    let smoothed: Vec<Vec<f64>> = runs
        .iter()
        .map(|r| super::moving_average(&r.history[..len].iter().map(f).collect::<Vec<_>>(), window))
        .collect();
    let mut mean = Vec::with_capacity(len);
    let mut band = Vec::with_capacity(len);
    for i in 0..len {
        let col: Vec<f64> = smoothed.iter().map(|s| s[i]).collect();
        let (m, s) = mean_std(&col);
        mean.push((i as f64, m));
        band.push((i as f64, m - s, m + s));
    }
    (mean, band)
}

fn merged_insight(runs: &[Run]) -> Insight {
    let mut all = Insight::default();
    for r in runs {
        all.merge(&r.eval.insight);
    }
    all
}

fn bin_series(b: &Binned, name: &str, color: [u8; 3]) -> Series {
    let points = b
        .means()
        .iter()
        .enumerate()
        .map(|(i, m)| (b.centre(i), m.unwrap_or(f64::NAN)))
        .collect();
    Series::new(name, points, color)
}

/// The three Fig. 4 panels of one variant.
pub fn insight_panels(insight: &Insight, title: &str) -> Canvas {
    let panel = |b: &Binned, t: &str, x: &str, y: &str, c: [u8; 3]| {
        let mut chart = BinChart::new(format!("{title}: {t}"), x, y);
        chart.series.push(bin_series(b, y, c));
        chart.render(440, 360)
    };
    hstack(&[
        panel(
            &insight.speed_vs_gas,
            "speed vs gas/brake",
            "speed (m/s)",
            "gas(+)/brake(-)",
            PALETTE[0],
        ),
        panel(
            &insight.angle_vs_steer,
            "angle vs steer",
            "angle difference (rad)",
            "steer",
            PALETTE[1],
        ),
        panel(
            &insight.margin_vs_steer,
            "margin vs steer",
            "right - left (m)",
            "steer",
            PALETTE[2],
        ),
    ])
}

/// Writes docs/table5.md and its images under `out_dir` (e.g. `docs`).
pub fn write_results(
    out_dir: &Path,
    results: &[(Variant, Vec<Run>)],
    command: &str,
    eval: &EvalConfig,
) -> Result<(), String> {
    let img = out_dir.join("img");
    std::fs::create_dir_all(&img).map_err(|e| format!("{}: {e}", img.display()))?;
    let mut md = String::new();
    let _ = writeln!(md, "# Table V: every method over its training seeds\n");
    let _ = writeln!(
        md,
        "Generated by `{command}` from the runs cached in `runs/` beside this file; a run missing \
         there is trained first (same seeds ⇒ same numbers), so rerunning the command reproduces \
         every number. Train times are each run's own wall time. \
         [results.md](results.md) discusses these numbers.\n"
    );
    let _ =
        writeln!(
        md,
        "Each method is trained once per training seed (episodes per run in the table), then evaluated \
         without exploration noise on the same {} unseen tracks (seeds {}..{}; training tracks \
         never overlap them), with the paper's grass termination{}. \"Reward\" is the sum of the \
         paper's f1 over an episode (the paper's metric; note that the literal f1 pays \
         5·speed every tick, so it mostly measures distance driven), \"length\" the ticks until \
         crash or the 1000-tick limit, \"gym score\" the unshaped CarRacing return. Cells are \
         mean ± sample std (n − 1) over training seeds, then the 95 % bootstrap interval of the \
         mean in brackets.\n",
        eval.episodes,
        eval.seed_start,
        eval.seed_start + eval.episodes as u64,
        if eval.grass_terminates { "" } else { " switched off" }
    );
    let _ = writeln!(
        md,
        "| Method | Paper reward | Paper length | Paper speed | Our reward | Our length | Our speed (m/s) | Gym score | Laps completed | Seeds | Episodes | Train time / seed |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (v, runs) in results {
        let get =
            |f: &dyn Fn(&EvalReport) -> f64| runs.iter().map(|r| f(&r.eval)).collect::<Vec<_>>();
        let (p_r, p_l, p_s) = v
            .paper
            .map_or(("—".into(), "—".into(), "—".into()), |(r, l, s)| {
                (format!("{r:.0}"), format!("{l:.0}"), format!("{s}"))
            });
        let _ = writeln!(
            md,
            "| {} | {p_r} | {p_l} | {p_s} | {} | {} | {} | {} | {} | {} | {} | {:.0} s |",
            v.label,
            cell(&get(&|e| e.avg_reward), 0),
            cell(&get(&|e| e.avg_length), 1),
            cell(&get(&|e| e.avg_speed), 1),
            cell(&get(&|e| e.avg_gym_score), 1),
            cell(&get(&|e| e.laps_completed * 100.0), 0) + " %",
            runs.len(),
            runs.first().map_or(0, |r| r.history.len()),
            mean_std(&runs.iter().map(|r| r.train_s).collect::<Vec<_>>()).0,
        );
    }
    let _ = writeln!(
        md,
        "\nReading the numbers: episode length only counts ticks before a crash, so a slow, careful \
         car scores well on it (and on the f1 sum, which pays every tick); the speed and the gym score \
         (which pays for new tiles and charges 0.1 per tick) show how far and how fast it got.\n"
    );
    // Does the paper's ordering (by episode length) hold?
    let paper_rows: Vec<(&Variant, f64)> = results
        .iter()
        .filter(|(v, _)| v.paper.is_some())
        .map(|(v, runs)| {
            (
                v,
                mean_std(&runs.iter().map(|r| r.eval.avg_length).collect::<Vec<_>>()).0,
            )
        })
        .collect();
    let mut by_paper = paper_rows.clone();
    by_paper.sort_by(|a, b| {
        a.0.paper
            .map(|p| p.1)
            .partial_cmp(&b.0.paper.map(|p| p.1))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut by_ours = paper_rows.clone();
    by_ours.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal));
    let names = |rows: &[(&Variant, f64)]| {
        rows.iter()
            .map(|(v, _)| v.key.clone())
            .collect::<Vec<_>>()
            .join(" < ")
    };
    let _ = writeln!(md, "## Does the paper's ordering hold?\n");
    let _ = writeln!(md, "- Paper, by episode length: {}", names(&by_paper));
    let _ = writeln!(md, "- Ours, by episode length: {}", names(&by_ours));
    let _ = writeln!(
        md,
        "- {}\n",
        if names(&by_paper) == names(&by_ours) {
            "The ordering holds in our runs."
        } else {
            "The ordering does **not** hold in our runs (see the table for the numbers)."
        }
    );
    for (v, runs) in results {
        if let Some((_, l, _)) = v.paper {
            let lengths: Vec<f64> = runs.iter().map(|r| r.eval.avg_length).collect();
            let ours = mean_std(&lengths).0;
            let (lo, hi) = bootstrap_mean_interval(&lengths);
            let verdict = if lo > l {
                "beats the paper's row: the whole interval of the mean is above it".to_string()
            } else if ours > l {
                format!(
                    "above the paper's row in the mean, but the interval [{lo:.1}, {hi:.1}] \
                     contains it: not a clear win"
                )
            } else {
                "**misses** the paper's row".to_string()
            };
            let _ = writeln!(
                md,
                "- {}: length {ours:.1} vs the paper's {l:.0} ({} seeds) — {verdict}",
                v.label,
                runs.len()
            );
        }
    }
    let _ = writeln!(md, "\n## Learning curves (Fig. 8–10)\n");
    let _ = writeln!(
        md,
        "Training-episode stage reward and episode length, 20-episode moving average, mean ± std over seeds. \
         Multistage switches to f2 half-way, so its reward curve changes scale there.\n"
    );
    let mut reward_chart = LineChart::new(
        "Training reward per episode (stage reward)",
        "episode",
        "stage reward",
    );
    let mut length_chart = LineChart::new("Training episode length", "episode", "ticks");
    for (i, (v, runs)) in results.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        let (m, b) = curve(runs, 20, &|l| l.stage_reward);
        reward_chart
            .series
            .push(Series::new(v.key.clone(), m, c).with_band(b));
        let (m, b) = curve(runs, 20, &|l| l.length as f64);
        length_chart
            .series
            .push(Series::new(v.key.clone(), m, c).with_band(b));
    }
    reward_chart
        .render(1000, 520)
        .save_png(&img.join("learning_reward.png"))?;
    length_chart
        .render(1000, 520)
        .save_png(&img.join("learning_length.png"))?;
    let _ = writeln!(md, "![training reward](img/learning_reward.png)\n");
    let _ = writeln!(md, "![training episode length](img/learning_length.png)\n");
    let _ = writeln!(md, "## State → action (Fig. 4–7)\n");
    let _ = writeln!(
        md,
        "Mean action per state bin over every evaluation tick of every seed: speed → gas/brake axis \
         (+1 full gas, −1 full brake, before the speed cap cuts gas), angle difference → steer \
         (+1 = right), margin = distance_to_right − distance_to_left → steer.\n"
    );
    for (v, runs) in results {
        let name = format!("insight_{}.png", v.key);
        insight_panels(&merged_insight(runs), &v.key).save_png(&img.join(&name))?;
        let _ = writeln!(md, "### {}\n\n![{}](img/{name})\n", v.label, v.key);
    }
    let _ = writeln!(md, "## Termination causes (all seeds)\n");
    for (v, runs) in results {
        let mut t = std::collections::BTreeMap::new();
        for r in runs {
            for (k, n) in &r.eval.terminations {
                *t.entry(k.clone()).or_insert(0) += n;
            }
        }
        let _ = writeln!(md, "- {}: {:?}", v.label, t);
    }
    let path = out_dir.join("table5.md");
    crate::files::write_atomic(&path, md.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// Where a run's cached result lives: `<out>/runs/<key>-seed<S>.json` (and `.agent.json`).
pub fn run_cache_path(out_dir: &Path, key: &str, seed: u64) -> std::path::PathBuf {
    out_dir.join("runs").join(format!("{key}-seed{seed}.json"))
}

/// A cached run of `variant` with `seed`, if an earlier `racer table5` saved one that was
/// trained with exactly the configuration this run would use (its agent file's config, read
/// with this build's agent format), and evaluated with `eval`. Otherwise `Err` says why the
/// entry is not used (`Ok(None)`: there is none).
pub fn load_cached_run(
    out_dir: &Path,
    variant: &Variant,
    seed: u64,
    eval: &EvalConfig,
) -> Result<Option<Run>, String> {
    let path = run_cache_path(out_dir, &variant.key, seed);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let stale = |why: String| Err(format!("{}: {why}", path.display()));
    let mut run: Run = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => return stale(format!("unreadable ({e})")),
    };
    let agent_path = path.with_extension("agent.json");
    let agent_json = match std::fs::read_to_string(&agent_path) {
        Ok(t) => t,
        Err(e) => return stale(format!("its agent file {}: {e}", agent_path.display())),
    };
    let file = match crate::train::AgentFile::from_json(&agent_json) {
        Ok((f, _)) => f,
        Err(e) => return stale(format!("its agent file: {e}")),
    };
    let want = run_config(variant, seed);
    if file.config != want {
        return stale("trained with another configuration".into());
    }
    if run.eval_config != *eval {
        return stale("evaluated with other settings".into());
    }
    if run.keep_best != variant.keep_best {
        return stale("kept by another validation".into());
    }
    run.agent_json = agent_json;
    Ok(Some(run))
}

/// Saves a run (result and agent file) so an interrupted `racer table5` resumes where it was.
pub fn save_run(out_dir: &Path, key: &str, run: &Run) -> Result<(), String> {
    let path = run_cache_path(out_dir, key, run.seed);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let json = serde_json::to_string(run).map_err(|e| e.to_string())?;
    // The agent first: a run record is only ever beside a whole agent file.
    let agent = path.with_extension("agent.json");
    crate::files::write_atomic(&agent, run.agent_json.as_bytes())
        .map_err(|e| format!("{}: {e}", agent.display()))?;
    crate::files::write_atomic(&path, json.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}
