//! The one list of the training configuration's tunable numbers: each field's key (as the page
//! and its links name it), where it lives in [`TrainConfig`]'s JSON, what it means, its unit,
//! its range, and whether 0 means "off" (`null` in the configuration). [`check`] enforces the
//! ranges for every configuration (`TrainConfig::validate`); the facade exports the list as
//! `configSchema()`, from which the page builds its fields and their validation, so no range
//! is written twice.

use serde::Serialize;
use serde_json::Value;

/// One tunable number of the configuration.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct FieldSpec {
    /// The page's and the link's name for it.
    pub key: &'static str,
    /// Where it is in the configuration's JSON.
    pub path: &'static [&'static str],
    /// What it does, in a sentence.
    pub doc: &'static str,
    /// Its unit ("" when it has none).
    pub unit: &'static str,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Whole numbers only.
    pub int: bool,
    /// 0 on the page means "off", `null` in the configuration.
    pub optional: bool,
    /// Takes effect on the running trainer's next tick (a stage setting).
    pub live: bool,
}

const fn field(
    key: &'static str,
    path: &'static [&'static str],
    doc: &'static str,
    unit: &'static str,
    (min, max): (f64, f64),
) -> FieldSpec {
    FieldSpec {
        key,
        path,
        doc,
        unit,
        min,
        max,
        int: false,
        optional: false,
        live: false,
    }
}

const fn int(mut f: FieldSpec) -> FieldSpec {
    f.int = true;
    f
}

const fn optional(mut f: FieldSpec) -> FieldSpec {
    f.optional = true;
    f
}

const fn live(mut f: FieldSpec) -> FieldSpec {
    f.live = true;
    f
}

const WEIGHT: (f64, f64) = (-1e4, 1e4);
const PROGRESS_WEIGHT: (f64, f64) = (-1e5, 1e5);

/// Every tunable number of the training configuration.
pub const FIELDS: &[FieldSpec] = &[
    int(field(
        "episodes",
        &["episodes"],
        "How many training episodes to run.",
        "",
        (1.0, super::training::MAX_EPISODES as f64),
    )),
    int(field(
        "trainSeed",
        &["seed"],
        "Seeds the nets, the noise and replay sampling: the same seed trains the same agent.",
        "",
        (0.0, 9_007_199_254_740_991.0),
    )),
    int(field(
        "members",
        &["policy", "ensemble_size"],
        "Number of actors in the ensemble method.",
        "",
        (1.0, super::agent::MAX_ENSEMBLE as f64),
    )),
    live(optional(field(
        "speedCap",
        &["stages", "speed_cap"],
        "While faster than this the gas is cut (the paper's bootstrapping limit); 0 turns it off.",
        "m/s",
        (0.0, 100.0),
    ))),
    live(optional(field(
        "stage2SpeedCap",
        &["stages", "stage2_speed_cap"],
        "Speed cap after the stage switch; 0 turns it off.",
        "m/s",
        (0.0, 100.0),
    ))),
    live(optional(int(field(
        "stageSwitch",
        &["stages", "stage_switch"],
        "First episode trained on f2; 0 means a single stage. Must be below the episode count.",
        "",
        (0.0, super::training::MAX_EPISODES as f64),
    )))),
    live(field(
        "f1Speed",
        &["stages", "f1", "speed"],
        "f1: paid per m/s of speed.",
        "",
        WEIGHT,
    )),
    live(field(
        "f1Angle",
        &["stages", "f1", "angle"],
        "f1: charged per radian of heading.",
        "",
        WEIGHT,
    )),
    live(field(
        "f1Margin",
        &["stages", "f1", "margin"],
        "f1: charged per metre of |right − left| (being off-centre).",
        "",
        WEIGHT,
    )),
    live(field(
        "f1Grass",
        &["stages", "f1", "grass"],
        "f1: charged every tick on grass.",
        "",
        WEIGHT,
    )),
    live(field(
        "f2A",
        &["stages", "f2", "a"],
        "f2: weight of pointing along the road, a·(π/4 − |angle difference|).",
        "",
        WEIGHT,
    )),
    live(field(
        "f2B",
        &["stages", "f2", "b"],
        "f2: weight of centring, b·(c − |right − left|).",
        "",
        WEIGHT,
    )),
    live(field(
        "f2C",
        &["stages", "f2", "c"],
        "f2: the off-centre allowance in metres before centring costs.",
        "m",
        WEIGHT,
    )),
    live(field(
        "f2Grass",
        &["stages", "f2", "grass"],
        "f2: charged every tick on grass.",
        "",
        WEIGHT,
    )),
    live(field(
        "progressLap",
        &["stages", "progress", "lap"],
        "Progress reward: paid over one whole lap, in proportion to the distance driven along the \
         centre line (gym's tiles pay 1000).",
        "",
        PROGRESS_WEIGHT,
    )),
    live(field(
        "progressTiles",
        &["stages", "progress", "tiles"],
        "Progress reward: paid over all of a lap's tiles, each on its first visit (gym's own \
         reward, 1000), so a tile skipped by cutting a corner costs.",
        "",
        PROGRESS_WEIGHT,
    )),
    live(field(
        "progressTick",
        &["stages", "progress", "tick"],
        "Progress reward: charged every tick of 1/50 s (gym's 0.1), so slower is worse.",
        "",
        WEIGHT,
    )),
    live(field(
        "progressCrash",
        &["stages", "progress", "crash"],
        "Progress reward: charged once when the car leaves the road or stops making progress \
         (gym's 100).",
        "",
        PROGRESS_WEIGHT,
    )),
    field(
        "actorLr",
        &["policy", "net", "actor_lr"],
        "Adam step size of the actor(s).",
        "",
        (1e-7, 0.1),
    ),
    field(
        "criticLr",
        &["policy", "net", "critic_lr"],
        "Adam step size of the critic(s).",
        "",
        (1e-7, 0.1),
    ),
    field(
        "tau",
        &["policy", "net", "tau"],
        "How fast the target nets follow the learned nets (0 < τ ≤ 1).",
        "",
        (1e-5, 1.0),
    ),
    field(
        "gamma",
        &["policy", "net", "gamma"],
        "How much future reward counts (0 ≤ γ ≤ 1).",
        "",
        (0.0, 1.0),
    ),
    int(field(
        "batch",
        &["policy", "net", "batch_size"],
        "Transitions per gradient update.",
        "",
        (1.0, super::config::MAX_BATCH as f64),
    )),
    field(
        "sigma",
        &["noise", "sigma"],
        "Volatility of the Ornstein–Uhlenbeck exploration noise.",
        "",
        (0.0, 2.0),
    ),
    field(
        "theta",
        &["noise", "theta"],
        "Mean reversion of the exploration noise.",
        "",
        (0.0, 2.0),
    ),
    int(field(
        "crashReplay",
        &["crash_replay", "crash_replay_ticks"],
        "Ticks before a crash stored again (the paper's 50; 0 = off).",
        "",
        (0.0, 1000.0),
    )),
];

