//! The compact agent file (agent::compact, docs/formats.md): it reads back bit for bit, an
//! actor-only one drives exactly as the full file does, malformed ones are refused in one line,
//! and every `watch` file of www/agents/index.json is its entry's `file` made compact and
//! actor-only (`BLESS_AGENTS=1 cargo test --release --test compact_agents` writes them).

use ensemble_racer::agent::compact::Parts;
use ensemble_racer::agent::AgentFile;
use serde_json::{json, Value};

const AGENTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/www/agents");

fn read(name: &str) -> String {
    std::fs::read_to_string(format!("{AGENTS}/{name}")).expect("agent file")
}

fn manifest() -> Vec<Value> {
    let index: Value = serde_json::from_str(&read("index.json")).expect("index.json");
    index["agents"].as_array().expect("agents").clone()
}

#[test]
fn a_compact_file_reads_back_bit_for_bit() {
    for entry in manifest() {
        let name = entry["file"].as_str().unwrap();
        let (file, _) = AgentFile::from_json(&read(name)).expect(name);
        let compact = file.to_compact_json(Parts::All).unwrap();
        assert!(
            compact.len() < read(name).len() * 3 / 4,
            "{name}: compact is smaller"
        );
        let (back, _) = AgentFile::from_json(&compact).expect(name);
        // Shortest round-trip text of every f32: equal text is equal bits, −0 included.
        assert_eq!(back.to_json().unwrap(), file.to_json().unwrap(), "{name}");
        assert_eq!(back.to_compact_json(Parts::All).unwrap(), compact, "{name}");
    }
}

/// States a driver sees: some normalised-looking vectors, the same for both drivers.
fn states(dim: usize) -> Vec<Vec<f32>> {
    (0..50)
        .map(|k| {
            (0..dim)
                .map(|i| ((k * 31 + i * 17) % 23) as f32 / 7.0 - 1.5)
                .collect()
        })
        .collect()
}

#[test]
fn every_watch_file_is_its_agents_actor_and_drives_as_the_full_file_does() {
    let bless = std::env::var_os("BLESS_AGENTS").is_some();
    let mut watched = 0;
    for entry in manifest() {
        let (Some(full), Some(watch)) = (entry["file"].as_str(), entry["watch"].as_str()) else {
            continue;
        };
        let (file, mut policy) = AgentFile::from_json(&read(full)).expect(full);
        let text = file.to_compact_json(Parts::Actor).unwrap() + "\n";
        if bless {
            std::fs::write(format!("{AGENTS}/{watch}"), &text).unwrap();
        }
        assert_eq!(
            read(watch),
            text,
            "{watch} is {full}'s actor (BLESS_AGENTS=1 rewrites it)"
        );
        let e = AgentFile::from_json(&text).unwrap_err().to_string();
        assert!(e.contains("holds the actor only"), "{e}");
        let (light, mut driver) = AgentFile::for_driving(&text).expect(watch);
        assert_eq!(light.config, file.config, "{watch}");
        assert_eq!(light.summary, file.summary, "{watch}");
        if entry["method"] != "cnn" {
            for s in states(file.config.features.dim()) {
                let (a, b) = (policy.act(&s).unwrap(), driver.act(&s).unwrap());
                assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "{watch}: {s:?}");
            }
        }
        watched += 1;
    }
    assert!(watched >= 1, "the laps agent at least has a watch file");
}

#[test]
fn a_malformed_compact_file_is_refused_in_one_line_naming_the_field() {
    let (file, _) = AgentFile::from_json(&read("laps.json")).unwrap();
    let good: Value = serde_json::from_str(&file.to_compact_json(Parts::Actor).unwrap()).unwrap();
    let bias = "/weights/actor/net/layers/0/bias";
    let with = |pointer: &str, v: Value| {
        let mut a = good.clone();
        *a.pointer_mut(pointer).expect(pointer) = v;
        a.to_string()
    };
    // 00 00 c0 7f: a quiet NaN.
    let nan = "AADAfw==";
    let mut no_actor = good.clone();
    no_actor["weights"].as_object_mut().unwrap().remove("actor");
    for (text, want) in [
        (
            with(bias, json!("not base64!")),
            "weights.actor.net.layers[0].bias: not base64 text",
        ),
        (
            with(bias, json!("AAAA")),
            "layers[0].bias: 3 bytes is not a whole number of f32 values",
        ),
        (
            with(bias, json!(nan)),
            "layers[0].bias: holds NaN or infinite values",
        ),
        (
            with(bias, json!([0.5])),
            "holds f32 values as base64 text, not an array",
        ),
        (with(bias, json!("AAAAAA==")), "bias"),
        (
            with("/parts", json!("critic")),
            "parts must be \"all\" or \"actor\", got \"critic\"",
        ),
        (
            with("/version", json!(2)),
            "compact agent file version 2 is not supported",
        ),
        (
            with("/version", json!("1")),
            "compact agent file version \"1\" is not supported",
        ),
        (no_actor.to_string(), "missing field `actor`"),
    ] {
        let e = AgentFile::for_driving(&text).unwrap_err().to_string();
        assert!(e.contains(want), "want {want:?}, got {e}");
        assert!(!e.contains('\n'), "one line: {e}");
    }
    let mut extra = good.clone();
    extra["comment"] = json!("hi");
    let e = AgentFile::for_driving(&extra.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown key 'comment'"), "{e}");
    let huge = format!(
        "{{\"format\": \"ensemble-racer-agent-compact\", \"x\": \"{}\"}}",
        "A".repeat(64 << 20)
    );
    let e = AgentFile::for_driving(&huge).unwrap_err().to_string();
    assert!(e.contains("longer than"), "{e}");
}
