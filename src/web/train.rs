//! Training for the page's worker: a [`Trainer`] (any method, the CNN included) advanced in time slices on the browser's clock,
//! with its configuration and episode logs crossing as JSON and its car drawn through
//! [`CarView`].

use wasm_bindgen::prelude::*;

use super::args::{count_arg, number_arg};
use super::snapshot::{CarView, Proposer};
use super::{js_error, to_json, MAX_SLICE_S, MAX_STEPS_PER_CALL};
use crate::agent::AgentFile;
use crate::config::features::Normalisation;
use crate::config::schema::MAX_EPISODES;
use crate::config::{Method, TrainConfig};
use crate::train::{EpisodeLog, Trainer};

/// The preset of `method` (a name in `catalogue().methods`: the paper's settings, or the laps recipe's)
/// as TrainConfig JSON: the page edits this object and passes it to `new WasmTrainer`.
#[wasm_bindgen(js_name = presetConfig)]
pub fn preset_config(method: JsValue) -> Result<String, JsError> {
    let method = super::text_arg(&method, "presetConfig's method").map_err(js_error)?;
    let method: Method = method.parse().map_err(|e: String| JsError::new(&e))?;
    to_json(&TrainConfig::preset(method))
}

/// Every tunable number of the training configuration (`config::schema::FIELDS`) as a JSON
/// array of `{ key, path, doc, unit, min, max, int, optional, live }`: the page's fields and
/// their validation come from it.
#[wasm_bindgen(js_name = configSchema)]
pub fn config_schema() -> Result<String, JsError> {
    to_json(&crate::config::schema::schema_json())
}

/// The warning for a speed cap that cannot finish a lap of `track_length_m` in `max_steps`
/// ticks, or "" when it can (see `config::stages::cap_warning`).
#[wasm_bindgen(js_name = capWarning)]
pub fn cap_warning(speed_cap: f64, max_steps: f64, track_length_m: f64) -> String {
    let Ok(max_steps) = super::count_from_js(max_steps, "max_steps", 1, u32::MAX) else {
        return String::new();
    };
    if !(speed_cap.is_finite() && speed_cap > 0.0 && track_length_m.is_finite()) {
        return String::new();
    }
    crate::config::stages::cap_warning(speed_cap, max_steps, track_length_m).unwrap_or_default()
}

/// Every pinned reference training run (one per method and option, `train::fingerprint`) in
/// this engine, as JSON `[{"name": "…", "fingerprint": "…", "expected": "…"}, …]` (16 hex digits
/// each): `expected` is the value the native and node tests assert, so equal strings show this
/// browser trains bit for bit what native code trains.
#[wasm_bindgen(js_name = referenceRuns)]
pub fn reference_runs() -> Result<String, JsError> {
    use crate::train::fingerprint::{reference_fingerprint, REFERENCE_RUNS};
    let mut runs = Vec::new();
    for (name, expected) in REFERENCE_RUNS {
        let got = reference_fingerprint(name).map_err(js_error)?;
        runs.push(serde_json::json!({
            "name": name,
            "fingerprint": format!("{got:016x}"),
            "expected": format!("{expected:016x}"),
        }));
    }
    Ok(serde_json::Value::from(runs).to_string())
}

/// The configuration of the pinned reference run `name` (`train::fingerprint::reference_config`)
/// as TrainConfig JSON: trained by a `WasmTrainer` anywhere (one worker of a comparison, say), its
/// `fingerprint()` must be the pinned value `referenceRuns()` names.
#[wasm_bindgen(js_name = referenceConfig)]
pub fn reference_config(name: JsValue) -> Result<String, JsError> {
    let name = super::text_arg(&name, "the reference run's name").map_err(js_error)?;
    let cfg = crate::train::fingerprint::reference_config(&name).ok_or_else(|| {
        JsError::new(&format!(
            "no reference run \"{}\"",
            crate::text::excerpt(&name)
        ))
    })?;
    to_json(&cfg)
}

/// A training run the worker advances slice by slice.
#[wasm_bindgen]
pub struct WasmTrainer {
    trainer: Trainer,
    norm: Normalisation,
    view: CarView,
}

