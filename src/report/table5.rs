//! docs/table5.md from finished runs (see [`crate::experiment`], which trains them): the paper's
//! numbers beside ours with their spread, the verdict on the paper's ordering, the learning
//! curves (Fig. 8–10) and the state→action panels (Fig. 4–7) as PNG images.

use std::fmt::Write as _;
use std::path::Path;

use super::{hstack, stats, BinChart, Canvas, LineChart, Series, PALETTE};
use crate::agent::eval::EvalEpisode;
use crate::agent::insight::{Binned, Insight};
use crate::agent::{EvalConfig, EvalReport};
use crate::experiment::{Run, Variant};
use crate::train::EpisodeLog;

/// Mean and sample standard deviation (n − 1; 0 for a single value).
fn mean_std(xs: &[f64]) -> (f64, f64) {
    (stats::mean(xs), stats::sample_sd(xs))
}

/// "mean ± std [lo, hi]": sample std over seeds and the Student-t 95 % interval of the mean
/// ("—" for the interval of a single seed).
fn cell(xs: &[f64], digits: usize) -> String {
    let (m, s) = mean_std(xs);
    let (lo, hi) = stats::t_interval(xs);
    if lo.is_nan() {
        return format!("{m:.digits$} (one seed)");
    }
    format!("{m:.digits$} ± {s:.digits$} [{lo:.digits$}, {hi:.digits$}]")
}

/// `f` of every evaluation episode of every run: `[seed][track]`, the runs cut to the fewest
/// episodes any of them has, so every seed scores the same tracks.
fn score_matrix(runs: &[Run], f: &dyn Fn(&EvalEpisode) -> f64) -> Vec<Vec<f64>> {
    let tracks = runs
        .iter()
        .map(|r| r.eval.per_episode.len())
        .min()
        .unwrap_or(0);
    runs.iter()
        .map(|r| r.eval.per_episode[..tracks].iter().map(f).collect())
        .collect()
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
    write_intro(&mut md, command, eval);
    write_table(&mut md, results);
    write_seeds(&mut md, results);
    write_ordering(&mut md, results);
    write_curves(&mut md, results, &img)?;
    write_insights(&mut md, results, &img)?;
    write_terminations(&mut md, results);
    let path = out_dir.join("table5.md");
    crate::files::write_atomic(&path, md.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// The file [`write_test_set_results`] writes beside table5.md.
pub const TEST_SET_REPORT: &str = "table5-test-set.md";

/// Writes the test-set report under `out_dir`: the same agents as table5.md, evaluated under
/// `eval` on the test set, with the same statistics (the learning curves and state → action
/// panels are table5.md's: they do not depend on the evaluation tracks).
pub fn write_test_set_results(
    out_dir: &Path,
    results: &[(Variant, Vec<Run>)],
    command: &str,
    eval: &EvalConfig,
) -> Result<(), String> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Table V on the test set
"
    );
    let _ =
        writeln!(
        md,
        "Generated by `{command}`: every agent of [table5.md](table5.md), unchanged, evaluated \
         again without exploration noise on the test set, the {} tracks with seeds {}..{} that no \
         development touched (no default, variant or agent was chosen on them), with the paper's \
         grass termination{}. Cells are mean ± sample std (n − 1) over training seeds, then the \
         Student-t 95 % interval of the mean in brackets.\n",
        eval.episodes,
        eval.seed_start,
        eval.seed_start + eval.episodes as u64,
        if eval.grass_terminates { "" } else { " switched off" }
    );
    write_table(&mut md, results);
    write_seeds(&mut md, results);
    write_ordering(&mut md, results);
    write_terminations(&mut md, results);
    let path = out_dir.join(TEST_SET_REPORT);
    crate::files::write_atomic(&path, md.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// The heading and how the numbers were made: the command, the runs' cache, the test tracks.
fn write_intro(md: &mut String, command: &str, eval: &EvalConfig) {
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
         without exploration noise on the same {} evaluation tracks (seeds {}..{}; no training \
         track is among them), with the paper's grass termination{}. \"Reward\" is the sum of the \
         paper's f1 over an episode (the paper's metric; note that the literal f1 pays \
         5·speed every tick, so it mostly measures distance driven), \"length\" the ticks until \
         crash or the 1000-tick limit, \"gym score\" the unshaped CarRacing return. Cells are \
         mean ± sample std (n − 1) over training seeds, then the Student-t 95 % interval of the \
         mean over those seeds in brackets (with 3 or 5 seeds it is wide: t₀.₉₇₅ is 4.30 and \
         2.78). The per-seed values, the interquartile mean and the probability of improvement \
         follow the table.\n",
        eval.episodes,
        eval.seed_start,
        eval.seed_start + eval.episodes as u64,
        if eval.grass_terminates { "" } else { " switched off" }
    );
}

/// Table V itself, one row per method beside the paper's, and how to read it.
fn write_table(md: &mut String, results: &[(Variant, Vec<Run>)]) {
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
}

/// Whether the paper's ordering by episode length holds, and each paper row beaten or missed.
fn write_ordering(md: &mut String, results: &[(Variant, Vec<Run>)]) {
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
            let (lo, hi) = stats::t_interval(&lengths);
            let n = runs.len();
            let verdict = if lo > l {
                "beats the paper's row: the whole Student-t 95 % interval of the mean is above it"
                    .to_string()
            } else if hi < l {
                "**misses** the paper's row: the whole interval is below it".to_string()
            } else if lo.is_nan() {
                "one seed: no interval, so no verdict".to_string()
            } else {
                format!(
                    "not distinguishable from the paper's row with {n} seeds: the interval \
                     [{lo:.1}, {hi:.1}] contains it"
                )
            };
            let _ = writeln!(
                md,
                "- {}: length {ours:.1} vs the paper's {l:.0} ({} seeds) — {verdict}",
                v.label,
                runs.len()
            );
        }
    }
}

