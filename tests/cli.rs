//! The `racer` command line: JSON shapes, and exit code 2 with a message for bad input.
#![cfg(not(target_arch = "wasm32"))]

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn racer(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_racer"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("racer starts");
    // racer may refuse the input and exit before reading all of it (a broken pipe here).
    let _ = child
        .stdin
        .take()
        .expect("stdin")
        .write_all(stdin.as_bytes());
    child.wait_with_output().expect("racer finishes")
}

/// An empty folder of its own for one test, under the system's temporary folder.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("racer-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn fails_with(args: &[&str], stdin: &str, needle: &str) {
    let out = racer(args, stdin);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: expected '{needle}' in: {err}"
    );
}

#[test]
fn track_prints_one_object_with_the_documented_fields() {
    let out = racer(&["track", "--seed", "3"], "");
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["seed"], 3);
    let tiles = v["tiles"].as_u64().unwrap();
    assert!((200..400).contains(&tiles));
    let length = v["length"].as_f64().unwrap();
    assert!(
        (length / tiles as f64 - 3.5).abs() < 0.1,
        "{length} m for {tiles} tiles"
    );
    for k in ["x", "y", "angle"] {
        assert!(v["start"][k].is_number());
    }
    assert!(v["kerb_tiles"].as_u64().unwrap() > 0);
}

#[test]
fn rollout_prints_a_line_per_step_and_skips_blank_lines() {
    let out = racer(&["rollout", "--seed", "3"], "0,1,0\n\n0,1,0\n0.5,0.5,0\n");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0]["step"], 1);
    assert_eq!(lines[2]["step"], 3);
    // The reset-step bonus surfaces in step 1: 2000/N − 0.1.
    let n: f64 =
        serde_json::from_slice::<serde_json::Value>(&racer(&["track", "--seed", "3"], "").stdout)
            .unwrap()["tiles"]
            .as_f64()
            .unwrap();
    assert!((lines[0]["reward"].as_f64().unwrap() - (2000.0 / n - 0.1)).abs() < 1e-9);
    assert_eq!(lines[0]["sensors"].as_array().unwrap().len(), 7);
    assert!(lines[1]["speed"].as_f64().unwrap() > lines[0]["speed"].as_f64().unwrap());
}

#[test]
fn bad_rollout_input_names_the_line() {
    fails_with(&["rollout", "--seed", "1"], "0,1,0\n0,1\n", "line 2");
    fails_with(&["rollout", "--seed", "1"], "0,1,0\n\nnan,1,0\n", "line 3");
    fails_with(&["rollout", "--seed", "1"], "0,x,0\n", "line 1");
    fails_with(
        &["rollout", "--seed", "1"],
        "0,inf,0\n",
        "gas is inf; it must be in [0, 1]",
    );
    // Out of range is refused, not clamped: 5 used to drive like 1.
    fails_with(
        &["rollout", "--seed", "1"],
        "0,1,0\n5,1,0\n",
        "line 2: steer is 5; it must be in [-1, 1]",
    );
    fails_with(
        &["rollout", "--seed", "1"],
        "0,1e308,0\n",
        "line 1: gas is 1e308; it must be in [0, 1]",
    );
    // A line past the bound is refused without reading it whole; the message stays short.
    let long = "0".repeat(100_000);
    fails_with(
        &["rollout", "--seed", "1"],
        &long,
        "line 1: longer than 4096 bytes",
    );
    fails_with(&["rollout", "--seed", "-4"], "", "--seed");
    fails_with(
        &["rollout", "--seed", "1", "--actions", "/nonexistent/file"],
        "",
        "--actions",
    );
}

