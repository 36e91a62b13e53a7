//! `make check-results`: the published numbers recomputed from the committed data, no
//! training. docs/table5.md is rebuilt from `docs/runs/` and must be the committed text; the
//! Table V rows and verdicts docs/results.md quotes must be table5.md's; the laps headline of
//! the README and docs/results.md must be what `docs/bench/test-set/` gives; the README's
//! Table V lengths must be table5.md's; the training times the README quotes must be the
//! records'.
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
    let per_seed = gym
        .iter()
        .zip(&laps)
        .map(|(g, l)| format!("{g:.1} / {l:.0} %"))
        .collect::<Vec<_>>();
    let quoted = format!(
        "gym score {:.1} (sample std {:.1}, Student-t 95 % interval {glo:.1}–{ghi:.1}), laps completed {:.1} % (std {:.1}, interval {llo:.1}–{lhi:.1})",
        stats::mean(&gym),
        stats::sample_sd(&gym),
        stats::mean(&laps),
        stats::sample_sd(&laps)
    );
    assert!(results.contains(&quoted), "results.md lacks '{quoted}'");
    for p in per_seed {
        assert!(results.contains(&p), "results.md lacks the seed's '{p}'");
    }
    // The training times the README quotes are the records' own.
    let times: Vec<f64> = (0..seeds)
        .map(|s| {
            let v: Value =
                serde_json::from_str(&read(&format!("docs/runs/laps-seed{s}.json"))).unwrap();
            v["train_s"].as_f64().unwrap()
        })
        .collect();
    let lo = times.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = times.iter().copied().fold(0.0, f64::max);
    let quoted = format!("{lo:.0}–{hi:.0} s per seed");
    assert!(readme.contains(&quoted), "README lacks '{quoted}'");
}

#[test]
fn the_sb3_comparison_is_what_docs_bench_sb3_gives() {
    // One row per side and seed of docs/results.md's SB3 table, recomputed from the committed
    // outputs of `make sb3-compare` (docs/bench/sb3/seedS/), and the means with their Student-t
    // 95 % intervals that results.md and the README quote.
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
    fn json(path: &str) -> Value {
        serde_json::from_str(&read(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
    }
    fn spaced(text: &str) -> String {
        text.split_whitespace().collect::<Vec<_>>().join(" ")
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
    let results = spaced(&results);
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
    let readme = spaced(&read("README.md"));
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
