//! The one list of the training configuration's tunable numbers: each field's key (as the page
//! and its links name it), where it lives in [`crate::config::TrainConfig`]'s JSON, what it
//! means, its unit, its range, and whether 0 means "off" (`null` in the configuration).
//! [`check`] enforces the ranges for every configuration (`TrainConfig::validate`); the facade
//! exports the list as `configSchema()`, from which the page builds its fields and their
//! validation, so no range is written twice.

use crate::json::ToJson;
use serde_json::Value;

use crate::rl::ddpg::MAX_LAYER_WIDTH;

/// One tunable number of the configuration.
#[derive(Clone, Copy, Debug, ToJson)]
pub struct FieldSpec {
    /// The page's and the link's name for it.
    pub key: &'static str,
    /// The `racer train` option that sets it (`--speed-cap`).
    pub flag: &'static str,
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
    /// The configuration holds a list of such numbers (layer widths): the range is each one's.
    #[json(skip)]
    pub each: bool,
}

const fn field(
    key: &'static str,
    flag: &'static str,
    path: &'static [&'static str],
    doc: &'static str,
    unit: &'static str,
    (min, max): (f64, f64),
) -> FieldSpec {
    FieldSpec {
        key,
        flag,
        path,
        doc,
        unit,
        min,
        max,
        int: false,
        optional: false,
        live: false,
        each: false,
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

const fn each(mut f: FieldSpec) -> FieldSpec {
    f.each = true;
    f
}

/// A number only a configuration file sets (no page field, no `racer train` option).
const fn file_only(
    path: &'static [&'static str],
    doc: &'static str,
    unit: &'static str,
    range: (f64, f64),
) -> FieldSpec {
    field("", "", path, doc, unit, range)
}

/// Largest ensemble.
pub const MAX_ENSEMBLE: usize = 8;

/// Most episodes one run may be given, in total (the range of `episodes`, and the limit of
/// [`crate::train::Trainer::add_episodes`]).
pub const MAX_EPISODES: u32 = 1_000_000;

/// Largest seed a JavaScript number holds exactly (2^53 − 1): the page and its links carry seeds
/// as plain numbers, so larger ones would silently change on the way. Every seed (the CLI's,
/// files', the page's, Python's) is a whole number from 0 to this.
pub const MAX_SEED: u64 = (1 << 53) - 1;
/// [`MAX_SEED`] as a range bound.
pub const MAX_EXACT_SEED: f64 = MAX_SEED as f64;

/// Longest action repeat, ticks.
pub const MAX_ACTION_REPEAT: u32 = 8;

/// Longest episode, ticks (gym's is 1000): an episode's buffers are sized by it.
pub const MAX_EPISODE_TICKS: u32 = 100_000;

const WEIGHT: (f64, f64) = (-1e4, 1e4);
const PROGRESS_WEIGHT: (f64, f64) = (-1e5, 1e5);

/// Every tunable number of the training configuration.
pub const FIELDS: &[FieldSpec] = &[
    int(field(
        "episodes",
        "episodes",
        &["episodes"],
        "How many training episodes to run.",
        "",
        (1.0, MAX_EPISODES as f64),
    )),
    int(field(
        "trainSeed",
        "seed",
        &["seed"],
        "Seeds the nets, the noise and replay sampling: the same seed trains the same agent.",
        "",
        (0.0, MAX_EXACT_SEED),
    )),
    int(field(
        "members",
        "ensemble-size",
        &["policy", "ensemble_size"],
        "Number of actors in the ensemble method.",
        "",
        (1.0, MAX_ENSEMBLE as f64),
    )),
    live(optional(field(
        "speedCap",
        "speed-cap",
        &["stages", "speed_cap"],
        "While faster than this the gas is cut (the paper's bootstrapping limit); 0 turns it off.",
        "m/s",
        (0.0, 100.0),
    ))),
    live(optional(field(
        "stage2SpeedCap",
        "stage2-speed-cap",
        &["stages", "stage2_speed_cap"],
        "Speed cap after the stage switch; 0 turns it off.",
        "m/s",
        (0.0, 100.0),
    ))),
    live(optional(int(field(
        "stageSwitch",
        "stage-switch",
        &["stages", "stage_switch"],
        "First episode trained on f2; 0 means a single stage. Must be below the episode count.",
        "",
        (0.0, MAX_EPISODES as f64),
    )))),
    live(field(
        "f1Speed",
        "f1-speed",
        &["stages", "f1", "speed"],
        "f1: paid per m/s of speed.",
        "",
        WEIGHT,
    )),
    live(field(
        "f1Angle",
        "f1-angle",
        &["stages", "f1", "angle"],
        "f1: charged per radian of heading.",
        "",
        WEIGHT,
    )),
    live(field(
        "f1Margin",
        "f1-margin",
        &["stages", "f1", "margin"],
        "f1: charged per metre of |right − left| (being off-centre).",
        "",
        WEIGHT,
    )),
    live(field(
        "f1Grass",
        "f1-grass",
        &["stages", "f1", "grass"],
        "f1: charged every tick on grass.",
        "",
        WEIGHT,
    )),
    live(field(
        "f2A",
        "f2-a",
        &["stages", "f2", "a"],
        "f2: weight of pointing along the road, a·(π/4 − |angle difference|).",
        "",
        WEIGHT,
    )),
    live(field(
        "f2B",
        "f2-b",
        &["stages", "f2", "b"],
        "f2: weight of centring, b·(c − |right − left|).",
        "",
        WEIGHT,
    )),
    live(field(
        "f2C",
        "f2-c",
        &["stages", "f2", "c"],
        "f2: the off-centre allowance in metres before centring costs.",
        "m",
        WEIGHT,
    )),
    live(field(
        "f2Grass",
        "f2-grass",
        &["stages", "f2", "grass"],
        "f2: charged every tick on grass.",
        "",
        WEIGHT,
    )),
    live(field(
        "progressLap",
        "progress-lap",
        &["stages", "progress", "lap"],
        "Progress reward: paid over one whole lap, in proportion to the distance driven along the \
         centre line (gym's tiles pay 1000).",
        "",
        PROGRESS_WEIGHT,
    )),
    live(field(
        "progressTiles",
        "progress-tiles",
        &["stages", "progress", "tiles"],
        "Progress reward: paid over all of a lap's tiles, each on its first visit (gym's own \
         reward, 1000), so a tile skipped by cutting a corner costs.",
        "",
        PROGRESS_WEIGHT,
    )),
    live(field(
        "progressTick",
        "progress-tick",
        &["stages", "progress", "tick"],
        "Progress reward: charged every tick of 1/50 s (gym's 0.1), so slower is worse.",
        "",
        WEIGHT,
    )),
    live(field(
        "progressCrash",
        "progress-crash",
        &["stages", "progress", "crash"],
        "Progress reward: charged once when the car leaves the road or stops making progress \
         (gym's 100).",
        "",
        PROGRESS_WEIGHT,
    )),
    field(
        "actorLr",
        "actor-lr",
        &["policy", "net", "actor_lr"],
        "Adam step size of the actor(s).",
        "",
        (1e-7, 0.1),
    ),
    field(
        "criticLr",
        "critic-lr",
        &["policy", "net", "critic_lr"],
        "Adam step size of the critic(s).",
        "",
        (1e-7, 0.1),
    ),
    field(
        "tau",
        "tau",
        &["policy", "net", "tau"],
        "How fast the target nets follow the learned nets (0 < τ ≤ 1).",
        "",
        (1e-5, 1.0),
    ),
    field(
        "gamma",
        "gamma",
        &["policy", "net", "gamma"],
        "How much future reward counts (0 ≤ γ ≤ 1).",
        "",
        (0.0, 1.0),
    ),
    int(field(
        "batch",
        "batch-size",
        &["policy", "net", "batch_size"],
        "Transitions per gradient update.",
        "",
        (1.0, crate::rl::ddpg::MAX_BATCH as f64),
    )),
    field(
        "sigma",
        "noise-sigma",
        &["noise", "sigma"],
        "Volatility of the Ornstein–Uhlenbeck exploration noise.",
        "",
        (0.0, 2.0),
    ),
    field(
        "theta",
        "noise-theta",
        &["noise", "theta"],
        "Mean reversion of the exploration noise.",
        "",
        (0.0, 2.0),
    ),
    int(field(
        "crashReplay",
        "crash-replay-ticks",
        &["crash_replay", "crash_replay_ticks"],
        "Ticks before a crash stored again (the paper's 50; 0 = off).",
        "",
        (0.0, 1000.0),
    )),
];

/// Every other number of the training configuration: those only a configuration file (or an
/// agent file's configuration) sets. [`check`] holds them to these ranges as it does
/// [`FIELDS`]; together the two lists name every number a configuration has (a test walks the
/// configuration's serde fields against them).
pub const LIMITS: &[FieldSpec] = &[
    int(file_only(
        &["track_seed"],
        "Seed of the first training track.",
        "",
        (0.0, MAX_EXACT_SEED),
    )),
    int(file_only(
        &["policy", "net", "buffer_capacity"],
        "Transitions the replay buffer holds (the memory budget bounds it further).",
        "",
        (1.0, 1e9),
    )),
    each(int(file_only(
        &["policy", "net", "actor_hidden"],
        "Width of each hidden layer of the actor.",
        "",
        (1.0, MAX_LAYER_WIDTH as f64),
    ))),
    each(int(file_only(
        &["policy", "net", "critic_state_hidden"],
        "Width of each hidden layer of the critic's state branch.",
        "",
        (1.0, MAX_LAYER_WIDTH as f64),
    ))),
    each(int(file_only(
        &["policy", "net", "critic_joint_hidden"],
        "Width of each hidden layer of the critic after the action joins.",
        "",
        (1.0, MAX_LAYER_WIDTH as f64),
    ))),
    file_only(
        &["stages", "progress", "grass"],
        "Progress reward: charged every tick on grass.",
        "",
        WEIGHT,
    ),
    int(file_only(
        &["crash_replay", "crash_replay_copies"],
        "Times each transition before a crash is stored again.",
        "",
        (1.0, 100.0),
    )),
    file_only(
        &["noise", "dt"],
        "Time step of the Ornstein–Uhlenbeck noise.",
        "",
        (1e-6, 1.0),
    ),
    file_only(
        &["noise", "sigma_decay_per_episode"],
        "Factor sigma is multiplied by after each episode.",
        "",
        (0.0, 1.0),
    ),
    int(file_only(
        &["warmup_steps"],
        "Env steps before the first update.",
        "",
        (0.0, 1e8),
    )),
    int(file_only(
        &["updates_per_step"],
        "Gradient updates per env step after the warm-up.",
        "",
        (1.0, 64.0),
    )),
    file_only(
        &["reward_scale"],
        "Factor on the stage reward before it reaches the critic (large ones make training \
         diverge, which stops it with an error).",
        "",
        (1e-6, 1e38),
    ),
    int(file_only(
        &["max_steps"],
        "Tick limit of an episode.",
        "",
        (1.0, MAX_EPISODE_TICKS as f64),
    )),
    int(file_only(
        &["action_repeat"],
        "Ticks each decision of the actor is held for.",
        "",
        (1.0, MAX_ACTION_REPEAT as f64),
    )),
    optional(int(file_only(
        &["stall_ticks"],
        "Ticks without a new tile before a training episode ends as a crash; null = never.",
        "",
        (0.0, MAX_EPISODE_TICKS as f64),
    ))),
    int(file_only(
        &["pixels", "replay_capacity"],
        "Frame transitions the CNN method's replay holds (the memory budget bounds it further).",
        "",
        (1.0, 1e7),
    )),
    int(file_only(
        &["pixels", "update_every"],
        "Env steps per round of CNN updates.",
        "",
        (1.0, 1000.0),
    )),
    file_only(
        &["pixels", "pre_tanh_l2"],
        "λ of the CNN actor's pre-tanh penalty.",
        "",
        (0.0, 100.0),
    ),
];

fn at<'a>(value: &'a Value, path: &[&str]) -> Option<&'a Value> {
    path.iter().try_fold(value, |v, k| v.get(k))
}

