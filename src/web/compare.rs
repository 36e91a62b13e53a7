//! Compare mode's limits: how many runs the page trains side by side (one worker each) and
//! whether their configurations fit the memory budget together. The page asks
//! [`compare_budget`] before it starts any worker, so a comparison that cannot fit is refused
//! with the number of its runs that would.

use crate::json::ToJson;
use wasm_bindgen::prelude::*;

use super::{js_error, text_arg, to_json};
use crate::config::budget::MEMORY_BUDGET_BYTES;
use crate::config::json::config_from_json;
use crate::config::TrainConfig;

/// Fewest runs a comparison trains.
pub const MIN_COMPARED_RUNS: usize = 2;
/// Most runs a comparison trains (one worker each; the page also keeps one core for itself).
pub const MAX_COMPARED_RUNS: usize = 4;

/// What [`compare_budget`] answers.
#[derive(Clone, Debug, PartialEq, Eq, ToJson)]
#[json(rename_all = "camelCase")]
pub struct CompareFit {
    /// How many runs were asked for.
    pub runs: usize,
    /// How many of them, in order, fit the budget together.
    pub fits: usize,
    /// What all of them plan for together, bytes.
    pub need_bytes: u64,
    /// The budget all of them share, bytes ([`MEMORY_BUDGET_BYTES`]).
    pub budget_bytes: u64,
    /// Why the comparison is refused, in one line ("" when it fits).
    pub message: String,
}

fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / f64::from(1u32 << 30))
}

fn count_message(runs: usize) -> String {
    format!("a comparison trains {MIN_COMPARED_RUNS} to {MAX_COMPARED_RUNS} runs, got {runs}")
}

/// Whether `configs` (each already valid on its own) fit [`MEMORY_BUDGET_BYTES`] together.
pub fn compare_fit(configs: &[TrainConfig]) -> CompareFit {
    let mut need = 0u64;
    let mut fits = 0;
    for cfg in configs {
        need = need.saturating_add(cfg.memory_estimate().total());
        if need <= MEMORY_BUDGET_BYTES {
            fits += 1;
        }
    }
    let runs = configs.len();
    let message = if !(MIN_COMPARED_RUNS..=MAX_COMPARED_RUNS).contains(&runs) {
        count_message(runs)
    } else if fits < runs {
        format!(
            "these {runs} runs need about {} together, more than the {} this tab may use for all \
             of them: {fits} of them fit",
            gib(need),
            gib(MEMORY_BUDGET_BYTES)
        )
    } else {
        String::new()
    };
    CompareFit {
        runs,
        fits,
        need_bytes: need,
        budget_bytes: MEMORY_BUDGET_BYTES,
        message,
    }
}

/// Reads `configs_json` (a JSON array of TrainConfig objects, as the page would send each
/// worker) and checks each one, then all of them together.
pub fn compare_budget_of(configs_json: &str) -> Result<CompareFit, String> {
    let values: Vec<serde_json::Value> = serde_json::from_str(configs_json)
        .map_err(|e| format!("the compared runs must be a JSON array of configurations: {e}"))?;
    if values.len() > MAX_COMPARED_RUNS {
        return Err(count_message(values.len()));
    }
    let configs = values
        .iter()
        .enumerate()
        .map(|(i, v)| {
            config_from_json(&v.to_string(), None).map_err(|e| format!("run {}: {e}", i + 1))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(compare_fit(&configs))
}

/// Whether the runs `configsJson` (a JSON array of TrainConfig objects) can be compared: JSON
/// `{ runs, fits, needBytes, budgetBytes, message }`, `message` "" when they fit together, else
/// why not and how many fit. A configuration that is wrong on its own is an error naming it.
#[wasm_bindgen(js_name = compareBudget)]
pub fn compare_budget(configs_json: JsValue) -> Result<String, JsError> {
    let text = text_arg(&configs_json, "the compared runs").map_err(js_error)?;
    to_json(&compare_budget_of(&text).map_err(js_error)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Method;

    #[test]
    fn runs_that_fit_alone_can_be_refused_together_with_the_number_that_fits() {
        let mut big = TrainConfig::preset(Method::Sensor);
        let one = big.memory_estimate().total();
        // As large a replay as leaves one run just under half the budget.
        let per = big.memory_estimate().replay / big.policy.net.buffer_capacity as u64;
        big.policy.net.buffer_capacity =
            ((MEMORY_BUDGET_BYTES / 2 - (one - per * big.policy.net.buffer_capacity as u64)) / per
                - 1) as usize;
        assert!(big.validate().is_ok());
        let two = compare_fit(&[big.clone(), big.clone()]);
        assert_eq!((two.fits, two.message.as_str()), (2, ""));
        let three = compare_fit(&[big.clone(), big.clone(), big.clone()]);
        assert_eq!(three.fits, 2);
        assert!(
            three.message.contains("these 3 runs need about")
                && three.message.ends_with("2 of them fit"),
            "{}",
            three.message
        );
    }

    #[test]
    fn presets_fit_four_together_and_counts_outside_two_to_four_are_refused() {
        let presets: Vec<_> = [
            Method::Laps,
            Method::Sensor,
            Method::Bootstrap,
            Method::Ensemble,
        ]
        .map(TrainConfig::preset)
        .to_vec();
        assert_eq!(compare_fit(&presets).message, "");
        assert!(compare_fit(&presets[..1])
            .message
            .contains("2 to 4 runs, got 1"));
        let json =
            serde_json::to_string(&vec![serde_json::json!({"method": "sensor"}); 5]).unwrap();
        assert!(compare_budget_of(&json).unwrap_err().contains("got 5"));
        let err = compare_budget_of(r#"[{"method": "sensor"}, {"episodes": 0}]"#).unwrap_err();
        assert!(err.starts_with("run 2: "), "{err}");
        assert!(compare_budget_of("{}").is_err());
    }
}
