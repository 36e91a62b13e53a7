//! The wasm-bindgen facade, run as wasm on node (`make test-wasm-node`).
//! Not `run_in_browser`: node is enough for everything that does not draw, and is fast.
#![cfg(target_arch = "wasm32")]

use ensemble_racer::web::{track_geometry, FLOATS_PER_QUAD};
use wasm_bindgen::JsValue;
use wasm_bindgen_test::wasm_bindgen_test;

fn message(err: wasm_bindgen::JsError) -> String {
    let value = JsValue::from(err);
    js_sys::Reflect::get(&value, &JsValue::from_str("message"))
        .ok()
        .and_then(|m| m.as_string())
        .unwrap_or_default()
}

#[wasm_bindgen_test]
fn same_seed_gives_the_same_geometry() {
    let a = track_geometry(7.0).expect("seed 7 is valid");
    let b = track_geometry(7.0).expect("seed 7 is valid");
    assert_eq!(a.tiles(), b.tiles());
    assert_eq!(a.kerbs(), b.kerbs());
    assert_eq!(a.kerb_red(), b.kerb_red());
    assert_eq!(a.start(), b.start());
}

#[wasm_bindgen_test]
fn geometry_is_laid_out_in_whole_quads() {
    let g = track_geometry(1.0).expect("seed 1 is valid");
    assert!(
        g.tile_count() > 100,
        "a CarRacing track has hundreds of tiles"
    );
    assert_eq!(g.tiles().len(), FLOATS_PER_QUAD * g.tile_count());
    assert_eq!(g.kerbs().len(), FLOATS_PER_QUAD * g.kerb_red().len());
    assert_eq!(g.start().len(), 3);
    assert!(g.length_m() > 0.0 && g.attempts() >= 1);
}

#[wasm_bindgen_test]
fn different_seeds_give_different_tracks() {
    let a = track_geometry(1.0).expect("valid");
    let b = track_geometry(2.0).expect("valid");
    assert_ne!(a.tiles(), b.tiles());
}

#[wasm_bindgen_test]
fn bad_seeds_are_errors_not_panics() {
    for bad in [-1.0, 0.5, f64::NAN, f64::INFINITY, 1e300] {
        let err = track_geometry(bad).expect_err("bad seed must be rejected");
        assert!(message(err).contains("seed must be a whole number"));
    }
}

/// The message of the error `result` must be.
fn rejection<T>(result: Result<T, wasm_bindgen::JsError>) -> String {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(err) => message(err),
    }
}

// ---------------------------------------------------------------------------------------------
// The playground's facade: trainer, race, evaluator, agent checks.

use ensemble_racer::web::{
    agent_info, car_view_fields, preset_config, WasmEvaluator, WasmRace, WasmTrainer, CAR_VIEW_LEN,
};

/// A JavaScript number.
fn num(x: f64) -> JsValue {
    JsValue::from_f64(x)
}

/// A JavaScript Float32Array of `xs`.
fn numbers(xs: &[f32]) -> JsValue {
    js_sys::Float32Array::from(xs).into()
}

/// The sensor preset with a replay buffer small enough for a test.
fn small_config(method: &str) -> String {
    let mut cfg: serde_json::Value =
        serde_json::from_str(&preset_config(JsValue::from_str(method)).expect("known method"))
            .expect("JSON");
    cfg["policy"]["net"]["buffer_capacity"] = 2000.into();
    cfg["warmup_steps"] = 100.into();
    cfg.to_string()
}

