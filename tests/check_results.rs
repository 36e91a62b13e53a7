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

/// A document with every run of whitespace made one space, so a quote may span its line breaks.
fn flat(path: &str) -> String {
    read(path).split_whitespace().collect::<Vec<_>>().join(" ")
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
    let readme = flat("README.md");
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
    let readme = flat("README.md");
    let head = format!(
        "**{:.1}** gym points [{glo:.1}, {ghi:.1}] and completes **{:.0} %** of its laps [{llo:.0}, {lhi:.0}]",
        stats::mean(&gym),
        stats::mean(&laps)
    );
    assert!(readme.contains(&head), "README lacks '{head}'");
    let results = flat("docs/results.md");
    let quoted = format!(
        "gym score {:.1} (sample std {:.1}, Student-t 95 % interval {glo:.1}–{ghi:.1}), laps completed {:.1} % (std {:.1}, interval {llo:.1}–{lhi:.1})",
        stats::mean(&gym),
        stats::sample_sd(&gym),
        stats::mean(&laps),
        stats::sample_sd(&laps)
    );
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    // The bullets under the table: the seeds below 900 or 90 %, the speeds, the endings.
    let below: Vec<usize> = (0..seeds)
        .filter(|&s| gym[s] <= 900.0 || laps[s] < 90.0)
        .collect();
    assert_eq!(
        below,
        [6],
        "the seeds below 900 or 90 % are not the one results.md names"
    );
    let quoted = format!("seed 6 scores {:.1} with {:.0} % of laps", gym[6], laps[6]);
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    let mut speeds = Vec::new();
    for seed in 0..seeds {
        let v: Value =
            serde_json::from_str(&read(&format!("docs/bench/test-set/laps-seed{seed}.json")))
                .unwrap();
        speeds.push(v["avg_speed"].as_f64().unwrap());
        for ending in v["terminations"].as_object().unwrap().keys() {
            assert!(
                ["AllTilesVisited", "TimeLimit"].contains(&ending.as_str()),
                "seed {seed} has {ending} endings: results.md says the misses run to the limit"
            );
        }
    }
    let (slo, shi) = speeds
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
    let quoted = format!("driven at {:.0}–{:.0} m/s on average", slo, shi);
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    // The logs of seeds 0–2 took longer than their records, as results.md says.
    for seed in 0..3 {
        let log = read(&format!("docs/runs/laps-seed{seed}.log.jsonl"));
        let last: Value = serde_json::from_str(log.lines().last().unwrap()).unwrap();
        let record: Value =
            serde_json::from_str(&read(&format!("docs/runs/laps-seed{seed}.json"))).unwrap();
        assert!(last["wall_s"].as_f64().unwrap() > record["train_s"].as_f64().unwrap());
    }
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
    let (readme, results) = (flat("README.md"), flat("docs/results.md"));
    let five: Value = serde_json::from_str(&read("docs/bench/page-laps-5min.json")).unwrap();
    let two: Value =
        serde_json::from_str(&read("docs/bench/page-laps-2min-draw-every-episode.json")).unwrap();
    let f = |v: &Value, key: &str| v[key].as_f64().unwrap();
    let laps = format!("**{:.0} %**", f(&five, "laps_completed") * 100.0);
    let score = format!("gym score **{:.1}**", f(&five, "gym_score"));
    let machine = format!(
        "{} cores of an {}",
        five["machine"]["cores"],
        five["machine"]["cpu"].as_str().unwrap()
    );
    for quoted in [&laps, &score, &machine] {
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
    let results = flat("docs/results.md");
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
    let cluster = flat("docs/cluster.md");
    assert!(cluster.contains(&quoted), "cluster.md lacks '{quoted}'");
}

/// A tuning.md row: length, f1 reward, speed and gym score of one evaluation.
fn tuning_row(label: &str, eval: &Value) -> String {
    let f = |key: &str| eval[key].as_f64().unwrap();
    format!(
        "| {label} | {:.1} | {} | {:.1} | {:.1} |",
        f("avg_length"),
        thousands(f("avg_reward").round() as u64),
        f("avg_speed"),
        f("avg_gym_score")
    )
}

#[test]
fn tuning_md_is_make_tunings_runs_and_the_cnn_records() {
    let tuning = read("docs/tuning.md");
    let bench = |name: &str| -> Value {
        serde_json::from_str(&read(&format!("docs/bench/tuning/{name}.json"))).unwrap()
    };
    let mut rows: Vec<(String, Value)> = [
        ("Lillicrap defaults (τ 0.001)", "lillicrap-tau"),
        ("τ 0.005 (the default)", "default"),
        ("τ 0.005, 2 updates per step", "two-updates"),
        ("τ 0.005, f1 with angle_difference", "f1-angle-difference"),
        ("0 (plain DDPG, 60 episodes)", "cnn-no-penalty"),
    ]
    .into_iter()
    .map(|(label, name)| (label.to_string(), bench(name)))
    .collect();
    for seed in 0..5 {
        let record: Value =
            serde_json::from_str(&read(&format!("docs/runs/cnn-seed{seed}.json"))).unwrap();
        assert_eq!(record["config"]["pixels"]["pre_tanh_l2"], 1.0);
        rows.push((format!("1.0, seed {seed}"), record["eval"].clone()));
    }
    for (label, eval) in &rows {
        let row = tuning_row(label, eval);
        assert!(tuning.lines().any(|l| l == row), "tuning.md lacks '{row}'");
    }
    // The Makefile's runs are the ones the text names.
    let makefile = read("Makefile");
    for (name, episodes, tracks) in [("default", 400, 50), ("cnn-no-penalty", 60, 100)] {
        let eval = bench(name);
        assert_eq!(eval["episodes"], tracks, "{name}'s evaluation tracks");
        let method = if name.starts_with("cnn") {
            "cnn"
        } else {
            "sensor"
        };
        assert!(
            makefile.contains(&format!("'{name}|{method}|{episodes}|")),
            "the Makefile's tuning run {name}"
        );
    }
}

#[test]
fn the_sb3_comparison_is_what_docs_bench_sb3_gives() {
    // One row per side and seed of docs/results.md's SB3 table, recomputed from the committed
    // outputs of `make sb3-compare` (docs/bench/sb3/seedS/), and the means with their Student-t
    // 95 % intervals that results.md and the README quote.
    fn json(path: &str) -> Value {
        serde_json::from_str(&read(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
    }
    struct Side {
        gym: Vec<f64>,
        laps: Vec<f64>,
    }
    let seeds = (0..)
        .take_while(|s| {
            std::path::Path::new(&format!("{ROOT}/docs/bench/sb3/seed{s}/eval.json")).exists()
        })
        .count();
    assert_eq!(seeds, 5, "SB3 comparison seeds in docs/bench/sb3");
    let mut rows = Vec::new();
    let (mut ours, mut sb3) = (
        Side {
            gym: vec![],
            laps: vec![],
        },
        Side {
            gym: vec![],
            laps: vec![],
        },
    );
    let tail = |e: &Value| {
        format!(
            "{:.1} | {:.1} | {:.1} | {:.0} % |",
            e["avg_length"].as_f64().unwrap(),
            e["avg_speed"].as_f64().unwrap(),
            e["avg_gym_score"].as_f64().unwrap(),
            e["laps_completed"].as_f64().unwrap() * 100.0
        )
    };
    for seed in 0..seeds {
        let dir = format!("docs/bench/sb3/seed{seed}");
        // Ours: the training log's episodes and validations, the run's times, racer eval's JSON.
        let log = read(&format!("{dir}/ours.log.jsonl"));
        let lines: Vec<Value> = log
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let episodes: Vec<&Value> = lines
            .iter()
            .filter(|l| l.get("episode").is_some())
            .collect();
        let last = episodes.last().unwrap();
        let mut kept: Option<(f64, u64)> = None;
        for v in lines.iter().filter_map(|l| l.get("validation")) {
            let g = v["gym_score"].as_f64().unwrap();
            if kept.is_none_or(|(best, _)| g > best) {
                kept = Some((g, v["episodes"].as_u64().unwrap()));
            }
        }
        let time = json(&format!("{dir}/ours.time.json"));
        let cpu = time["user_s"].as_f64().unwrap() + time["sys_s"].as_f64().unwrap();
        let eval = json(&format!("{dir}/ours.eval.json"));
        assert_eq!(eval["episodes"], ensemble_racer::agent::TEST_SET.episodes);
        let steps = last["total_steps"].as_u64().unwrap();
        rows.push(format!(
            "| our TD3 | {seed} | {} | {} | {} | {} | {:.0} s / {cpu:.0} s | {}",
            thousands(steps),
            thousands(last["updates"].as_u64().unwrap()),
            episodes.len(),
            kept.unwrap().1,
            time["wall_time_s"].as_f64().unwrap(),
            tail(&eval)
        ));
        ours.gym.push(eval["avg_gym_score"].as_f64().unwrap());
        ours.laps
            .push(eval["laps_completed"].as_f64().unwrap() * 100.0);
        // SB3: the script's eval.json, trained for our run's env steps and tested on the test set.
        let e = json(&format!("{dir}/eval.json"));
        assert_eq!(
            e["budget_ticks"].as_u64(),
            Some(steps),
            "seed {seed}: SB3's budget"
        );
        let test_set = ensemble_racer::agent::TEST_SET;
        assert_eq!(e["episodes"], test_set.episodes);
        assert_eq!(
            e["seed_start"], test_set.seed_start,
            "SB3 evaluated on the test set"
        );
        rows.push(format!(
            "| SB3 TD3 | {seed} | {} | {} | {} | {} | {:.0} s / {:.0} s | {}",
            thousands(e["env_steps"].as_u64().unwrap()),
            thousands(e["updates"].as_u64().unwrap()),
            e["training_episodes"],
            e["kept"]["episodes"],
            e["wall_time_s"].as_f64().unwrap(),
            e["cpu_time_s"].as_f64().unwrap(),
            tail(&e)
        ));
        sb3.gym.push(e["avg_gym_score"].as_f64().unwrap());
        sb3.laps.push(e["laps_completed"].as_f64().unwrap() * 100.0);
    }
    let results = read("docs/results.md");
    let printed: Vec<&str> = results
        .lines()
        .filter(|l| l.starts_with("| our TD3 |") || l.starts_with("| SB3 TD3 |"))
        .collect();
    assert_eq!(printed, rows, "results.md's SB3 table");
    // "849.3 [700.1, 998.4]", "67 % [50, 84]": the mean, then its interval.
    let mean = |xs: &[f64], digits: usize, unit: &str| {
        let (lo, hi) = stats::t_interval(xs);
        format!(
            "{:.digits$}{unit} [{lo:.digits$}, {hi:.digits$}]",
            stats::mean(xs)
        )
    };
    let results = flat("docs/results.md");
    // The machine the runs were timed on, as the script recorded it.
    let m = &json("docs/bench/sb3/seed0/eval.json")["machine"];
    let machine = format!(
        "{}, {} logical cores, {} AVX-512",
        m["cpu"].as_str().unwrap(),
        m["logical_cores"],
        if m["avx512"] == true {
            "with"
        } else {
            "without"
        }
    );
    assert!(results.contains(&machine), "results.md lacks '{machine}'");
    for (name, side) in [("our TD3", &ours), ("SB3's TD3", &sb3)] {
        let quoted = format!(
            "{name}: gym score {}, laps completed {}",
            mean(&side.gym, 1, ""),
            mean(&side.laps, 0, " %")
        );
        assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    }
    let quoted = format!(
        "gym score {} against our {}, laps {} against {}",
        mean(&sb3.gym, 1, ""),
        mean(&ours.gym, 1, ""),
        mean(&sb3.laps, 0, " %"),
        mean(&ours.laps, 0, " %")
    );
    let readme = flat("README.md");
    assert!(readme.contains(&quoted), "README lacks '{quoted}'");
    // The script's evaluation of one of our agents beside racer eval's of the same file.
    let seed = (0..seeds)
        .find(|s| {
            std::path::Path::new(&format!("{ROOT}/docs/bench/sb3/script-eval-seed{s}.json"))
                .exists()
        })
        .expect("docs/bench/sb3/script-eval-seedS.json");
    let script = json(&format!("docs/bench/sb3/script-eval-seed{seed}.json"));
    let racer = json(&format!("docs/bench/sb3/seed{seed}/ours.eval.json"));
    assert_eq!(
        script["seed_start"],
        ensemble_racer::agent::TEST_SET.seed_start
    );
    let three = |e: &Value| {
        format!(
            "{:.1}, {:.0} %, {:.1}",
            e["avg_gym_score"].as_f64().unwrap(),
            e["laps_completed"].as_f64().unwrap() * 100.0,
            e["avg_length"].as_f64().unwrap()
        )
    };
    let quoted = format!(
        "our seed-{seed} agent: {} (gym score, laps, length in ticks) where `racer eval` gives {}",
        three(&script),
        three(&racer)
    );
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
}
/// `x` with `digits` decimals and its whole part grouped by thousands, as the benchmark scripts
/// print it (`toLocaleString("en-US")`).
fn grouped(x: f64, digits: usize) -> String {
    let text = format!("{x:.digits$}");
    let (whole, frac) = text
        .split_once('.')
        .map_or((text.as_str(), None), |(w, f)| (w, Some(f)));
    let whole = thousands(whole.parse().unwrap());
    frac.map_or(whole.clone(), |f| format!("{whole}.{f}"))
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if !n.is_multiple_of(2) {
        xs[n / 2]
    } else {
        (xs[n / 2 - 1] + xs[n / 2]) / 2.0
    }
}

/// "a 2-core AMD EPYC with AVX-512": the machine a committed benchmark output names.
fn machine_phrase(machine: &Value) -> String {
    let avx512 = machine["flags"]["avx512f"].as_bool().unwrap();
    format!(
        "{}-core {} {} AVX-512",
        machine["cores"],
        machine["cpu"].as_str().unwrap(),
        if avx512 { "with" } else { "without" }
    )
}

#[test]
fn the_performance_numbers_are_the_committed_benchmark_runs() {
    let readme = read("README.md");
    let flat = flat("README.md");
    let bench: Value = serde_json::from_str(&read("docs/bench/bench-table.json")).unwrap();
    for row in bench["rows"].as_array().unwrap() {
        let key = row["key"].as_str().unwrap();
        let digits = row["digits"].as_u64().unwrap() as usize;
        let [native, node, chromium] = ["native", "node", "chromium"].map(|place| {
            let runs = bench["runs"][place].as_array().unwrap();
            assert_eq!(runs.len() as u64, bench["rounds"].as_u64().unwrap());
            median(runs.iter().map(|r| r[key].as_f64().unwrap()).collect())
        });
        let line = format!(
            "| {} | {} | {} | {} | {:.2} | {:.2} |",
            row["label"].as_str().unwrap(),
            grouped(native, digits),
            grouped(node, digits),
            grouped(chromium, digits),
            node / native,
            chromium / native
        );
        assert!(
            readme.lines().any(|l| l == line),
            "README's table lacks '{line}'"
        );
    }
    let machine = machine_phrase(&bench["machine"]);
    assert!(flat.contains(&machine), "README lacks '{machine}'");

    let python: Value = serde_json::from_str(&read("docs/bench/bench-python.json")).unwrap();
    let rate = |key: &str| grouped(python[key].as_f64().unwrap(), 0);
    let ratio = |key: &str| format!("{:.0}×", python[key].as_f64().unwrap());
    let quoted = format!(
        "runs {} steps/s; `EnsembleRacer-v0` runs {} steps/s ({}), `EnsembleRacerPixels-v0` {} ({}), and `RacerVecEnv(64)` {} env steps/s ({})",
        rate("gymnasium_car_racing_v3_steps_per_s"),
        rate("sensors_steps_per_s"),
        ratio("sensors_ratio"),
        rate("pixels_steps_per_s"),
        ratio("pixels_ratio"),
        rate("sensors_vector_64_steps_per_s"),
        ratio("sensors_vector_64_ratio"),
    );
    assert!(flat.contains(&quoted), "README lacks '{quoted}'");
    let machine = machine_phrase(&python["machine"]);
    assert!(flat.contains(&machine), "README lacks '{machine}'");
}

#[test]
fn the_reference_ratios_are_bench_references_run() {
    let flat = flat("README.md");
    let bench: Value = serde_json::from_str(&read("docs/bench/reference.json")).unwrap();
    let median = |key: &str| {
        median(
            bench["runs"][key]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect(),
        )
    };
    let ratio = |ours: &str, theirs: &str| median(ours) / median(theirs);
    let quoted = format!(
        "DDPG {:.1}× PyTorch {} on the same nets, the 5-member ensemble {:.1}×, the sensor env {:.0}× gymnasium's CarRacing-v3 with its rendering switched off and the pixel env {:.0}× CarRacing-v3 as it ships",
        ratio("ours_ddpg", "torch_ddpg"),
        bench["machine"]["torch"].as_str().unwrap().split('+').next().unwrap(),
        ratio("ours_ensemble5", "torch_ensemble5"),
        ratio("ours_env_sensor", "gym_physics_only"),
        ratio("ours_env_pixels", "gym_rendering"),
    );
    assert!(flat.contains(&quoted), "README lacks '{quoted}'");
    let machine = machine_phrase(&bench["machine"]);
    assert!(flat.contains(&machine), "README lacks '{machine}'");
}

#[test]
fn the_first_load_is_bench_loads_run() {
    let flat = flat("README.md");
    let load: Value = serde_json::from_str(&read("docs/bench/load.json")).unwrap();
    let kb = |n: &Value| format!("{:.0} kB", n.as_f64().unwrap() / 1000.0);
    let wasm = load["requests"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["path"].as_str().unwrap().ends_with(".wasm"))
        .expect("the first load fetches the wasm module");
    let quoted = format!(
        "is {} requests, {} gzipped, of which the wasm module {}",
        load["total"]["requests"],
        kb(&load["total"]["gzip"]),
        kb(&wasm["gzip"])
    );
    assert!(flat.contains(&quoted), "README lacks '{quoted}'");
}

#[test]
fn results_md_quotes_table5s_ordering_and_laps_row() {
    let table5 = read("docs/table5.md");
    let results = flat("docs/results.md");
    for line in table5
        .lines()
        .filter(|l| l.contains(", by episode length: "))
    {
        let quoted = line.trim_start_matches("- ");
        assert!(results.contains(quoted), "results.md lacks '{quoted}'");
    }
    let row = table5
        .lines()
        .find(|l| l.starts_with("| Laps recipe"))
        .expect("table5.md's laps row");
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    // Gym score and laps completed are the 8th and 9th columns.
    let quoted = format!("({} gym score, {} laps)", cells[8], cells[9]);
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
}

#[test]
fn performance_md_is_the_committed_benchmark_runs() {
    let doc = read("docs/performance.md");
    let flat = flat("docs/performance.md");
    let json = |path: &str| -> Value { serde_json::from_str(&read(path)).unwrap() };
    let percent = |x: f64| format!("{:.0} %", x * 100.0);

    // The ceiling table: native medians of bench-table's rounds.
    let bench = json("docs/bench/bench-table.json");
    let native = bench["runs"]["native"].as_array().unwrap();
    let med = |key: &str| median(native.iter().map(|r| r[key].as_f64().unwrap()).collect());
    for (label, key, digits) in [
        ("DDPG, batch 64", "ddpg", 0),
        ("5-member ensemble", "ensemble5", 0),
        ("laps TD3, batch 128", "laps_td3", 0),
        ("CNN, batch 64", "cnn", 2),
    ] {
        let line = format!(
            "| {label} | {} | {} | {} |",
            grouped(med(&format!("{key}_updates_per_s")), digits),
            grouped(
                native[0][format!("{key}_macs_per_update")]
                    .as_f64()
                    .unwrap(),
                0
            ),
            percent(med(&format!("{key}_of_peak")))
        );
        assert!(
            doc.lines().any(|l| l == line),
            "performance.md lacks '{line}'"
        );
    }
    let ceiling = format!("ceiling {:.1} GMAC/s", med("peak_gmac_per_s"));
    assert!(flat.contains(&ceiling), "performance.md lacks '{ceiling}'");
    assert!(flat.contains(&machine_phrase(&bench["machine"])));

    // The profile: each part's share of the update, and the run's rates.
    let profile = json("docs/bench/profile.json");
    let learners = ["ddpg", "ensemble5", "laps_td3"];
    let share = |learner: &str, part: &str| {
        profile[learner]["parts"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["part"] == part)
            .map_or("—".to_string(), |p| {
                format!("{:.1} %", p["share"].as_f64().unwrap() * 100.0)
            })
    };
    for part in profile["ddpg"]["parts"].as_array().unwrap() {
        let part = part["part"].as_str().unwrap();
        let shares: Vec<String> = learners.iter().map(|l| share(l, part)).collect();
        let line = format!("| {part} | {} |", shares.join(" | "));
        assert!(
            doc.lines().any(|l| l == line),
            "performance.md lacks '{line}'"
        );
    }
    let rate = |l: &str| {
        (
            grouped(profile[l]["updates_per_s"].as_f64().unwrap(), 0),
            percent(profile[l]["of_peak"].as_f64().unwrap()),
        )
    };
    let [(d, dp), (e, ep), (t, tp)] = learners.map(rate);
    let quoted = format!(
        "In that run DDPG made {d} updates/s ({dp} of the ceiling), the ensemble {e} ({ep}) and laps TD3 {t} ({tp}), against a ceiling of {:.1} GMAC/s",
        profile["peak_gmac_per_s"].as_f64().unwrap()
    );
    assert!(flat.contains(&quoted), "performance.md lacks '{quoted}'");

    // Training on workers.
    let workers = json("docs/bench/workers.json");
    for row in workers["rows"].as_array().unwrap() {
        let line = format!(
            "| {} | {} | {} | {:.0} | {:.2} |",
            row["workers"],
            grouped(row["steps_per_s"].as_f64().unwrap(), 0),
            grouped(row["updates_per_s"].as_f64().unwrap(), 0),
            row["page_frames_per_s"].as_f64().unwrap(),
            row["steps_vs_one_worker"].as_f64().unwrap()
        );
        assert!(
            doc.lines().any(|l| l == line),
            "performance.md lacks '{line}'"
        );
    }
    let rounds = workers["runs"].as_array().unwrap();
    assert_eq!(rounds.len() as u64, workers["rounds"].as_u64().unwrap());
    let per_round: Vec<String> = rounds
        .iter()
        .map(|r| {
            let one = r["rows"][0]["updates_per_s"].as_f64().unwrap();
            format!("{:.2}", one / r["in_page_updates_per_s"].as_f64().unwrap())
        })
        .collect();
    let one = format!(
        "One worker trains at {:.2} of the in-page learner's rate (the median of the rounds' {}; the learner's median {} updates/s)",
        workers["one_worker_vs_in_page"].as_f64().unwrap(),
        per_round.join(", "),
        grouped(workers["in_page_learner"]["updates_per_s"].as_f64().unwrap(), 0)
    );
    assert!(flat.contains(&one), "performance.md lacks '{one}'");

    // Sizes, as bench-table measured them.
    let size = |file: &str| {
        let s = bench["sizes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["file"] == file)
            .unwrap_or_else(|| panic!("bench-table.json sizes {file}"));
        (
            grouped(s["bytes"].as_f64().unwrap(), 0),
            grouped(s["gzip"].as_f64().unwrap(), 0),
        )
    };
    let ((wb, wg), (ab, ag)) = (
        size("www/pkg/ensemble_racer_bg.wasm"),
        size("www/agents/laps.actor.json"),
    );
    let quoted = format!("The page's .wasm is {wb} bytes, {wg} gzipped; the laps actor file it watches first {ab} bytes, {ag} gzipped");
    assert!(flat.contains(&quoted), "performance.md lacks '{quoted}'");
}