impl WasmTrainer {
    /// The run for `cfg`.
    pub fn from_config(cfg: TrainConfig) -> Result<WasmTrainer, crate::config::TrainError> {
        let norm = Normalisation::for_features(cfg.features);
        Ok(WasmTrainer {
            trainer: Trainer::new(cfg)?,
            norm,
            view: CarView::default(),
        })
    }

    /// The run an agent file (JSON) and the run's episode logs (a JSON array of EpisodeLog, read
    /// strictly: a key given twice or one EpisodeLog lacks is refused) were saved from, continued
    /// ([`Trainer::resume`]): the file's own configuration, the episode counter after the logs,
    /// an empty replay buffer.
    pub fn from_saved(
        agent_json: &str,
        logs_json: &str,
    ) -> Result<WasmTrainer, crate::config::TrainError> {
        let (file, policy) = AgentFile::from_json(agent_json)?;
        let history: Vec<EpisodeLog> =
            crate::config::json::read_strict(logs_json).map_err(|e| {
                crate::config::TrainError::AgentFile(format!(
                    "bad episode logs of the saved run: {e}"
                ))
            })?;
        let norm = Normalisation::for_features(file.config.features);
        Ok(WasmTrainer {
            trainer: Trainer::resume(&file, policy, history)?,
            norm,
            view: CarView::default(),
        })
    }

    /// The library trainer, for the other facade pieces (watching, evaluating the current agent).
    pub fn trainer(&self) -> &Trainer {
        &self.trainer
    }
}

/// `object.method()` as a number, or None when it is not a function, throws or returns
/// something else. Every step is a catching call, so nothing the page defined unwinds through
/// the trainer's borrow.
fn call_number(object: &JsValue, method: &str) -> Option<f64> {
    let f = js_sys::Reflect::get(object, &JsValue::from_str(method)).ok()?;
    if !f.is_function() {
        return None;
    }
    js_sys::Function::from(f).call0(object).ok()?.as_f64()
}

/// Seconds on the page's clock: `performance.now()` where there is one (page, worker), else
/// `Date.now()`; None when neither gives a number.
fn now_s() -> Option<f64> {
    let global: JsValue = js_sys::global().into();
    let from = |name: &str, method: &str| {
        let object = js_sys::Reflect::get(&global, &JsValue::from_str(name)).ok()?;
        if object.is_object() || object.is_function() {
            call_number(&object, method).filter(|ms| ms.is_finite())
        } else {
            None
        }
    };
    from("performance", "now")
        .or_else(|| from("Date", "now"))
        .map(|ms| ms / 1000.0)
}

#[wasm_bindgen]
impl WasmTrainer {
    /// A fresh run from TrainConfig JSON (missing fields take the sensor preset; start from
    /// `presetConfig(method)` to get another method's). Refuses out-of-range settings.
    #[wasm_bindgen(constructor)]
    pub fn new(config_json: JsValue) -> Result<WasmTrainer, JsError> {
        let text = super::text_arg(&config_json, "the training configuration").map_err(js_error)?;
        // Fields left out come from the preset of the object's "method"; unknown keys, wrong
        // types and sizes past the memory budget are refused.
        let cfg = crate::config::json::config_from_json(&text, None).map_err(js_error)?;
        WasmTrainer::from_config(cfg).map_err(js_error)
    }

    /// The run that `agentJson` (an agent file, as `agentJson()` gives) and `logsJson` (that
    /// run's episode logs, a JSON array) were saved from, to train on: the next episode is the
    /// one after the logs, on the track the run would have used, with an empty replay buffer.
    /// Refuses files that do not load, logs that are not that run's, and non-strings.
    #[wasm_bindgen(js_name = fromAgent)]
    pub fn from_agent(agent_json: JsValue, logs_json: JsValue) -> Result<WasmTrainer, JsError> {
        let agent = super::text_arg(&agent_json, "the saved agent").map_err(js_error)?;
        let logs = super::text_arg(&logs_json, "the saved episode logs").map_err(js_error)?;
        WasmTrainer::from_saved(&agent, &logs).map_err(js_error)
    }