impl FieldSpec {
    /// Checks one value of this field; `name` is how the message names the field (its path in
    /// a configuration, its option on the command line) and `off` how "off" is spelt there
    /// (`null`, `0`).
    pub fn check_value(&self, x: f64, name: &str, off: &str) -> Result<(), String> {
        // Whole numbers are compared exactly. A single-precision field (a rate, a weight) set to
        // its bound comes back as that bound's nearest f32 (0.1 is 0.10000000149): that one
        // value is accepted at each end, and nothing else beyond the bound.
        let at_bound = |b: f64| !self.int && x == f64::from(b as f32);
        let inside = (x >= self.min || at_bound(self.min)) && (x <= self.max || at_bound(self.max));
        if inside && !(self.optional && x == 0.0) && !(self.int && x.fract() != 0.0) {
            return Ok(());
        }
        // An optional field's "off" is null, so its range starts above 0.
        let lo = if self.optional && self.min == 0.0 {
            "0 (exclusive)".to_string()
        } else {
            self.min.to_string()
        };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        Err(format!(
            "{name} must be {}from {lo} to {}{unit}{}, got {x}",
            if self.int { "a whole number " } else { "" },
            self.max,
            if self.optional {
                format!(" (or {off} for off)")
            } else {
                String::new()
            }
        ))
    }

