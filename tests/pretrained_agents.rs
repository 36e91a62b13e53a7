//! Every pretrained agent the playground lists (www/agents/index.json) scores what its entry
//! says, evaluated as the entry says, and was never picked on the tracks it is evaluated on.

use ensemble_racer::agent::{evaluate, AgentFile, Driver, EvalConfig, DEVELOPMENT_TRACKS};
use serde_json::Value;

fn index() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/www/agents/index.json"
    ))
    .expect("www/agents/index.json");
    serde_json::from_str(&text).expect("index.json is JSON")
}

fn seeds(v: &Value) -> (u64, u64) {
    let start = v["seed_start"].as_u64().expect("seed_start");
    (start, start + v["episodes"].as_u64().expect("episodes"))
}

#[test]
fn every_entry_says_where_its_numbers_come_from_and_reproduces_them() {
    let index = index();
    let agents = index["agents"].as_array().expect("agents");
    assert!(
        agents.iter().any(|a| a["method"] == "laps"),
        "the laps agent is listed"
    );
    for entry in agents {
        let file = entry["file"].as_str().expect("file");
        for field in ["trained_by", "evaluations"] {
            assert!(!entry[field].is_null(), "{file}: no {field}");
        }
        let path = format!("{}/www/agents/{file}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).expect("agent file");
        let (agent, policy) = AgentFile::from_json(&text).expect("a valid agent file");
        assert_eq!(
            entry["method"].as_str(),
            Some(agent.config.method.name()),
            "{file}"
        );
        // One evaluation per grass rule, on the test tracks: the page labels the agent with the
        // one of the rule in force.
        let evaluations = entry["evaluations"].as_array().expect("evaluations");
        let rules: Vec<_> = evaluations
            .iter()
            .map(|e| e["grass_terminates"].as_bool().expect("grass_terminates"))
            .collect();
        assert_eq!(rules, [false, true], "{file}: gym's rule, then the paper's");
        for (eval, &grass_terminates) in evaluations.iter().zip(&rules) {
            let (lo, hi) = seeds(eval);
            assert_eq!(
                (lo, hi - lo),
                (
                    DEVELOPMENT_TRACKS.seed_start,
                    DEVELOPMENT_TRACKS.episodes.into()
                ),
                "{file}: evaluated on the test tracks"
            );
            if let Some(picked) = entry.get("picked_on") {
                let (plo, phi) = seeds(picked);
                assert!(
                    phi <= lo || plo >= hi,
                    "{file} was picked on its evaluation tracks"
                );
            }
            let command = eval["command"].as_str().expect("command");
            assert_eq!(
                command.contains("--no-grass-termination"),
                !grass_terminates,
                "{file}: the command says the rule"
            );
            let cfg = EvalConfig {
                episodes: (hi - lo) as u32,
                seed_start: lo,
                grass_terminates,
                ..EvalConfig::default()
            };
            let report =
                evaluate(&mut Driver::from_file(&agent, policy.clone()), &cfg).expect("evaluates");
            let m = &eval["metrics"];
            for (name, got) in [
                ("avg_gym_score", report.avg_gym_score),
                ("avg_length", report.avg_length),
                ("avg_speed", report.avg_speed),
                ("laps_completed", report.laps_completed),
            ] {
                let want = m[name].as_f64().unwrap_or(f64::NAN);
                assert!(
                    (got - want).abs() < 1e-9,
                    "{file}, grass ends a run: {grass_terminates}: {name} is {got}, index.json says {want}"
                );
            }
        }
    }
}
