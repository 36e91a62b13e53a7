//! `racer bench profile`: where each state-vector learner's update goes, from the spans of
//! [`crate::nn::profile`] (a build with the `profile` feature): each part's share of the update
//! time, its calls and microseconds per update, and the rest the spans leave out; beside it the
//! learner's rate, multiply-adds per update and share of this core's multiply-add ceiling, as
//! `racer bench learn` gives them (here with the spans' own small cost included).

use serde_json::{json, Map, Value};

use super::{round3, with_ceiling, Learner, LEARNERS};
use crate::nn::profile::{self, SpanTotal};
use crate::nn::NnError;

/// The span around each whole update ([`super::learn`]).
const UPDATE: &str = "update";

/// The profile of every state-vector learner of [`LEARNERS`], `seconds` in all.
pub fn bench_profile(seconds: f64, now: &dyn Fn() -> f64) -> Result<Value, NnError> {
    let state_vector: Vec<Learner> = LEARNERS.into_iter().filter(|l| l.0 != "cnn").collect();
    let (learners, peak) = with_ceiling(seconds, now, &state_vector, |&(_, share, learner)| {
        profile::take();
        let (t0, k0) = (now(), profile::ticks_now());
        let rate = learner(seconds * share, now)?;
        let (t1, k1) = (now(), profile::ticks_now());
        let us_per_tick = (t1 - t0) * 1e6 / (k1.saturating_sub(k0)).max(1) as f64;
        Ok((rate, parts(&profile::take(), us_per_tick)))
    })?;
    let mut out = Map::new();
    for (name, (rate, parts)) in learners {
        out.insert(
            name.into(),
            json!({
                "updates_per_s": rate.updates_per_s.round(),
                "macs_per_update": rate.macs_per_update.round() as u64,
                "of_peak": round3(rate.of_peak(peak)),
                "parts": parts,
            }),
        );
    }
    out.insert("peak_gmac_per_s".into(), json!(round3(peak)));
    Ok(Value::Object(out))
}

/// Each span's share of the update spans' time, calls and µs per update, largest first, then
/// `rest` (what no span covers inside the updates).
fn parts(spans: &[SpanTotal], us_per_tick: f64) -> Value {
    let Some(update) = spans.iter().find(|s| s.name == UPDATE) else {
        return json!([]);
    };
    let total = update.ticks.max(1) as f64;
    let updates = update.calls.max(1) as f64;
    let mut inside: Vec<&SpanTotal> = spans.iter().filter(|s| s.name != UPDATE).collect();
    inside.sort_by_key(|s| std::cmp::Reverse(s.ticks));
    let covered: u64 = inside.iter().map(|s| s.ticks).sum();
    let row = |name: &str, ticks: u64, calls: Option<u64>| {
        json!({
            "part": name,
            "share": round3(ticks as f64 / total),
            "calls_per_update": calls.map(|c| (c as f64 / updates * 10.0).round() / 10.0),
            "us_per_update": round3(ticks as f64 * us_per_tick / updates),
        })
    };
    let mut rows: Vec<Value> = inside
        .iter()
        .map(|s| row(s.name, s.ticks, Some(s.calls)))
        .collect();
    rows.push(row("rest", update.ticks.saturating_sub(covered), None));
    Value::Array(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_shares_of_the_update_time_largest_first_and_the_rest() {
        let spans = [
            SpanTotal {
                name: "products",
                ticks: 500,
                calls: 40,
            },
            SpanTotal {
                name: UPDATE,
                ticks: 1000,
                calls: 10,
            },
            SpanTotal {
                name: "Adam",
                ticks: 100,
                calls: 20,
            },
        ];
        let got = parts(&spans, 0.01);
        let got: Vec<(String, f64, Option<f64>, f64)> = got
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    r["part"].as_str().unwrap().to_string(),
                    r["share"].as_f64().unwrap(),
                    r["calls_per_update"].as_f64(),
                    r["us_per_update"].as_f64().unwrap(),
                )
            })
            .collect();
        assert_eq!(
            got,
            vec![
                ("products".to_string(), 0.5, Some(4.0), 0.5),
                ("Adam".to_string(), 0.1, Some(2.0), 0.1),
                ("rest".to_string(), 0.4, None, 0.4),
            ]
        );
        assert_eq!(
            parts(&spans[2..], 0.01),
            json!([]),
            "no update span, no parts"
        );
    }
}
