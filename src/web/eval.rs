//! Evaluation for the page's worker (the Table V metrics and Fig. 4 bins over unseen tracks,
//! advanced in chunks for a progress bar), and the check an uploaded agent file passes before
//! anything on the page changes.

use crate::json::ToJson;
use wasm_bindgen::prelude::*;

use super::args::{count_arg, flag_arg, seed_arg};
use super::{js_error, to_json, WasmTrainer, MAX_STEPS_PER_CALL};
use crate::agent::{AgentFile, Driver, EvalConfig, Evaluator, Policy};
use crate::config::Method;

/// What the page shows about an agent file before using it.
#[derive(ToJson)]
struct AgentInfo {
    method: Method,
    backbone: crate::config::preset::Backbone,
    members: usize,
    features: crate::config::features::FeatureSet,
    speed_cap: Option<f64>,
    summary: crate::agent::file::TrainingSummary,
}

fn info(file: &AgentFile, policy: &Policy) -> AgentInfo {
    AgentInfo {
        method: file.config.method,
        backbone: file.config.policy.backbone,
        members: policy.members(),
        features: file.config.features,
        speed_cap: file.config.stages.final_speed_cap(),
        summary: file.summary.clone(),
    }
}

/// Checks `agent_json` fully (format, version, shapes) and returns a summary as JSON:
/// `{ method, backbone, members, features, speed_cap, summary }`. A file that is not an agent
/// or is for another version is an error whose message says so.
#[wasm_bindgen(js_name = agentInfo)]
pub fn agent_info(agent_json: JsValue) -> Result<String, JsError> {
    let text = super::text_arg(&agent_json, "the agent file").map_err(js_error)?;
    let (file, policy) = AgentFile::for_driving(&text).map_err(js_error)?;
    to_json(&info(&file, &policy))
}

/// An evaluation in progress.
#[wasm_bindgen]
pub struct WasmEvaluator {
    evaluator: Evaluator,
    driver: Driver,
}

/// Most episodes one evaluation runs.
pub const MAX_EVAL_EPISODES: u32 = 100_000;

/// The evaluation `forAgent` and `forTrainer` ask for, read from JavaScript without coercion
/// (a `valueOf` there could free the trainer that `forTrainer` has borrowed).
fn eval_config(
    episodes: &JsValue,
    seed_start: &JsValue,
    grass_ends: &JsValue,
) -> Result<EvalConfig, JsError> {
    Ok(EvalConfig {
        episodes: count_arg(episodes, "episodes", 1, MAX_EVAL_EPISODES)?,
        seed_start: seed_arg(seed_start)?,
        grass_terminates: flag_arg(grass_ends, "grass_ends")?,
        ..EvalConfig::default()
    })
}

#[wasm_bindgen]
impl WasmEvaluator {
    /// Evaluates the agent in `agent_json` on `episodes` tracks (1 to [`MAX_EVAL_EPISODES`])
    /// from seed `seed_start` (unseen: training tracks live above 2^63); with `grass_ends` (true
    /// or false) a car on the grass ends its episode (the paper's rule), without it the episode
    /// goes on (gym's).
    #[wasm_bindgen(js_name = forAgent)]
    pub fn for_agent(
        agent_json: JsValue,
        #[wasm_bindgen(unchecked_param_type = "number")] episodes: JsValue,
        #[wasm_bindgen(unchecked_param_type = "number")] seed_start: JsValue,
        #[wasm_bindgen(unchecked_param_type = "boolean")] grass_ends: JsValue,
    ) -> Result<WasmEvaluator, JsError> {
        let config = eval_config(&episodes, &seed_start, &grass_ends)?;
        let text = super::text_arg(&agent_json, "the agent file").map_err(js_error)?;
        let (file, policy) = AgentFile::for_driving(&text).map_err(js_error)?;
        Ok(WasmEvaluator {
            evaluator: Evaluator::new(config).map_err(js_error)?,
            driver: Driver::from_file(&file, policy),
        })
    }

    /// Evaluates `trainer`'s policy as it is now (`grass_ends` as in `forAgent`).
    #[wasm_bindgen(js_name = forTrainer)]
    pub fn for_trainer(
        trainer: &WasmTrainer,
        #[wasm_bindgen(unchecked_param_type = "number")] episodes: JsValue,
        #[wasm_bindgen(unchecked_param_type = "number")] seed_start: JsValue,
        #[wasm_bindgen(unchecked_param_type = "boolean")] grass_ends: JsValue,
    ) -> Result<WasmEvaluator, JsError> {
        let config = eval_config(&episodes, &seed_start, &grass_ends)?;
        let driver = trainer.trainer().driver().map_err(js_error)?;
        Ok(WasmEvaluator {
            evaluator: Evaluator::new(config).map_err(js_error)?,
            driver,
        })
    }

    /// Runs up to `ticks` env steps (a whole number from 0 to [`MAX_STEPS_PER_CALL`]).
    pub fn run(
        &mut self,
        #[wasm_bindgen(unchecked_param_type = "number")] ticks: JsValue,
    ) -> Result<(), JsError> {
        let ticks = count_arg(&ticks, "run's ticks", 0, MAX_STEPS_PER_CALL)?;
        self.evaluator
            .run(&mut self.driver, ticks)
            .map_err(js_error)
    }

    /// Share of episodes done, 0–1.
    #[wasm_bindgen(getter)]
    pub fn progress(&self) -> f64 {
        self.evaluator.progress()
    }

    /// True when every episode has run.
    #[wasm_bindgen(getter)]
    pub fn finished(&self) -> bool {
        self.evaluator.finished()
    }

    /// What this evaluation drives, as JSON `{ episodes, seed_start, grass_terminates,
    /// max_steps }`: the page captions its results with it.
    #[wasm_bindgen(js_name = configJson)]
    pub fn config_json(&self) -> Result<String, JsError> {
        to_json(self.evaluator.config())
    }

    /// The EvalReport over the episodes done so far, as JSON (Table V metrics, terminations,
    /// Fig. 4 bins as `{ lo, hi, sums, counts }`).
    #[wasm_bindgen(js_name = reportJson)]
    pub fn report_json(&self) -> Result<String, JsError> {
        to_json(&self.evaluator.report())
    }
}