    /// The option's help line for `racer train --help`: the doc, the unit and the range.
    pub fn help(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let off = if self.optional { "; 0 = off" } else { "" };
        format!(
            "{} [{}{} to {}{unit}{off}]",
            self.doc,
            if self.int { "whole, " } else { "" },
            self.min,
            self.max
        )
    }
}

/// The field set by the `racer train` option `flag`.
pub fn by_flag(flag: &str) -> Option<&'static FieldSpec> {
    FIELDS.iter().find(|f| f.flag == flag)
}

/// Sets the field `spec` to `x` in `config` (a partial configuration as JSON), creating the
/// objects on its path; an optional field's 0 becomes `null` (off).
pub fn set(config: &mut Value, spec: &FieldSpec, x: f64) {
    let value = if spec.optional && x == 0.0 {
        Value::Null
    } else if spec.int {
        Value::from(x as u64)
    } else {
        Value::from(x)
    };
    set_at(config, spec.path, value);
}

/// Sets `path` in `config` to `value`, creating the objects on the way.
pub fn set_at(config: &mut Value, path: &[&str], value: Value) {
    let Some((last, parents)) = path.split_last() else {
        return;
    };
    let mut at = config;
    for key in parents {
        if !at.get(key).is_some_and(Value::is_object) {
            at[*key] = Value::Object(Default::default());
        }
        at = &mut at[*key];
    }
    at[*last] = value;
}