#[test]
fn bad_training_input_is_refused() {
    let out = std::env::temp_dir().join("racer-cli-test-agent.json");
    let out = out.to_str().unwrap();
    let base = ["train", "--episodes", "3", "--seed", "1", "--out", out];
    fails_with(
        &[
            "train",
            "--method",
            "sensor",
            "--episodes",
            "0",
            "--seed",
            "1",
            "--out",
            out,
        ],
        "",
        "episodes",
    );
    fails_with(
        &[
            "train",
            "--method",
            "sensor",
            "--episodes",
            "-5",
            "--seed",
            "1",
            "--out",
            out,
        ],
        "",
        "episodes",
    );
    // Each case: the arguments added to `base`, and what the message must name.
    let cases: [(&[&str], &str); 12] = [
        (&["--method", "genetic"], "unknown method"),
        (
            &["--method", "laps", "--features", "paper"],
            "track features, not paper",
        ),
        (&["--method", "laps", "--backbone", "ddpg"], "TD3 recipe"),
        (
            &["--method", "laps", "--ensemble-size", "3"],
            "drop --ensemble-size",
        ),
        (
            &["--method", "ensemble", "--ensemble-size", "9"],
            "--ensemble-size must be a whole number from 1 to 8, got 9",
        ),
        (
            &["--method", "ensemble", "--ensemble-size", "0"],
            "--ensemble-size must be a whole number from 1 to 8, got 0",
        ),
        (
            &["--method", "multistage", "--stage-switch", "7"],
            "stage switch",
        ),
        (
            &["--method", "bootstrap", "--speed-cap", "150"],
            "--speed-cap must be from 0 (exclusive) to 100 m/s (or 0 for off), got 150",
        ),
        (&["--method", "sensor", "--keep-best", "-1"], "--keep-best"),
        (
            &["--method", "sensor", "--validate-seed", "5"],
            "need --keep-best",
        ),
        (
            &[
                "--method",
                "sensor",
                "--keep-best",
                "1",
                "--validate-episodes",
                "0",
            ],
            "--validate-episodes",
        ),
        (
            &["--method", "sensor", "--bogus", "1"],
            "unexpected argument '--bogus'",
        ),
    ];
    for (extra, needle) in cases {
        fails_with(&[&base[..], extra].concat(), "", needle);
    }
    let cfg = std::env::temp_dir().join("racer-cli-test-config.json");
    std::fs::write(&cfg, r#"{"policy": {"net": {"actor_lr": -1.0}}}"#).unwrap();
    fails_with(
        &[
            &base[..],
            &["--method", "sensor", "--config", cfg.to_str().unwrap()],
        ]
        .concat(),
        "",
        "actor_lr",
    );
    std::fs::write(&cfg, r#"{"policy": {"net": {"batch_size": 0}}}"#).unwrap();
    fails_with(
        &[
            &base[..],
            &["--method", "sensor", "--config", cfg.to_str().unwrap()],
        ]
        .concat(),
        "",
        "batch_size",
    );
    std::fs::write(&cfg, r#"{"stages": {"f1": {"speed": "fast"}}}"#).unwrap();
    fails_with(
        &[
            &base[..],
            &["--method", "sensor", "--config", cfg.to_str().unwrap()],
        ]
        .concat(),
        "",
        "--config",
    );
}

#[test]
fn a_cap_too_slow_for_a_lap_is_named_before_training() {
    let out = std::env::temp_dir().join("racer-cli-test-cap.json");
    let args = [
        "train",
        "--method",
        "bootstrap",
        "--episodes",
        "1",
        "--seed",
        "0",
    ];
    let slow = racer(
        &[
            &args[..],
            &["--speed-cap", "40", "--out", out.to_str().unwrap()],
        ]
        .concat(),
        "",
    );
    assert!(slow.status.success());
    let err = String::from_utf8_lossy(&slow.stderr);
    assert!(
        err.contains("note: --speed-cap: 40 m/s × 20 s = 800 m < this track's")
            && err.contains("no lap can be completed"),
        "{err}"
    );
    let fast = racer(
        &[
            &args[..],
            &["--speed-cap", "90", "--out", out.to_str().unwrap()],
        ]
        .concat(),
        "",
    );
    assert!(!String::from_utf8_lossy(&fast.stderr).contains("no lap can be completed"));
}

#[test]
fn train_then_eval_round_trip_and_method_mismatch_is_refused() {
    let dir = std::env::temp_dir();
    let agent = dir.join("racer-cli-test-trained.json");
    let agent = agent.to_str().unwrap();
    let out = racer(
        &[
            "train",
            "--method",
            "sensor",
            "--episodes",
            "3",
            "--seed",
            "2",
            "--out",
            agent,
        ],
        "",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = racer(&["eval", "--agent", agent, "--episodes", "2", "--json"], "");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "avg_reward",
        "avg_length",
        "avg_speed",
        "avg_gym_score",
        "laps_completed",
    ] {
        assert!(v[k].is_number(), "{k} missing in {v}");
    }
    assert_eq!(v["episodes"], 2);
    // Continuing a sensor agent as an ensemble is refused.
    fails_with(
        &[
            "train",
            "--method",
            "ensemble",
            "--episodes",
            "2",
            "--seed",
            "1",
            "--out",
            agent,
            "--init",
            agent,
        ],
        "",
        "trained with method sensor",
    );
    // A file that is not an agent.
    let junk = dir.join("racer-cli-test-junk.json");
    std::fs::write(&junk, "[1, 2, 3]").unwrap();
    fails_with(
        &["eval", "--agent", junk.to_str().unwrap()],
        "",
        "not an ensemble-racer agent",
    );
    fails_with(
        &["eval", "--agent", agent, "--episodes", "0"],
        "",
        "episodes",
    );
}

#[test]
fn keep_best_writes_the_agent_it_names_and_validates_every_e_episodes() {
    let agent = std::env::temp_dir().join("racer-cli-test-keep-best.json");
    let agent = agent.to_str().unwrap();
    let out = racer(
        &[
            "train",
            "--method",
            "sensor",
            "--episodes",
            "4",
            "--seed",
            "2",
            "--out",
            agent,
            "--keep-best",
            "2",
            "--validate-episodes",
            "2",
        ],
        "",
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let validated: Vec<&str> = err
        .lines()
        .filter_map(|l| l.strip_prefix("validation after "))
        .map(|l| l.split(' ').next().unwrap())
        .collect();
    assert_eq!(validated, ["2", "4"], "{err}");
    let kept: u32 = err
        .lines()
        .find_map(|l| l.strip_prefix("keeping the agent after "))
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no 'keeping' line in: {err}"));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(agent).unwrap()).unwrap();
    assert_eq!(file["summary"]["episodes"], kept, "{err}");
}

#[test]
fn plot_draws_the_validations_of_a_log_and_names_a_log_without_any() {
    let dir = std::env::temp_dir();
    let log = dir.join("racer-cli-test-plot.jsonl");
    let png = dir.join("racer-cli-test-plot.png");
    std::fs::write(
        &log,
        "{\"episode\":0}\n{\"validation\":{\"episodes\":25,\"gym_score\":500.0,\"laps_completed\":0.5},\"wall_s\":60.0}\n",
    )
    .unwrap();
    let _ = std::fs::remove_file(&png);
    let out = racer(
        &[
            "plot",
            "--logs",
            log.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
        "",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    std::fs::write(&log, "{\"episode\":0}\n").unwrap();
    fails_with(
        &[
            "plot",
            "--logs",
            log.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
        "",
        "no validation lines",
    );
}

#[test]
fn a_config_that_is_not_an_object_or_has_an_unknown_key_is_refused_in_one_line() {
    let dir = scratch("config");
    let out = dir.join("agent.json");
    for (text, needle) in [
        ("5", "must be a JSON object, got a number"),
        ("[]", "must be a JSON object, got an array"),
        (
            r#"{"epsiodes": 5}"#,
            "unknown key 'epsiodes' (did you mean 'episodes'?)",
        ),
        (
            r#"{"policy": {"net": {"batch_size": 100000000000}}}"#,
            "from 1 to 4096",
        ),
        (
            r#"{"policy": {"net": {"buffer_capacity": 500000000}}}"#,
            "GiB one run may use",
        ),
    ] {
        let cfg = dir.join("config.json");
        std::fs::write(&cfg, text).unwrap();
        let args = [
            "train",
            "--method",
            "sensor",
            "--episodes",
            "1",
            "--seed",
            "0",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        fails_with(&args, "", needle);
        let err = String::from_utf8(racer(&args, "").stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(!out.exists(), "nothing written for a refused config");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn version_help_and_repeated_flags_follow_conventions() {
    let v = racer(&["--version"], "");
    assert!(v.status.success());
    assert!(String::from_utf8(v.stdout).unwrap().starts_with("racer "));
    let h = racer(&["train", "--help"], "");
    assert!(h.status.success());
    let help = String::from_utf8(h.stdout).unwrap();
    assert!(help.contains("Usage: racer train"), "{help}");
    // Every field of the configuration's schema is an option, with its range.
    assert!(help.contains("--speed-cap <m/s>"), "{help}");
    assert!(help.contains("--crash-replay-ticks <N>"), "{help}");
    assert!(help.contains("[whole, 1 to 8]"), "{help}");
    fails_with(
        &["track", "--seed", "1", "--seed", "2"],
        "",
        "'--seed <S>' cannot be used multiple times",
    );
    // A typo is answered with the nearest option, in one line.
    let out = racer(&["track", "--sed", "1"], "");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("'--seed'"), "{err}");
    // A huge argument is never echoed whole.
    let long = "9".repeat(100_000);
    let out = racer(&["track", "--seed", &long], "");
    assert!(out.stderr.len() < 300, "{} bytes", out.stderr.len());
}

#[test]
fn init_refuses_a_shape_that_contradicts_the_agents_weights() {
    let dir = scratch("init");
    let five = dir.join("five.json");
    let out = racer(
        &[
            "train",
            "--method",
            "ensemble",
            "--episodes",
            "1",
            "--seed",
            "0",
            "--out",
            five.to_str().unwrap(),
        ],
        "",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let three = dir.join("three.json");
    fails_with(
        &[
            "train",
            "--method",
            "ensemble",
            "--episodes",
            "1",
            "--seed",
            "0",
            "--init",
            five.to_str().unwrap(),
            "--ensemble-size",
            "3",
            "--out",
            three.to_str().unwrap(),
        ],
        "",
        "the agent has 5 members; the run asks for policy.ensemble_size 3",
    );
    assert!(!three.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_that_fails_exits_1_and_bad_input_exits_2() {
    let dir = scratch("exit");
    // An --out or --log that cannot be written is refused before any training.
    for (flag, extra) in [("--out", false), ("--log", true)] {
        let missing = dir.join("missing-folder").join("a.json");
        let good = dir.join("a.json");
        let mut args = vec![
            "train",
            "--method",
            "sensor",
            "--episodes",
            "1",
            "--seed",
            "0",
            "--out",
            if extra {
                good.to_str().unwrap()
            } else {
                missing.to_str().unwrap()
            },
        ];
        if extra {
            args.extend(["--log", missing.to_str().unwrap()]);
        }
        let out = racer(&args, "");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.starts_with(&format!("racer: {flag} ")), "{err}");
        assert!(!err.contains("trained"), "refused before training: {err}");
        assert!(!good.exists());
    }
    // Training that diverges is a run-time failure.
    let log = dir.join("run.jsonl");
    std::fs::write(&log, "an older run's log\n").unwrap();
    let cfg = dir.join("diverge.json");
    std::fs::write(
        &cfg,
        r#"{"reward_scale": 1e37, "policy": {"net": {"critic_lr": 0.1}}, "warmup_steps": 1200}"#,
    )
    .unwrap();
    let out = racer(
        &[
            "train",
            "--method",
            "sensor",
            "--episodes",
            "50",
            "--seed",
            "0",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            dir.join("d.json").to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
        ],
        "",
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("diverged in episode"), "{err}");
    // The failed run leaves the old log whole and says where its own lines are.
    assert_eq!(
        std::fs::read_to_string(&log).unwrap(),
        "an older run's log\n"
    );
    let partial = err
        .lines()
        .find_map(|l| l.strip_prefix("racer: the log so far is in "))
        .and_then(|l| l.split(" (").next())
        .expect("names the partial log");
    let lines = std::fs::read_to_string(partial).unwrap();
    assert!(lines.lines().count() >= 1, "flushed every episode: {lines}");
    assert!(lines.lines().all(|l| l.starts_with('{')), "{lines}");
    // Bad input stays 2.
    fails_with(
        &[
            "train",
            "--method",
            "sensor",
            "--episodes",
            "0",
            "--seed",
            "0",
            "--out",
            "x.json",
        ],
        "",
        "--episodes must be a whole number from 1 to",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The lines of a generated table5.md that do not depend on wall time or on the command that
/// wrote it: the command line and the train-time column are dropped.
fn timeless(md: &str) -> Vec<String> {
    md.lines()
        .filter(|l| !l.starts_with("Generated by"))
        .map(|l| match l.rfind(" | ") {
            Some(i) if l.ends_with(" s |") => l[..i].to_string(),
            _ => l.to_string(),
        })
        .collect()
}

#[test]
fn table5_jobs_run_as_separate_processes_in_any_order_give_the_same_report() {
    let dir = scratch("jobs");
    let common = [
        "table5",
        "--episodes",
        "2",
        "--eval-episodes",
        "2",
        "--methods",
        "sensor,bootstrap,laps",
        "--seeds",
        "2",
        "--extension-seeds",
        "1",
        "--out",
    ];
    let with = |out: &std::path::Path, extra: &[&str]| {
        let mut args: Vec<String> = common.iter().map(|s| s.to_string()).collect();
        args.push(out.to_str().unwrap().into());
        args.extend(extra.iter().map(|s| s.to_string()));
        args
    };
    let run = |args: Vec<String>| {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        racer(&refs, "")
    };
    // One process for the whole table.
    let single = dir.join("single");
    let out = run(with(&single, &[]));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The same plan, one process per job, in reverse order, two at a time.
    let spread = dir.join("spread");
    let listed = run(with(&spread, &["--list-jobs"]));
    let listing = String::from_utf8(listed.stdout).unwrap();
    let jobs: Vec<String> = listing
        .lines()
        .map(|l| {
            let cols: Vec<&str> = l.split('\t').collect();
            assert_eq!(cols.len(), 3, "{l}");
            assert_eq!(cols[2], "missing", "{l}");
            cols[0].to_string()
        })
        .collect();
    assert_eq!(
        jobs,
        [
            "sensor:0",
            "bootstrap:0",
            "laps:0",
            "sensor:1",
            "bootstrap:1"
        ]
    );
    // Before any job ran, the report names what is missing: a failure that writes nothing,
    // unless --allow-missing writes the report without them.
    let early = run(with(&spread, &["--report-only"]));
    let err = String::from_utf8_lossy(&early.stderr);
    assert_eq!(early.status.code(), Some(1), "{err}");
    assert!(
        err.contains("5 of 5 jobs are not in")
            && err.contains("(sensor:0, bootstrap:0, laps:0, sensor:1, bootstrap:1)"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!spread.join("table5.md").exists());
    let early = run(with(&spread, &["--report-only", "--allow-missing"]));
    let err = String::from_utf8_lossy(&early.stderr);
    assert!(early.status.success(), "{err}");
    assert!(err.contains("left out of the report"), "{err}");
    assert!(
        err.contains("sensor:0, bootstrap:0, laps:0, sensor:1, bootstrap:1"),
        "{err}"
    );
    for pair in jobs.iter().rev().collect::<Vec<_>>().chunks(2) {
        std::thread::scope(|s| {
            for job in pair {
                let args = with(&spread, &["--job", job]);
                s.spawn(move || {
                    let out = run(args);
                    assert!(
                        out.status.success(),
                        "{job}: {}",
                        String::from_utf8_lossy(&out.stderr)
                    );
                });
            }
        });
    }
    let merged = run(with(&spread, &["--report-only"]));
    let err = String::from_utf8_lossy(&merged.stderr);
    assert!(merged.status.success(), "{err}");
    assert!(!err.contains("left out"), "{err}");
    for job in &jobs {
        let (key, seed) = job.split_once(':').unwrap();
        let name = format!("{key}-seed{seed}");
        let agent = |d: &std::path::Path| {
            std::fs::read(d.join("runs").join(format!("{name}.agent.json"))).unwrap()
        };
        assert_eq!(
            agent(&single),
            agent(&spread),
            "{job}: the same agent, bit for bit"
        );
        let record = |d: &std::path::Path| {
            let text =
                std::fs::read_to_string(d.join("runs").join(format!("{name}.json"))).unwrap();
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            // The wall time differs, and so the record's hash of itself.
            for field in ["train_s", "record_sha256"] {
                v.as_object_mut().unwrap().remove(field);
            }
            v
        };
        assert_eq!(record(&single), record(&spread), "{job}");
    }
    let md = |d: &std::path::Path| timeless(&std::fs::read_to_string(d.join("table5.md")).unwrap());
    assert_eq!(md(&single), md(&spread));
    for png in ["learning_reward.png", "insight_laps.png"] {
        let img = |d: &std::path::Path| std::fs::read(d.join("img").join(png)).unwrap();
        assert_eq!(img(&single), img(&spread), "{png}");
    }
    // A job that is not in the plan is refused by name.
    let out = run(with(&spread, &["--job", "cnn:0"]));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no job 'cnn:0'"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_reader_that_goes_away_ends_the_output_quietly() {
    use std::io::{BufRead, BufReader};
    let mut child = Command::new(env!("CARGO_BIN_EXE_racer"))
        .args(["rollout", "--seed", "1"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("racer starts");
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "0,1,0").unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.contains("\"step\":1,"), "{first}");
    // The reader is gone (its end of the pipe dropped); the next lines cannot be written.
    for _ in 0..200 {
        if writeln!(stdin, "0,1,0").is_err() {
            break;
        }
    }
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bench_kernels_reports_every_kernel_by_either_clock() {
    for clock in ["wall", "cpu"] {
        let out = racer(
            &[
                "bench",
                "kernels",
                "--json",
                "--seconds",
                "0.3",
                "--clock",
                clock,
            ],
            "",
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let fields = report.as_object().unwrap();
        assert!(
            fields.contains_key("adam_ns_per_param")
                && fields.contains_key("gemm_tn_64x64x64_gmac_per_s")
        );
        // What the rates were measured on (checked by the test below).
        for (name, v) in fields
            .iter()
            .filter(|(k, _)| !["cpu", "kernels"].contains(&k.as_str()))
        {
            assert!(
                v.as_f64().is_some_and(|v| v.is_finite() && v > 0.0),
                "{clock}: {name} = {v}"
            );
        }
    }
    fails_with(
        &["bench", "kernels", "--clock", "sundial"],
        "",
        "possible values: wall, cpu",
    );
}

/// `racer` with `RACER_KERNELS` set to `path`.
fn racer_on(path: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_racer"))
        .args(args)
        .env("RACER_KERNELS", path)
        .stdin(Stdio::null())
        .output()
        .expect("racer runs")
}

#[test]
fn every_bench_names_the_cpu_and_the_kernel_path_and_racer_kernels_forces_one() {
    #[cfg(target_arch = "x86_64")]
    let cpu = [
        ("avx2", std::is_x86_feature_detected!("avx2")),
        ("fma", std::is_x86_feature_detected!("fma")),
        ("avx512f", std::is_x86_feature_detected!("avx512f")),
    ];
    #[cfg(not(target_arch = "x86_64"))]
    let cpu = [("avx2", false), ("fma", false), ("avx512f", false)];
    let has = |feature: &str| cpu.iter().any(|&(f, on)| f == feature && on);
    let best = if has("avx512f") {
        "avx512"
    } else if has("avx2") {
        "avx2"
    } else {
        "reference"
    };
    for (path, runs) in [
        ("", true),
        ("reference", true),
        ("avx2", has("avx2")),
        ("avx512", has("avx512f")),
        ("simd128", false),
    ] {
        for what in ["env", "learn", "kernels"] {
            let out = racer_on(path, &["bench", what, "--json", "--seconds", "0.01"]);
            let err = String::from_utf8_lossy(&out.stderr);
            if !runs {
                assert_eq!(out.status.code(), Some(2), "{path} {what}: {err}");
                assert!(
                    err.contains(&format!("RACER_KERNELS={path}: this machine cannot run"))
                        && err.trim_end().lines().count() == 1,
                    "{path} {what}: {err}"
                );
                continue;
            }
            assert!(out.status.success(), "{path} {what}: {err}");
            let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let want = if path.is_empty() { best } else { path };
            assert_eq!(report["kernels"], want, "{path} {what}");
            for (feature, on) in cpu {
                assert_eq!(report["cpu"][feature], on, "{path} {what}: {feature}");
            }
            assert!(report["cpu"]["logical_cores"]
                .as_u64()
                .is_some_and(|n| n >= 1));
            assert!(report["cpu"].get("model").is_some());
        }
    }
    let table = racer_on("reference", &["bench", "kernels", "--seconds", "0.01"]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(
        text.lines()
            .any(|l| l.starts_with("kernels") && l.trim_end().ends_with(" reference")),
        "{text}"
    );
    assert!(text.contains("logical cores"), "{text}");
    for bad in ["AVX2", "sse4"] {
        let out = racer_on(bad, &["bench", "kernels", "--seconds", "0.01"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("not a kernel path") && err.trim_end().lines().count() == 1,
            "{bad}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// A preset owns its recipe: what `racer train` is not told comes from it, and it says so.
#[test]
fn what_train_is_not_told_comes_from_the_methods_recipe() {
    let dir = scratch("recipe");
    let out_path = dir.join("laps.json");
    let out = racer(
        &[
            "train",
            "--method",
            "laps",
            "--episodes",
            "2",
            "--out",
            out_path.to_str().unwrap(),
        ],
        "",
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("--seed not given: 0, the laps preset's"),
        "{err}"
    );
    assert!(
        err.contains("--keep-best not given: every 25 episodes, the method's recipe"),
        "{err}"
    );
    assert!(err.contains("validation after 2 episodes"), "{err}");
    let agent: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert_eq!(agent["config"]["seed"], 0);
    // --keep-best 0 turns the recipe's validation off; a paper method has none.
    let out = racer(
        &[
            "train",
            "--method",
            "laps",
            "--episodes",
            "1",
            "--seed",
            "3",
            "--keep-best",
            "0",
            "--out",
            out_path.to_str().unwrap(),
        ],
        "",
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !err.contains("validation"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
