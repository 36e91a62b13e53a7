//! The paper's Table V rows for the page's results table, from the one place the Rust report
//! keeps them ([`crate::experiment::variants`], the rows docs/table5.md prints beside ours).

use crate::json::ToJson;
use wasm_bindgen::prelude::*;

use super::to_json;
use crate::config::Method;

/// One row of the paper's Table V.
#[derive(Debug, PartialEq, ToJson)]
pub struct PaperRow {
    /// The row's key in `racer table5` (`cnn`, `sensor`, …).
    pub key: String,
    /// The row's label, as docs/table5.md prints it.
    pub label: String,
    /// The method the row trains.
    pub method: Method,
    /// The paper's "average reward": the f1 sum over an episode.
    pub reward: f64,
    /// The paper's average episode length, ticks.
    pub length: f64,
    /// The paper's average speed, as it prints it.
    pub speed: f64,
}

/// Every Table V row that has the paper's numbers, in the table's order.
pub fn paper_rows() -> Vec<PaperRow> {
    // The training budget changes the rows' configurations, never the paper's numbers.
    crate::experiment::variants(1)
        .into_iter()
        .filter_map(|v| {
            let (reward, length, speed) = v.paper?;
            Some(PaperRow {
                key: v.key,
                label: v.label,
                method: v.config.method,
                reward,
                length,
                speed,
            })
        })
        .collect()
}

/// The paper's Table V rows as JSON `[{ key, label, method, reward, length, speed }]` (see
/// [`PaperRow`]): the page shows them beside its own evaluations.
#[wasm_bindgen(js_name = paperTable)]
pub fn paper_table() -> Result<String, JsError> {
    to_json(&paper_rows())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_rows_are_the_five_methods_of_table_v() {
        let rows = paper_rows();
        let methods: Vec<Method> = rows.iter().map(|r| r.method).collect();
        assert_eq!(
            methods,
            [
                Method::Cnn,
                Method::Sensor,
                Method::Bootstrap,
                Method::Multistage,
                Method::Ensemble
            ]
        );
        assert_eq!(
            (rows[0].reward, rows[0].length, rows[0].speed),
            (23313.0, 104.0, 25.6)
        );
        assert!(crate::json::to_string(&rows).contains("\"method\":\"ensemble\""));
    }
}