/// Checks every number of `config` (a TrainConfig as JSON) against its range ([`FIELDS`] and
/// [`LIMITS`]); the error names the field by its path. Whole numbers are read as integers, so
/// a seed past 2^53 is refused, not rounded.
pub fn check(config: &Value) -> Result<(), String> {
    for f in FIELDS.iter().chain(LIMITS) {
        let Some(v) = at(config, f.path) else {
            continue;
        };
        if v.is_null() && f.optional {
            continue;
        }
        let name = f.path.join(".");
        match (f.each, v) {
            (true, Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    f.check_number(item, &format!("{name}[{i}]"))?;
                }
            }
            (true, _) => return Err(format!("{name} must be a list of numbers, got {v}")),
            (false, _) => f.check_number(v, &name)?,
        }
    }
    Ok(())
}

impl FieldSpec {
    /// [`FieldSpec::check_value`] for a JSON number: a whole-number field's integer is compared
    /// as an integer.
    fn check_number(&self, v: &Value, name: &str) -> Result<(), String> {
        let x = v.as_f64().ok_or_else(|| {
            format!(
                "{name} must be a number, got {}",
                crate::text::excerpt(&v.to_string())
            )
        })?;
        if self.int {
            if let Some(u) = v.as_u64() {
                if u > self.max as u64 {
                    return Err(format!(
                        "{name} must be a whole number from {} to {}, got {u}",
                        self.min, self.max
                    ));
                }
            }
        }
        self.check_value(x, name, "null")
    }
}

/// The list as JSON, for `configSchema()`.
pub fn schema_json() -> Value {
    crate::json::to_value(FIELDS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Method, TrainConfig};

    #[test]
    fn every_field_is_in_every_preset_and_every_preset_is_in_range() {
        for m in Method::ALL {
            let v = crate::json::to_value(&TrainConfig::preset(m));
            for f in FIELDS {
                assert!(at(&v, f.path).is_some(), "{m:?}: {}", f.key);
            }
            check(&v).unwrap_or_else(|e| panic!("{m:?}: {e}"));
        }
    }

    #[test]
    fn out_of_range_values_are_named_by_path() {
        let mut v = crate::json::to_value(&TrainConfig::preset(Method::Bootstrap));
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