#[wasm_bindgen_test]
fn bad_training_configs_are_errors_with_messages() {
    let text = |t: &str| JsValue::from_str(t);
    assert!(rejection(WasmTrainer::new(text("not json"))).contains("not valid JSON"));
    assert!(rejection(WasmTrainer::new(text(
        r#"{"method": "sensor", "episodes": "many"}"#
    )))
    .contains("invalid type"));
    assert!(rejection(WasmTrainer::new(text(
        r#"{"method": "sensor", "episodes": 0}"#
    )))
    .contains("episodes must be a whole number from 1 to"));
    assert!(rejection(WasmTrainer::new(text(
        r#"{"method": "ensemble", "policy": {"ensemble_size": 12}}"#
    )))
    .contains("ensemble_size"));
    // Not an object, no method, an unknown key, a size past the budget.
    assert!(rejection(WasmTrainer::new(text("5"))).contains("must be a JSON object"));
    assert!(rejection(WasmTrainer::new(text("{}"))).contains("needs a 'method'"));
    let m = rejection(WasmTrainer::new(text(
        r#"{"method": "sensor", "epsiodes": 5}"#,
    )));
    assert!(m.contains("did you mean 'episodes'"), "{m}");
    assert!(rejection(WasmTrainer::new(text(
        r#"{"method": "sensor", "policy": {"net": {"buffer_capacity": 100000000}}}"#
    )))
    .contains("GiB one run may use"));
    // What is not text is refused, not trapped on.
    assert!(rejection(WasmTrainer::new(JsValue::from_f64(5.0))).contains("must be a string"));
    assert!(rejection(WasmTrainer::new(js_sys::Object::new().into())).contains("must be a string"));
    assert!(rejection(preset_config(text("pixels"))).contains("unknown method"));
    assert!(rejection(preset_config(JsValue::from_f64(5.0))).contains("must be a string"));
}

