//! The table5 run cache under concurrent writers and hostile files.
//!
//! - Two writers of one job (a 2-episode and a 3-episode run of `sensor:0`) race on one
//!   `--out`, as two threads calling `save_run` and as two `racer table5 --job` processes; every
//!   round must leave one whole run: a record and an agent that agree (the record's
//!   `agent_sha256` is the agent's, the same configuration, episodes and evaluation), read as
//!   cached for its own configuration only. `RACE_CACHE_ROUNDS` sets the rounds of each (20;
//!   `make race-cache` runs 100).
//! - Generated damage to a record or its agent file (random bytes, cut short, bytes changed or
//!   inserted, another run's agent beside it) is never read as cached, and never panics.
#![cfg(not(target_arch = "wasm32"))]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Barrier, OnceLock};

use ensemble_racer::agent::EvalConfig;
use ensemble_racer::experiment::cache::{agent_hash, agent_path, load_cached_run, save_run};
use ensemble_racer::experiment::{train_and_evaluate, variants, Plan, Run, Variant};
use proptest::prelude::*;
use serde_json::Value;

/// An empty folder of its own for one test, under the system's temporary folder.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("racer-run-cache-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn rounds() -> usize {
    std::env::var("RACE_CACHE_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(20)
}

fn eval() -> EvalConfig {
    EvalConfig {
        episodes: 1,
        ..EvalConfig::default()
    }
}

/// The `sensor` row with `episodes`, made cheap to train.
fn tiny(episodes: u32) -> Variant {
    let mut v = variants(2).into_iter().find(|v| v.key == "sensor").unwrap();
    v.config.episodes = episodes;
    v.config.warmup_steps = 50;
    v.config.policy.net.buffer_capacity = 2_000;
    v
}

/// Two runs of one job, trained once per test binary: 2 and 3 episodes.
fn two_runs() -> &'static [(Variant, Run); 2] {
    static RUNS: OnceLock<[(Variant, Run); 2]> = OnceLock::new();
    RUNS.get_or_init(|| {
        [2, 3].map(|n| {
            let v = tiny(n);
            let run = train_and_evaluate(&v, 0, &eval(), &|| 0.0).expect("trains");
            (v, run)
        })
    })
}

/// The episodes of the run whose pair is `record`, if its record and agent file agree on
/// everything (hash, configuration, episodes, evaluation); otherwise what disagrees.
fn whole_pair(record: &Path) -> Result<u64, String> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()));
    let agent_text = read(&agent_path(record))?;
    let rec: Value = serde_json::from_str(&read(record)?).map_err(|e| e.to_string())?;
    let agent: Value = serde_json::from_str(&agent_text).map_err(|e| e.to_string())?;
    if rec["agent_sha256"] != agent_hash(&agent_text).as_str() {
        return Err("the record names another agent's hash".into());
    }
    if rec["config"] != agent["config"] {
        return Err("the record's configuration is not its agent's".into());
    }
    let episodes = agent["config"]["episodes"].as_u64().unwrap_or(0);
    let history = rec["history"].as_array().map_or(0, |h| h.len()) as u64;
    if history != episodes || agent["summary"]["episodes"] != episodes {
        return Err(format!(
            "a {history}-episode record beside a {episodes}-episode agent"
        ));
    }
    let mut own_eval = rec["eval"].clone();
    own_eval["per_episode"] = Value::Array(Vec::new());
    let mut agent_eval = agent["summary"]["evaluation"].clone();
    agent_eval["per_episode"] = Value::Array(Vec::new());
    if own_eval != agent_eval {
        return Err("the record's evaluation is not its agent's own".into());
    }
    Ok(episodes)
}

/// After a round: the pair is whole, cached for the configuration of its episodes and for no
/// other. `cached(episodes)` reads the cache as a run with those episodes would.
fn check_round(
    round: usize,
    record: &Path,
    cached: &dyn Fn(u32) -> Result<Option<u64>, String>,
) -> u64 {
    let episodes = whole_pair(record).unwrap_or_else(|e| panic!("round {round}: mixed: {e}"));
    for n in [2, 3] {
        let got = cached(n);
        if u64::from(n) == episodes {
            assert_eq!(got, Ok(Some(episodes)), "round {round}");
        } else {
            assert!(got.is_err(), "round {round}: {got:?}");
        }
    }
    episodes
}