fn at<'a>(value: &'a Value, path: &[&str]) -> Option<&'a Value> {
    path.iter().try_fold(value, |v, k| v.get(k))
}

/// Checks every field of `config` (a TrainConfig as JSON) against its range; the error names
/// the field by its path.
pub fn check(config: &Value) -> Result<(), String> {
    for f in FIELDS {
        let Some(v) = at(config, f.path) else {
            continue;
        };
        if v.is_null() && f.optional {
            continue;
        }
        let name = f.path.join(".");
        let x = v
            .as_f64()
            .ok_or_else(|| format!("{name} must be a number, got {v}"))?;
        // Single-precision fields (rates, weights) come back a hair off their decimal value:
        // 0.1f32 is 0.10000000149. A relative slack of 1e-6 accepts them and nothing else.
        let slack = |b: f64| b.abs() * 1e-6;
        let inside = x >= f.min - slack(f.min) && x <= f.max + slack(f.max);
        if !inside || (f.optional && x == 0.0) || (f.int && x.fract() != 0.0) {
            // An optional field's "off" is null, so its range starts above 0.
            let lo = if f.optional && f.min == 0.0 {
                "0 (exclusive)".to_string()
            } else {
                f.min.to_string()
            };
            let unit = if f.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", f.unit)
            };
            return Err(format!(
                "{name} must be {}from {lo} to {}{unit}{}, got {x}",
                if f.int { "a whole number " } else { "" },
                f.max,
                if f.optional { " (or null for off)" } else { "" }
            ));
        }
    }
    Ok(())
}

/// The list as JSON, for `configSchema()`.
pub fn schema_json() -> Value {
    serde_json::to_value(FIELDS).unwrap_or(Value::Null)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::{Method, TrainConfig};

    #[test]
    fn every_field_is_in_every_preset_and_every_preset_is_in_range() {
        for m in Method::ALL {
            let v = serde_json::to_value(TrainConfig::preset(m)).unwrap();
            for f in FIELDS {
                assert!(at(&v, f.path).is_some(), "{m:?}: {}", f.key);
            }
            check(&v).unwrap_or_else(|e| panic!("{m:?}: {e}"));
        }
    }

    #[test]
    fn out_of_range_values_are_named_by_path() {
        let mut v = serde_json::to_value(TrainConfig::preset(Method::Bootstrap)).unwrap();
        v["stages"]["speed_cap"] = 150.0.into();
        assert!(check(&v)
            .unwrap_err()
            .starts_with("stages.speed_cap must be from 0 (exclusive) to 100 m/s"));
        v["stages"]["speed_cap"] = Value::Null;
        assert!(check(&v).is_ok(), "null is off");
        v["policy"]["net"]["gamma"] = 1.5.into();
        assert!(check(&v)
            .unwrap_err()
            .starts_with("policy.net.gamma must be from 0 to 1"));
        v["policy"]["net"]["gamma"] = 0.9.into();
        v["episodes"] = 2.5.into();
        assert!(check(&v).unwrap_err().contains("a whole number"));
    }
}