    /// Trains for about `seconds` (0 to [`MAX_SLICE_S`]) of wall-clock time on the page's
    /// clock; returns the episodes that ended, as a JSON array of EpisodeLog. A clock that gives
    /// no number (`performance.now` and `Date.now` replaced or throwing) is an error.
    #[wasm_bindgen(js_name = runFor)]
    pub fn run_for(
        &mut self,
        #[wasm_bindgen(unchecked_param_type = "number")] seconds: JsValue,
    ) -> Result<String, JsError> {
        let seconds = number_arg(&seconds, "runFor's seconds")?;
        if !(0.0..=MAX_SLICE_S).contains(&seconds) {
            return Err(JsError::new(&format!(
                "runFor's seconds must be from 0 to {MAX_SLICE_S}, got {seconds}"
            )));
        }
        let broken = std::cell::Cell::new(false);
        let clock = || {
            now_s().unwrap_or_else(|| {
                broken.set(true);
                f64::NAN
            })
        };
        let logs = self.trainer.run_for(seconds, &clock).map_err(js_error)?;
        if broken.get() {
            return Err(JsError::new(
                "runFor: neither performance.now() nor Date.now() gave a number",
            ));
        }
        to_json(&logs)
    }

    /// Runs at most `steps` env steps (a whole number from 0 to [`MAX_STEPS_PER_CALL`]; the
    /// real-time and 4× modes); returns ended episodes as JSON.
    pub fn run(
        &mut self,
        #[wasm_bindgen(unchecked_param_type = "number")] steps: JsValue,
    ) -> Result<String, JsError> {
        let steps = count_arg(&steps, "run's steps", 0, MAX_STEPS_PER_CALL)?;
        let logs = self.trainer.run(steps).map_err(js_error)?;
        to_json(&logs)
    }

    /// Gives the run `more` further episodes (a whole number from 1; the total at most
    /// [`MAX_EPISODES`]), so a finished run trains on.
    #[wasm_bindgen(js_name = addEpisodes)]
    pub fn add_episodes(
        &mut self,
        #[wasm_bindgen(unchecked_param_type = "number")] more: JsValue,
    ) -> Result<(), JsError> {
        let more = count_arg(&more, "addEpisodes' episodes", 1, MAX_EPISODES)?;
        self.trainer.add_episodes(more).map_err(js_error)
    }

    /// Sets rewards, stage switch and speed caps from a partial StageConfig JSON (what it leaves
    /// out keeps its value); the next tick uses them.
    #[wasm_bindgen(js_name = setStages)]
    pub fn set_stages(&mut self, stages_json: JsValue) -> Result<(), JsError> {
        let text = super::text_arg(&stages_json, "the stage configuration").map_err(js_error)?;
        // Only what the object names changes; unknown and repeated keys are refused.
        let stages = crate::config::json::stages_from_json(&self.trainer.config().stages, &text)
            .map_err(js_error)?;
        self.trainer.set_stages(stages).map_err(js_error)
    }

    /// The configuration in force, as JSON (run-time stage edits included).
    #[wasm_bindgen(js_name = configJson)]
    pub fn config_json(&self) -> Result<String, JsError> {
        to_json(self.trainer.config())
    }

    /// The speed cap of the stage the current episode is in, m/s (NaN when off).
    #[wasm_bindgen(js_name = speedCap)]
    pub fn speed_cap(&self) -> f64 {
        let t = &self.trainer;
        t.config()
            .stages
            .stage(t.episodes_done())
            .speed_cap
            .unwrap_or(f64::NAN)
    }

    /// The stage (1 or 2) of the current episode.
    pub fn stage(&self) -> u8 {
        let t = &self.trainer;
        t.config().stages.stage(t.episodes_done()).number
    }

    /// Episodes finished.
    #[wasm_bindgen(getter, js_name = episodesDone)]
    pub fn episodes_done(&self) -> u32 {
        self.trainer.episodes_done()
    }

