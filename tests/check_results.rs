//! `make check-results`: the published numbers recomputed from the committed data, no
//! training. docs/table5.md is rebuilt from `docs/runs/` and must be the committed text; the
//! Table V rows and verdicts docs/results.md quotes must be table5.md's; the laps headline of
//! the README and docs/results.md must be what `docs/bench/test-set/` gives, and results.md's
//! per-seed laps table the records' and evaluations' values; the README's Table V lengths must
//! be table5.md's.
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::report::stats;
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn read(path: &str) -> String {
    std::fs::read_to_string(format!("{ROOT}/{path}")).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The command docs/table5.md names as its own, run again into a scratch folder whose `runs/`
/// is the committed one.
fn rebuilt_table5() -> String {
    let committed = read("docs/table5.md");
    let command = committed
        .split('`')
        .nth(1)
        .expect("table5.md names its command")
        .to_string();
    let dir = std::env::temp_dir().join(format!("racer-check-results-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::os::unix::fs::symlink(format!("{ROOT}/docs/runs"), dir.join("runs")).unwrap();
    let mut args: Vec<String> = command
        .split_whitespace()
        .skip(2)
        .map(String::from)
        .collect();
    let out = args.iter().position(|a| a == "--out").expect("--out");
    args[out + 1] = dir.to_string_lossy().into_owned();
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_racer"))
        .arg("table5")
        .args(&args)
        .output()
        .expect("racer runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = std::fs::read_to_string(dir.join("table5.md")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    // The command line quotes the scratch folder where the committed one says docs.
    text.replace(&dir.to_string_lossy().into_owned(), "docs")
}

#[test]
fn table5_and_the_documents_that_quote_it_agree_with_the_committed_runs() {
    let committed = read("docs/table5.md");
    let rebuilt = rebuilt_table5();
    assert!(
        rebuilt == committed,
        "docs/table5.md differs from what docs/runs gives: rerun its command"
    );
    let results = read("docs/results.md");
    let rows = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| {
                l.starts_with("| ") && l.trim_end().ends_with(" s |") && !l.starts_with("| Method")
            })
            .filter(|l| !l.starts_with("| training seed"))
            .map(String::from)
            .collect()
    };
    assert_eq!(
        rows(&results),
        rows(&committed),
        "results.md's Table V rows"
    );
    for verdict in committed
        .lines()
        .filter(|l| l.starts_with("- ") && l.contains("vs the paper's"))
    {
        assert!(
            results.contains(verdict.trim_start_matches("- ")),
            "results.md lacks: {verdict}"
        );
    }
    // The README's lengths: "CNN 287.8 [266.6, 308.9]" is table5.md's length cell.
    let readme = read("README.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    for (label, short) in [
        ("CNN baseline", "CNN"),
        ("Sensor net baseline", "sensor"),
        ("Bootstrapping", "bootstrap"),
        ("Multistage training + bootstrapping", "multi-stage"),
        ("Ensemble + bootstrapping", "ensemble"),
    ] {
        let row = rows(&committed)
            .into_iter()
            .find(|r| r.starts_with(&format!("| {label} |")))
            .unwrap();
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        // "427.6 ± 309.9 [42.8, 812.4]" → "427.6 [42.8, 812.4]"
        let length = cells[6];
        let (mean, rest) = length.split_once(" ± ").unwrap();
        let interval = &rest[rest.find('[').unwrap()..];
        let quoted = format!("{short} {mean} {interval}");
        assert!(readme.contains(&quoted), "README lacks '{quoted}'");
    }
}

#[test]
fn the_laps_headline_is_what_the_test_set_evaluations_give() {
    let mut gym = Vec::new();
    let mut laps = Vec::new();
    let seeds = (0..)
        .take_while(|s| {
            std::path::Path::new(&format!("{ROOT}/docs/bench/test-set/laps-seed{s}.json")).exists()
        })
        .count();
    assert!(
        seeds >= 5,
        "{seeds} test-set evaluations of the laps recipe"
    );
    for seed in 0..seeds {
        let v: Value =
            serde_json::from_str(&read(&format!("docs/bench/test-set/laps-seed{seed}.json")))
                .unwrap();
        assert_eq!(v["episodes"], 100);
        gym.push(v["avg_gym_score"].as_f64().unwrap());
        laps.push(v["laps_completed"].as_f64().unwrap() * 100.0);
    }
    let (glo, ghi) = stats::t_interval(&gym);
    let (llo, lhi) = stats::t_interval(&laps);
    let readme = read("README.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let head = format!(
        "**{:.1}** gym points [{glo:.1}, {ghi:.1}] and completes **{:.0} %** of its laps [{llo:.0}, {lhi:.0}]",
        stats::mean(&gym),
        stats::mean(&laps)
    );
    assert!(readme.contains(&head), "README lacks '{head}'");
    let results = read("docs/results.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let quoted = format!(
        "gym score {:.1} (sample std {:.1}, Student-t 95 % interval {glo:.1}–{ghi:.1}), laps completed {:.1} % (std {:.1}, interval {llo:.1}–{lhi:.1})",
        stats::mean(&gym),
        stats::sample_sd(&gym),
        stats::mean(&laps),
        stats::sample_sd(&laps)
    );
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    // docs/results.md's per-seed table: the test-set evaluation, the record's wall time and
    // the kept agent's summary, each row rebuilt here.
    for seed in 0..seeds {
        let eval: Value =
            serde_json::from_str(&read(&format!("docs/bench/test-set/laps-seed{seed}.json")))
                .unwrap();
        let record: Value =
            serde_json::from_str(&read(&format!("docs/runs/laps-seed{seed}.json"))).unwrap();
        let agent: Value =
            serde_json::from_str(&read(&format!("docs/runs/laps-seed{seed}.agent.json"))).unwrap();
        let f = |v: &Value, key: &str| v[key].as_f64().unwrap();
        let summary = &agent["summary"];
        let row = format!(
            "| {seed} | {:.1} | {:.0} % | {:.1} | {:.1} | {:.0} s | {} | {} | {} |",
            f(&eval, "avg_gym_score"),
            f(&eval, "laps_completed") * 100.0,
            f(&eval, "avg_speed"),
            f(&eval, "avg_length"),
            f(&record, "train_s"),
            summary["episodes"],
            thousands(summary["steps"].as_u64().unwrap()),
            thousands(summary["updates"].as_u64().unwrap()),
        );
        assert!(
            results.contains(&row),
            "results.md lacks the laps row '{row}'"
        );
    }
}

/// `1234567` → `"1,234,567"`, as the documents print counts.
fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// `1180.4` → `"1,180"`: a rate as the documents print it, whole and grouped.
fn whole(x: f64) -> String {
    thousands(x.round() as u64)
}

#[test]
fn the_page_runs_are_what_bench_laps_wrote() {
    let flat = |path: &str| read(path).split_whitespace().collect::<Vec<_>>().join(" ");
    let (readme, results) = (flat("README.md"), flat("docs/results.md"));
    let five: Value = serde_json::from_str(&read("docs/bench/page-laps-5min.json")).unwrap();
    let two: Value =
        serde_json::from_str(&read("docs/bench/page-laps-2min-draw-every-episode.json")).unwrap();
    let f = |v: &Value, key: &str| v[key].as_f64().unwrap();
    let laps = format!("**{:.0} %**", f(&five, "laps_completed") * 100.0);
    let score = format!("gym score **{:.1}**", f(&five, "gym_score"));
    for quoted in [&laps, &score] {
        assert!(readme.contains(quoted.as_str()), "README lacks '{quoted}'");
    }
    for quoted in [
        laps.clone(),
        score.clone(),
        format!(
            "trained {} episodes of the recipe ({} env steps, {} updates)",
            five["episodes"],
            thousands(five["env_steps"].as_u64().unwrap()),
            thousands(five["updates"].as_u64().unwrap())
        ),
        format!("(mean length {:.1} ticks)", f(&five, "avg_length")),
        format!(
            "trained at {} updates/s, {:.2} × the in-page `benchLearn` rate of the same learner ({} updates/s",
            whole(f(&five, "worker_updates_per_s")),
            f(&five, "worker_over_bench"),
            whole(f(&five, "bench_laps_td3_updates_per_s"))
        ),
        format!(
            "the worker trained at {} updates/s against `benchLearn`'s {} in that run: {:.2}",
            whole(f(&two, "worker_updates_per_s")),
            whole(f(&two, "bench_laps_td3_updates_per_s")),
            f(&two, "worker_over_bench")
        ),
        format!(
            "{} cores of an {}",
            five["machine"]["cores"],
            five["machine"]["cpu"].as_str().unwrap()
        ),
    ] {
        assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    }
}

#[test]
fn the_speed_cap_section_is_the_test_set_and_its_tracks() {
    use ensemble_racer::agent::TEST_SET;
    use ensemble_racer::env::consts::FPS;
    use ensemble_racer::env::track::Track;
    let flat = |path: &str| read(path).split_whitespace().collect::<Vec<_>>().join(" ");
    let (readme, results) = (flat("README.md"), flat("docs/results.md"));
    let eval = |name: &str| -> Value {
        serde_json::from_str(&read(&format!("docs/bench/test-set/{name}.json"))).unwrap()
    };
    // The row's five agents evaluated as gym does, and their mean and interval.
    let scores: Vec<f64> = (0..5)
        .map(|s| {
            eval(&format!("ensemble-td3-lookahead-seed{s}"))["avg_gym_score"]
                .as_f64()
                .unwrap()
        })
        .collect();
    let (lo, hi) = stats::t_interval(&scores);
    let listed = scores.iter().map(|x| format!("{x:.1}")).collect::<Vec<_>>();
    let (last, first) = listed.split_last().unwrap();
    let quoted = format!(
        "score {} and {last} (mean {:.1}, Student-t 95 % interval {lo:.1}–{hi:.1})",
        first.join(", "),
        stats::mean(&scores)
    );
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    // The bound each cap sets over the test set's tracks.
    let lengths: Vec<f64> = (0..TEST_SET.episodes)
        .map(|i| Track::generate(TEST_SET.seed_start + i as u64).length_m())
        .collect();
    let (min, max) = lengths
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &l| (a.min(l), b.max(l)));
    let span = format!(
        "test set's tracks ({min:.0}–{max:.0} m, mean {:.0} m;",
        stats::mean(&lengths)
    );
    assert!(results.contains(&span), "results.md lacks '{span}'");
    let caps = [40.0, 50.0, 55.0, 56.0, 60.0, 65.0, 70.0];
    let bound = |v: f64| -> f64 {
        let per_track = lengths.iter().map(|&l| {
            let ticks = FPS * l / v;
            if ticks <= 1000.0 {
                1000.0 - 0.1 * ticks
            } else {
                1000.0 * (1000.0 / FPS) * v / l - 100.0
            }
        });
        per_track.sum::<f64>() / lengths.len() as f64
    };
    let row = caps
        .iter()
        .map(|&v| format!("{:.1}", bound(v)))
        .collect::<Vec<_>>()
        .join(" | ");
    let row = format!("| best possible mean gym score | {row} |");
    assert!(results.contains(&row), "results.md lacks '{row}'");
    // The gym-best agent, in results.md and in the README.
    let best = eval("gym-best");
    let score = best["avg_gym_score"].as_f64().unwrap();
    let quoted = format!(
        "scores **{score:.1}** on the test set with {:.0} % of its laps",
        best["laps_completed"].as_f64().unwrap() * 100.0
    );
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    let share = format!("{:.0} % of the 55 m/s bound", 100.0 * score / bound(55.0));
    assert!(results.contains(&share), "results.md lacks '{share}'");
    let quoted = format!("scores {score:.1} on the test set");
    assert!(readme.contains(&quoted), "README lacks '{quoted}'");
    let needs = format!(
        "at 55 m/s a score of 900 needs {:.1} % of the bound",
        100.0 * 900.0 / bound(55.0)
    );
    assert!(results.contains(&needs), "results.md lacks '{needs}'");
}

/// The lowest and highest of one field of a row's records' evaluations.
fn record_span(method: &str, seeds: u64, field: &str) -> (f64, f64) {
    (0..seeds)
        .map(|s| {
            let v: Value =
                serde_json::from_str(&read(&format!("docs/runs/{method}-seed{s}.json"))).unwrap();
            v["eval"][field].as_f64().unwrap()
        })
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
}

#[test]
fn the_per_seed_spans_results_md_quotes_are_the_records() {
    let results = read("docs/results.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let (lo, hi) = record_span("sensor", 10, "avg_length");
    let quoted = format!("the sensor baseline's seeds drive {lo:.1} to {hi:.1} ticks");
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    let (slo, shi) = record_span("cnn", 5, "avg_speed");
    let (llo, lhi) = record_span("cnn", 5, "avg_length");
    let quoted = format!("drive at {slo:.1}–{shi:.1} m/s for {llo:.1}–{lhi:.1} ticks (5 seeds)");
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
}

#[test]
fn the_job_costs_cluster_md_quotes_are_table5s_train_times() {
    let table5 = read("docs/table5.md");
    let train_time = |label: &str| -> String {
        let row = table5
            .lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("table5.md has no row {label}"));
        row.trim_end_matches(" |")
            .rsplit(" | ")
            .next()
            .unwrap()
            .to_string()
    };
    let quoted = format!(
        "from {} (bootstrap) to {} (CNN), {} for the laps row",
        train_time("Bootstrapping"),
        train_time("CNN baseline"),
        train_time("Laps recipe: TD3 + track features + progress reward (ours, not in the paper)")
    );
    let cluster = read("docs/cluster.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(cluster.contains(&quoted), "cluster.md lacks '{quoted}'");
}