#[wasm_bindgen_test]
fn the_trainer_runs_reports_and_takes_new_stages() {
    let mut t = WasmTrainer::new(JsValue::from_str(&small_config("ensemble"))).expect("valid");
    let logs: Vec<serde_json::Value> =
        serde_json::from_str(&t.run(num(300.0)).expect("runs")).expect("JSON");
    assert!(t.total_steps() == 300.0 && logs.len() as u32 == t.episodes_done());
    assert_eq!(t.speed_cap(), 40.0);
    let mut stages: serde_json::Value =
        serde_json::from_str(&t.config_json().expect("config")).expect("JSON");
    stages = stages["stages"].take();
    stages["speed_cap"] = 35.0.into();
    t.set_stages(JsValue::from_str(&stages.to_string()))
        .expect("valid stages");
    assert_eq!(t.speed_cap(), 35.0);
    stages["speed_cap"] = (-1.0).into();
    assert!(rejection(t.set_stages(JsValue::from_str(&stages.to_string()))).contains("speed_cap"));
    assert!(
        rejection(t.set_stages(JsValue::from_str(r#"{"speed_cap": "fast"}"#)))
            .contains("stage configuration: speed_cap: invalid type")
    );
    assert!(rejection(t.set_stages(js_sys::Object::new().into())).contains("must be a string"));
    assert!(rejection(t.run(num(-1.0))).contains("whole number from 0"));
    assert!(rejection(t.run(JsValue::from_str("5"))).contains("must be a number, got string"));
    assert!(rejection(t.run_for(num(61.0))).contains("from 0 to 60"));

    t.view_ptr().expect("view");
    assert_eq!(t.view_len(), CAR_VIEW_LEN);
    assert_eq!(car_view_fields().len(), CAR_VIEW_LEN);
    t.scene_ptr().expect("scene");
    let json = t.agent_json().expect("agent");
    assert!(agent_info(JsValue::from_str(&json))
        .expect("valid agent")
        .contains("\"members\":5"));
}

#[wasm_bindgen_test]
fn races_and_evaluations_refuse_what_is_not_an_agent() {
    assert!(rejection(agent_info(JsValue::from_str("{}"))).contains("not an ensemble-racer agent"));
    assert!(rejection(agent_info(js_sys::Object::new().into())).contains("must be a string"));
    let other_version = r#"{"format": "ensemble-racer-agent", "version": 99}"#;
    assert!(rejection(agent_info(JsValue::from_str(other_version)))
        .contains("version 99 is not supported"));
    assert!(rejection(WasmEvaluator::for_agent(
        JsValue::from_str("[1, 2]"),
        num(3.0),
        num(0.0),
        JsValue::FALSE
    ))
    .contains("agent file"));
    assert!(rejection(WasmEvaluator::for_agent(
        js_sys::Object::new().into(),
        num(2.0),
        num(0.0),
        JsValue::FALSE
    ))
    .contains("must be a string"));

    let trainer = WasmTrainer::new(JsValue::from_str(&small_config("sensor"))).expect("valid");
    let mut race = WasmRace::new(false, 200.0).expect("race");
    assert!(
        rejection(race.add_agent(JsValue::from_str("{\"format\": 1}")))
            .contains("not an ensemble-racer agent")
    );
    assert!(rejection(race.add_agent(js_sys::Object::new().into())).contains("must be a string"));
    assert!(rejection(WasmRace::new(false, -1.0)).contains("whole number from 1"));
    assert!(rejection(race.start(num(1.0))).contains("add at least one car"));
    race.add_trainer_agent(&trainer).expect("agent");
    race.add_human().expect("human");
    assert!(rejection(race.start(num(-1.0))).contains("seed must be a whole number"));
    race.start(num(1.0)).expect("starts");
    assert!(rejection(race.add_human()).contains("before start"));
    for _ in 0..20 {
        race.step(numbers(&[0.0, 1.0, 0.0])).expect("steps");
    }
    assert!(rejection(race.step(numbers(&[0.0]))).contains("[steer, gas, brake]"));
    assert!(rejection(race.step(JsValue::NULL)).contains("must be an array of 3 numbers, got null"));
    race.view_ptr().expect("view");
    assert_eq!(race.view_len(), 2 * CAR_VIEW_LEN);
    assert!(race.is_agent(num(0.0)).expect("car 0") && !race.is_agent(num(1.0)).expect("car 1"));
    assert!(rejection(race.is_agent(num(4.0))).contains("car must be a whole number from 0 to 3"));

    let mut eval = WasmEvaluator::for_trainer(&trainer, num(1.0), num(0.0), JsValue::FALSE)
        .expect("evaluator");
    while !eval.finished() {
        eval.run(num(500.0)).expect("evaluates");
    }
    assert!(eval.report_json().expect("report").contains("avg_length"));
}

#[wasm_bindgen_test]
fn a_saved_run_continues_from_its_agent_and_logs_and_refuses_damage() {
    let mut cfg: serde_json::Value = serde_json::from_str(&small_config("sensor")).expect("JSON");
    cfg["episodes"] = 5.into();
    cfg["max_steps"] = 30.into();
    let mut t = WasmTrainer::new(JsValue::from_str(&cfg.to_string())).expect("valid");
    let mut logs = Vec::new();
    while t.episodes_done() < 2 {
        logs.extend(
            serde_json::from_str::<Vec<serde_json::Value>>(&t.run(num(1.0)).expect("runs"))
                .expect("JSON"),
        );
    }
    let agent = t.agent_json().expect("agent");
    let logs = serde_json::Value::from(logs).to_string();
    let text = |t: &str| JsValue::from_str(t);
    let mut resumed = WasmTrainer::from_agent(text(&agent), text(&logs)).expect("resumes");
    assert_eq!(resumed.episodes_done(), 2);
    assert_eq!(resumed.total_steps(), t.total_steps());
    let more: Vec<serde_json::Value> =
        serde_json::from_str(&resumed.run(num(1000.0)).expect("runs")).expect("JSON");
    assert_eq!(more.first().map(|l| l["episode"].clone()), Some(2.into()));
    assert!(resumed.finished() && resumed.episodes_done() == 5);
    // Damage of every kind is a message, never a trap.
    assert!(
        rejection(WasmTrainer::from_agent(text("garbage"), text(&logs)))
            .contains("not an ensemble-racer agent")
    );
    assert!(
        rejection(WasmTrainer::from_agent(text(&agent), text("garbage")))
            .contains("bad episode logs")
    );
    assert!(rejection(WasmTrainer::from_agent(
        text(&agent),
        text(r#"[{"episode": "one"}]"#)
    ))
    .contains("bad episode logs"));
    assert!(rejection(WasmTrainer::from_agent(text(&agent), text("[]")))
        .contains("logs (0) do not match"));
    // The logs are read strictly: a key twice, or one an EpisodeLog does not have.
    let twice = logs.replacen("\"episode\":0", "\"episode\":0,\"episode\":0", 1);
    let m = rejection(WasmTrainer::from_agent(text(&agent), text(&twice)));
    assert!(m.contains("duplicate field `episode`"), "{m}");
    let extra = logs.replacen("\"episode\":0", "\"episode\":0,\"gym_scor\":1", 1);
    let m = rejection(WasmTrainer::from_agent(text(&agent), text(&extra)));
    assert!(
        m.contains("unknown key '[0].gym_scor' (did you mean '[0].gym_score'?)"),
        "{m}"
    );
    assert!(
        rejection(WasmTrainer::from_agent(JsValue::from_f64(1.0), text(&logs)))
            .contains("must be a string")
    );
    assert!(rejection(WasmTrainer::from_agent(
        text(&agent),
        js_sys::Object::new().into()
    ))
    .contains("must be a string"));
}