    /// Env steps taken.
    #[wasm_bindgen(getter, js_name = totalSteps)]
    pub fn total_steps(&self) -> f64 {
        self.trainer.total_steps() as f64
    }

    /// Gradient updates made.
    #[wasm_bindgen(getter)]
    pub fn updates(&self) -> f64 {
        self.trainer.updates() as f64
    }

    /// Steps into the current episode.
    #[wasm_bindgen(getter, js_name = episodeSteps)]
    pub fn episode_steps(&self) -> u32 {
        self.trainer.env().steps()
    }

    /// How the episode on screen ended, or "Running" while it is under way (between the end of
    /// one episode and the first tick of the next, the env still holds the finished one).
    #[wasm_bindgen(getter)]
    pub fn termination(&self) -> String {
        format!("{:?}", self.trainer.env().termination())
    }

    /// True once every configured episode has run.
    #[wasm_bindgen(getter)]
    pub fn finished(&self) -> bool {
        self.trainer.finished()
    }

    /// The track being trained on, for drawing.
    pub fn geometry(&self) -> super::TrackGeometry {
        super::TrackGeometry::from_track(self.trainer.env().track())
    }

    /// Index of the last finished episode whose path `lastPath` holds (-1 before the first).
    #[wasm_bindgen(getter, js_name = lastPathEpisode)]
    pub fn last_path_episode(&self) -> f64 {
        self.trainer.last_path().map_or(-1.0, |(e, _)| f64::from(e))
    }

    /// The last finished episode's path: x, y, angle of car 0 after each tick, flattened.
    #[wasm_bindgen(js_name = lastPath)]
    pub fn last_path(&self) -> Vec<f32> {
        self.trainer
            .last_path()
            .map_or_else(Vec::new, |(_, p)| p.iter().flatten().copied().collect())
    }

    /// The track the last finished episode was trained on (see `lastPath`), for drawing.
    #[wasm_bindgen(js_name = lastPathGeometry)]
    pub fn last_path_geometry(&self) -> Result<super::TrackGeometry, JsError> {
        let (episode, _) = self
            .trainer
            .last_path()
            .ok_or_else(|| JsError::new("no episode has finished yet"))?;
        Ok(super::TrackGeometry::from_track(
            &self.trainer.track_of(episode),
        ))
    }

    /// Refreshes the car view (pose, visited tiles, each member's proposed action without noise)
    /// and returns its address (`f64`s, CAR_VIEW_LEN; read with `viewLen`).
    #[wasm_bindgen(js_name = viewPtr)]
    pub fn view_ptr(&mut self) -> Result<*const f64, JsError> {
        // Member actions need the nets' scratch space (&mut); the trainer lends its policy only
        // immutably, so a copy proposes them. A few times per drawn frame at most. The CNN
        // proposes nothing: it has one member and acts on frames.
        let mut policy = (!self.trainer.is_pixels()).then(|| self.trainer.policy().clone());
        let cfg = self.trainer.config();
        let proposer = policy.as_mut().map(|policy| Proposer {
            policy,
            features: cfg.features,
            normalisation: &self.norm,
            speed_cap: cfg.stages.stage(self.trainer.episodes_done()).speed_cap,
        });
        self.view
            .write_car(self.trainer.env(), 0, proposer)
            .map_err(js_error)?;
        Ok(self.view.buffer.as_ptr())
    }

    /// Number of `f64`s at `viewPtr`.
    #[wasm_bindgen(js_name = viewLen)]
    pub fn view_len(&self) -> usize {
        self.view.buffer.len()
    }

    /// Address of one byte per tile, 1 once any car touched it (valid until the next step).
    #[wasm_bindgen(js_name = touchedPtr)]
    pub fn touched_ptr(&self) -> *const u8 {
        self.trainer.env().tile_touched().as_ptr().cast()
    }

    /// Number of tiles at `touchedPtr`.
    #[wasm_bindgen(js_name = touchedLen)]
    pub fn touched_len(&self) -> usize {
        self.trainer.env().tile_touched().len()
    }