#[test]
fn two_writers_of_one_job_leave_one_whole_run() {
    let dir = scratch("threads");
    let runs = two_runs();
    let record = dir.join("runs").join("sensor-seed0.json");
    let mut wins = [0; 2];
    for round in 0..rounds() {
        let _ = std::fs::remove_dir_all(dir.join("runs"));
        let start = Barrier::new(2);
        std::thread::scope(|s| {
            for (_, run) in runs {
                let start = &start;
                let dir = &dir;
                s.spawn(move || {
                    start.wait();
                    save_run(dir, "sensor", run).expect("saves");
                });
            }
        });
        let cached = |n: u32| {
            let v = &runs[n as usize - 2].0;
            load_cached_run(&dir, v, 0, &eval()).map(|r| r.map(|r| r.history.len() as u64))
        };
        wins[check_round(round, &record, &cached) as usize - 2] += 1;
    }
    eprintln!(
        "{} rounds, 0 mixed; the 2-episode run left {} times, the 3-episode run {}",
        rounds(),
        wins[0],
        wins[1]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `racer table5 --job sensor:0` with `episodes` on `out`, started (not waited for).
fn job(out: &Path, episodes: u32) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_racer"))
        .args(["table5", "--methods", "sensor", "--seeds", "1"])
        .args(["--extension-seeds", "0", "--eval-episodes", "1", "--job"])
        .args(["sensor:0", "--episodes", &episodes.to_string(), "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("racer starts")
}

#[test]
fn two_racer_processes_of_one_job_leave_one_whole_run() {
    let dir = scratch("processes");
    let record = dir.join("runs").join("sensor-seed0.json");
    let mut wins = [0; 2];
    for round in 0..rounds() {
        let _ = std::fs::remove_dir_all(dir.join("runs"));
        let children = [job(&dir, 2), job(&dir, 3)];
        for child in children {
            let out = child.wait_with_output().expect("racer finishes");
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "round {round}: {err}");
        }
        let cached = |n: u32| {
            let plan = Plan::new(n, 1, 0, Some(&["sensor"]), eval(), &dir)?;
            let run = plan.cached(plan.jobs[0])?;
            Ok(run.map(|r| r.history.len() as u64))
        };
        wins[check_round(round, &record, &cached) as usize - 2] += 1;
    }
    eprintln!(
        "{} rounds of two processes, 0 mixed; --episodes 2 left {} times, --episodes 3 {}",
        rounds(),
        wins[0],
        wins[1]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// What is done to a whole pair (the 2-episode run's) before it is read.
#[derive(Clone, Debug)]
enum Damage {
    /// The record replaced by these bytes.
    Replaced(Vec<u8>),
    /// The record cut to this share of its length (always shorter).
    Cut(prop::sample::Index),
    /// One byte of the record changed (xor with a non-zero byte).
    Flipped(prop::sample::Index, u8),
    /// Bytes inserted into the record.
    Inserted(prop::sample::Index, Vec<u8>),
    /// One byte of the agent file changed.
    AgentFlipped(prop::sample::Index, u8),
    /// The agent file cut short.
    AgentCut(prop::sample::Index),
    /// The other run's agent file beside the record (both ways round).
    Swapped(bool),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..300).prop_map(Damage::Replaced),
        any::<prop::sample::Index>().prop_map(Damage::Cut),
        (any::<prop::sample::Index>(), 1..=255u8).prop_map(|(i, x)| Damage::Flipped(i, x)),
        (
            any::<prop::sample::Index>(),
            prop::collection::vec(any::<u8>(), 1..20)
        )
            .prop_map(|(i, b)| Damage::Inserted(i, b)),
        (any::<prop::sample::Index>(), 1..=255u8).prop_map(|(i, x)| Damage::AgentFlipped(i, x)),
        any::<prop::sample::Index>().prop_map(Damage::AgentCut),
        any::<bool>().prop_map(Damage::Swapped),
    ]
}

/// The record and agent file bytes of `run` as `save_run` wrote them.
fn pair_bytes(run: &Run) -> &'static (Vec<u8>, Vec<u8>) {
    static PAIRS: OnceLock<[(Vec<u8>, Vec<u8>); 2]> = OnceLock::new();
    let pairs = PAIRS.get_or_init(|| {
        let dir = scratch("pairs");
        let out = two_runs().each_ref().map(|(_, r)| {
            save_run(&dir, "sensor", r).expect("saves");
            let record = dir.join("runs").join("sensor-seed0.json");
            (
                std::fs::read(&record).unwrap(),
                std::fs::read(agent_path(&record)).unwrap(),
            )
        });
        std::fs::remove_dir_all(&dir).unwrap();
        out
    });
    &pairs[run.history.len() - 2]
}

/// The damaged pair: record and agent file bytes.
fn damaged(d: &Damage) -> (Vec<u8>, Vec<u8>) {
    let [(_, short), (_, long)] = two_runs();
    let (mut record, mut agent) = pair_bytes(short).clone();
    match d {
        Damage::Replaced(bytes) => record = bytes.clone(),
        Damage::Cut(at) => record.truncate(at.index(record.len())),
        Damage::Flipped(at, x) => {
            let i = at.index(record.len());
            record[i] ^= x;
        }
        Damage::Inserted(at, bytes) => {
            let i = at.index(record.len() + 1);
            record.splice(i..i, bytes.iter().copied());
        }
        Damage::AgentFlipped(at, x) => {
            let i = at.index(agent.len());
            agent[i] ^= x;
        }
        Damage::AgentCut(at) => agent.truncate(at.index(agent.len())),
        Damage::Swapped(false) => agent = pair_bytes(long).1.clone(),
        Damage::Swapped(true) => {
            record = pair_bytes(long).0.clone();
        }
    }
    (record, agent)
}

#[test]
fn the_whole_pair_the_damage_starts_from_is_cached() {
    let dir = scratch("intact");
    let (short, run) = &two_runs()[0];
    let (record, agent) = pair_bytes(run);
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    let path = dir.join("runs").join("sensor-seed0.json");
    std::fs::write(&path, record).unwrap();
    std::fs::write(agent_path(&path), agent).unwrap();
    let back = load_cached_run(&dir, short, 0, &eval()).unwrap().unwrap();
    assert_eq!(back.history.len(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_damaged_or_mixed_pair_is_never_cached(d in damage()) {
        let dir = std::env::temp_dir().join(format!("racer-run-cache-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("runs")).unwrap();
        let (record, agent) = damaged(&d);
        let path = dir.join("runs").join("sensor-seed0.json");
        std::fs::write(&path, &record).unwrap();
        std::fs::write(agent_path(&path), &agent).unwrap();
        let read: Vec<_> = two_runs().iter().map(|(v, _)| load_cached_run(&dir, v, 0, &eval())).collect();
        std::fs::remove_dir_all(&dir).unwrap();
        for got in read {
            match got {
                Ok(Some(run)) => prop_assert!(false, "{d:?} read as cached ({} episodes)", run.history.len()),
                Ok(None) => prop_assert!(false, "{d:?}: the record was not found"),
                Err(why) => prop_assert!(!why.contains('\n') && why.len() < 400, "{why}"),
            }
        }
    }
}

/// `racer table5` with `args`: exit code and standard error.
fn table5(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_racer"))
        .arg("table5")
        .args(args)
        .output()
        .expect("racer runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn table5_refuses_an_out_that_is_a_file_empty_or_unwritable_before_any_training() {
    let dir = scratch("out");
    let file = dir.join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let runs_file = dir.join("runs-is-a-file");
    std::fs::create_dir_all(&runs_file).unwrap();
    std::fs::write(runs_file.join("runs"), "").unwrap();
    let below_file = file.join("out");
    let mut cases = vec![
        ("", "--out is empty"),
        (file.to_str().unwrap(), "is a file, not a folder"),
        (runs_file.to_str().unwrap(), "runs/"),
        (below_file.to_str().unwrap(), "cannot write in"),
    ];
    if cfg!(target_os = "linux") {
        // Not writable even by root.
        cases.push(("/sys/racer-run-cache-test", "cannot write in"));
    }
    // A budget that would train for minutes: the refusal comes first.
    let plan = ["--methods", "sensor", "--seeds", "1", "--episodes", "1000"];
    for (out, needle) in cases {
        for mode in [&["--job", "sensor:0"][..], &["--report-only"], &[]] {
            let mut args = plan.to_vec();
            args.extend(["--out", out]);
            args.extend(mode);
            let (code, err) = table5(&args);
            assert_eq!(code, Some(2), "{args:?}: {err}");
            assert!(err.contains(needle), "{args:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        }
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a folder");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn table5_report_only_with_jobs_missing_fails_unless_allowed() {
    let dir = scratch("missing");
    let out = dir.to_str().unwrap();
    let plan = [
        "--methods",
        "sensor,bootstrap",
        "--seeds",
        "4",
        "--episodes",
        "2",
    ];
    let with = |extra: &[&'static str]| {
        let mut args = plan.to_vec();
        args.extend(["--eval-episodes", "1", "--out", out]);
        args.extend(extra);
        args
    };
    let (code, err) = table5(&with(&["--report-only"]));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("8 of 8 jobs are not in")
            && err.contains("(sensor:0, bootstrap:0, sensor:1, bootstrap:1, sensor:2 and 3 more)")
            && err.contains("--allow-missing"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!dir.join("table5.md").exists());
    let (code, err) = table5(&with(&["--job", "sensor:0"]));
    assert_eq!(code, Some(0), "{err}");
    let (code, err) = table5(&with(&["--report-only"]));
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("7 of 8 jobs"), "{err}");
    let (code, err) = table5(&with(&["--report-only", "--allow-missing"]));
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("left out of the report"), "{err}");
    assert!(dir.join("table5.md").exists());
    // --allow-missing means nothing without --report-only.
    let (code, _) = table5(&with(&["--allow-missing"]));
    assert_eq!(code, Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}