/// The key of the row the others are compared with (the paper's sensor-net baseline).
const BASELINE: &str = "sensor";

/// Per-seed values, the IQM with its stratified bootstrap interval, and the probability that
/// each row improves on the baseline, all on the gym score of every evaluation track.
fn write_seeds(md: &mut String, results: &[(Variant, Vec<Run>)]) {
    let _ = writeln!(
        md,
        "## Per seed, interquartile mean and probability of improvement
"
    );
    let _ = writeln!(
        md,
        "As Agarwal et al. recommend for few seeds (\"Deep RL at the Edge of the Statistical \
         Precipice\", NeurIPS 2021): each seed's evaluation mean; the interquartile mean (IQM) of \
         every seed × track gym score with its 95 % stratified bootstrap interval (tracks are the \
         strata, seeds are resampled within each, {} resamples); and the probability that a run of \
         the row scores above a run of the sensor baseline on a track (0.5 = no difference), with \
         its 95 % stratified bootstrap interval. The paper reports one number per row, so against \
         the paper only the Student-t interval above applies.\n",
        stats::BOOTSTRAP_RESAMPLES
    );
    let _ = writeln!(
        md,
        "| Method | Gym score per seed | IQM gym score [95 %] | Length per seed | P(above the sensor baseline) [95 %] |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    let baseline = results
        .iter()
        .find(|(v, _)| v.key == BASELINE)
        .map(|(_, runs)| score_matrix(runs, &|e| e.gym_score));
    let list = |xs: Vec<f64>, digits: usize| {
        xs.iter()
            .map(|x| format!("{x:.digits$}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (v, runs) in results {
        let scores = score_matrix(runs, &|e| e.gym_score);
        let (iqm, (lo, hi)) = stats::iqm_interval(&scores);
        let improvement = match &baseline {
            Some(b)
                if v.key != BASELINE && b.first().map(Vec::len) == scores.first().map(Vec::len) =>
            {
                let (p, (plo, phi)) = stats::improvement_interval(&scores, b);
                format!("{p:.2} [{plo:.2}, {phi:.2}]")
            }
            _ => "—".into(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {iqm:.1} [{lo:.1}, {hi:.1}] | {} | {improvement} |",
            v.label,
            list(runs.iter().map(|r| r.eval.avg_gym_score).collect(), 1),
            list(runs.iter().map(|r| r.eval.avg_length).collect(), 1),
        );
    }
    let _ = writeln!(md);
}

/// The learning curves (Fig. 8–10), drawn into `img`.
fn write_curves(
    md: &mut String,
    results: &[(Variant, Vec<Run>)],
    img: &Path,
) -> Result<(), String> {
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
    Ok(())
}

/// The state → action panels (Fig. 4–7) of each method, drawn into `img`.
fn write_insights(
    md: &mut String,
    results: &[(Variant, Vec<Run>)],
    img: &Path,
) -> Result<(), String> {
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
    Ok(())
}

/// How the evaluation episodes ended, per method over all its seeds.
fn write_terminations(md: &mut String, results: &[(Variant, Vec<Run>)]) {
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
}