    /// Renders the agent's-eye 84 × 96 RGB picture; returns its address (SCENE_LEN bytes).
    #[wasm_bindgen(js_name = scenePtr)]
    pub fn scene_ptr(&mut self) -> Result<*const u8, JsError> {
        self.view
            .write_scene(self.trainer.env(), 0)
            .map_err(js_error)?;
        Ok(self.view.scene.as_ptr())
    }

    /// The fingerprint of every episode trained so far (`train::fingerprint::history_fingerprint`),
    /// as 16 hex digits: two runs with the same fingerprint trained the same bits.
    pub fn fingerprint(&self) -> String {
        let h = crate::train::fingerprint::history_fingerprint(self.trainer.history());
        format!("{h:016x}")
    }

    /// The agent as it is now, as agent-file JSON (for download and localStorage).
    #[wasm_bindgen(js_name = agentJson)]
    pub fn agent_json(&self) -> Result<String, JsError> {
        self.trainer
            .agent_file()
            .and_then(|f| f.to_json())
            .map_err(js_error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_json_round_trips_into_a_trainer() {
        let mut cfg = TrainConfig::preset(Method::Ensemble);
        cfg.policy.net.buffer_capacity = 1000;
        let mut t = WasmTrainer::from_config(cfg).expect("valid");
        t.trainer.run(30).expect("runs");
        assert_eq!(t.trainer.total_steps(), 30);
        assert_eq!(t.speed_cap(), 40.0);
    }

    #[test]
    fn the_last_finished_episode_leaves_its_path_on_its_own_track() {
        let mut cfg = TrainConfig::preset(Method::Laps);
        cfg.episodes = 3;
        cfg.max_steps = 40;
        cfg.policy.net.buffer_capacity = 1000;
        let mut t = WasmTrainer::from_config(cfg).expect("valid");
        assert_eq!(t.last_path_episode(), -1.0);
        while t.episodes_done() < 2 {
            t.trainer.run(1).expect("runs");
        }
        assert_eq!(t.last_path_episode(), 1.0);
        let path = t.last_path();
        let ticks = t.trainer.history()[1].length as usize;
        assert_eq!(path.len(), 3 * ticks);
        // The path starts at episode 1's start line, not at episode 0's or 2's.
        let track = t.trainer.track_of(1);
        let start = track.start().0;
        let first = glam::DVec2::new(f64::from(path[0]), f64::from(path[1]));
        assert!(first.distance(start) < 2.0, "{first} vs {start}");
        assert!(track_start_differs(&t, 0, start) && track_start_differs(&t, 2, start));
    }

    fn track_start_differs(t: &WasmTrainer, episode: u32, start: glam::DVec2) -> bool {
        t.trainer.track_of(episode).start().0.distance(start) > 1.0
    }

    #[test]
    fn a_finished_run_trains_the_episodes_it_is_given_more() {
        let mut cfg = TrainConfig::preset(Method::Sensor);
        cfg.episodes = 1;
        cfg.max_steps = 20;
        cfg.policy.net.buffer_capacity = 1000;
        let mut t = WasmTrainer::from_config(cfg).expect("valid");
        while !t.finished() {
            t.trainer.run(100).expect("runs");
        }
        assert_eq!(t.episodes_done(), 1);
        t.trainer.add_episodes(2).expect("two more");
        assert!(!t.finished());
        while !t.finished() {
            t.trainer.run(100).expect("runs");
        }
        assert_eq!(t.episodes_done(), 3);
        assert_eq!(t.trainer.config().episodes, 3);
        for bad in [0.0, -1.0, 1.5, f64::NAN, f64::INFINITY, 1e12] {
            assert!(
                super::super::count_from_js(bad, "episodes", 1, u32::MAX).is_err(),
                "{bad}"
            );
        }
        assert_eq!(
            super::super::count_from_js(7.0, "episodes", 1, u32::MAX),
            Ok(7)
        );
        assert!(t.trainer.add_episodes(0).is_err());
        assert!(
            t.trainer.add_episodes(999_998).is_err(),
            "past the 1,000,000 total"
        );
        assert_eq!(t.trainer.config().episodes, 3);
    }
}
