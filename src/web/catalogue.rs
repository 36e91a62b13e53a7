//! The catalogue: every value of every enum the page offers (methods, feature sets, backbones,
//! ensemble weights, stage rewards), each with the label a menu shows and a sentence of help,
//! which schema fields reach a running trainer, the test tracks, and the constants JavaScript
//! needs to read the library's arrays and clocks. The page builds its menus, labels and live
//! settings from `catalogue()` and `playground.d.ts`'s unions are tested against it, so a
//! variant exists in one place: its enum. Each list walks the enum's `ALL`, and each label is an
//! exhaustive `match`, so a new variant does not compile until it is named here.

use crate::json::ToJson;
use wasm_bindgen::prelude::*;

use super::compare::{MAX_COMPARED_RUNS, MIN_COMPARED_RUNS};
use super::snapshot::SCENE_LEN;
use super::to_json;
use super::track::FLOATS_PER_QUAD;
use crate::agent::race::MAX_RACE_CARS;
use crate::agent::DEVELOPMENT_TRACKS;
use crate::config::features::{FeatureSet, LOOKAHEAD_DISTANCES_M, TRACK_LOOKAHEAD_DISTANCES_M};
use crate::config::preset::EnsembleWeights;
use crate::config::schema::{FIELDS, MAX_EXACT_SEED};
use crate::config::stages::StageReward;
use crate::config::Method;
use crate::env::consts::FPS;
use crate::rl::Backbone;

/// One value of an enum as a menu offers it.
#[derive(Clone, Debug, PartialEq, ToJson)]
pub struct Choice {
    /// The name in configurations, files and links (`"td3"`).
    pub name: &'static str,
    /// What a menu shows (`"TD3"`).
    pub label: &'static str,
    /// What it is, in a sentence or three.
    pub help: String,
}

/// A method: its choice and the settings that mean nothing for it.
#[derive(Clone, Debug, PartialEq, ToJson)]
#[json(rename_all = "camelCase")]
pub struct MethodEntry {
    /// Name, label and help.
    #[json(flatten)]
    pub choice: Choice,
    /// The page's keys it hides ([`Method::unused_settings`]).
    pub unused_settings: &'static [&'static str],
}

/// A stage reward: its choice and where its weights are.
#[derive(Clone, Debug, PartialEq, ToJson)]
pub struct RewardEntry {
    /// Name (as `stages.stage1_reward` spells it), label and help.
    #[json(flatten)]
    pub choice: Choice,
    /// The key of its weights under `stages` ([`StageReward::weights_key`]).
    pub weights: &'static str,
    /// The schema keys of those weights (`f1Speed`, …), in schema order.
    pub keys: Vec<&'static str>,
}

/// The numbers JavaScript must agree with Rust on.
#[derive(Clone, Debug, PartialEq, ToJson)]
#[json(rename_all = "camelCase")]
pub struct Constants {
    /// Env ticks per simulated second (gym's FPS).
    pub ticks_per_s: f64,
    /// `f64`s per quad in `trackGeometry`'s tile and kerb arrays.
    pub floats_per_quad: usize,
    /// Bytes of the agent's-eye picture `scenePtr()` points to (84 × 96 RGB).
    pub scene_len: usize,
    /// Most cars in one race.
    pub max_race_cars: usize,
    /// Largest seed a JavaScript number holds exactly (2^53 − 1).
    pub max_exact_seed: f64,
    /// Fewest runs a comparison trains.
    pub min_compared_runs: usize,
    /// Most runs a comparison trains at once, one worker each (`compareBudget` checks memory).
    pub max_compared_runs: usize,
}

/// The tracks the page evaluates on: the development tracks (`agent::DEVELOPMENT_TRACKS`).
#[derive(Clone, Debug, PartialEq, ToJson)]
pub struct TestTracks {
    /// Seed of the first track.
    pub seed_start: u64,
    /// How many tracks.
    pub episodes: u32,
    /// "tracks 0–99".
    pub label: String,
}

/// Everything `catalogue()` returns.
#[derive(Clone, Debug, PartialEq, ToJson)]
#[json(rename_all = "camelCase")]
pub struct Catalogue {
    /// `Method::ALL`, in its order (the page's menu order).
    pub methods: Vec<MethodEntry>,
    /// `FeatureSet::ALL`.
    pub feature_sets: Vec<Choice>,
    /// `Backbone::ALL`.
    pub backbones: Vec<Choice>,
    /// `EnsembleWeights::ALL`.
    pub ensemble_weights: Vec<Choice>,
    /// `StageReward::ALL`.
    pub stage_rewards: Vec<RewardEntry>,
    /// The schema keys whose fields take effect on a running trainer's next tick.
    pub live_fields: Vec<&'static str>,
    /// The test tracks.
    pub test_tracks: TestTracks,
    /// Shared constants.
    pub constants: Constants,
}

/// A method's label and help, as the page's method menu and its text show them.
fn method_text(method: Method) -> (&'static str, &'static str) {
    match method {
        Method::Laps => (
            "Laps (our recipe)",
            "Not from the paper: the project's recipe for finishing laps. TD3 on the car's own motion \
             and 12 points of the centre line up to 150 m ahead, deciding every second tick. It is paid \
             for progress along the centre line and for each new tile (1000 per lap each, gym's tiles \
             being the second), charged 0.1 per tick and 100 for leaving the road. No speed cap: it \
             learns when to brake.",
        ),
        Method::Sensor => (
            "Sensor DDPG",
            "The baseline: DDPG on the paper's seven sensor readings (heading, angle to the road, \
             grass, reversing, distances to both edges, speed) instead of pixels. It learns fast but \
             tends to floor it and fly off at the first bend.",
        ),
        Method::Bootstrap => (
            "Bootstrapped",
            "Adds the paper's two fixes for early crashes: the 50 ticks before each crash are \
             stored in the replay buffer again, so rare failures are learned from twice, and a speed \
             cap cuts the gas while the car is too fast to steer.",
        ),
        Method::Multistage => (
            "Multi-stage",
            "Bootstrapping plus a second training stage: after the switch episode the reward \
             f2 only pays for pointing along the road and staying central, and the cap drops, so the \
             agent refines its steering instead of chasing speed.",
        ),
        Method::Ensemble => (
            "Ensemble",
            "Bootstrapping with K actors trained side by side, MADDPG style: each critic sees \
             every member's action, and the car executes their mean. Averaging smooths out one \
             member's bad idea; the arrows beside the car show each member's proposal.",
        ),
        Method::Cnn => (
            "CNN (pixels)",
            "The pixel baseline: the agent sees the 84 × 96 picture in the corner of the track view \
             (the 96 × 96 observation without its dashboard). Learning from pixels is far slower, which is \
             why the paper turned to sensors.",
        ),
    }
}

fn feature_set(set: FeatureSet) -> Choice {
    let (label, help) = match set {
        FeatureSet::Paper => (
            "paper (7)",
            "The paper's 7 sensors: heading, angle to the road, grass, reversing, distances to \
             both edges of the road, speed."
                .to_string(),
        ),
        FeatureSet::Lookahead => (
            "+ lookahead",
            format!(
                "The 7 sensors plus the centre line's heading change and offset at {} points ahead \
                 (not in the paper).",
                LOOKAHEAD_DISTANCES_M.len()
            ),
        ),
        FeatureSet::Track => (
            "track (laps)",
            format!(
                "The laps recipe's: the 7 sensors, the car's own motion and the centre line at {} \
                 points up to {} m ahead (not in the paper).",
                TRACK_LOOKAHEAD_DISTANCES_M.len(),
                TRACK_LOOKAHEAD_DISTANCES_M[TRACK_LOOKAHEAD_DISTANCES_M.len() - 1]
            ),
        ),
    };
    Choice {
        name: set.name(),
        label,
        help,
    }
}

fn backbone(backbone: Backbone) -> Choice {
    let (label, help) = match backbone {
        Backbone::Ddpg => (
            "DDPG",
            "DDPG, the paper's choice: one critic, the actor updated every step.",
        ),
        Backbone::Td3 => (
            "TD3",
            "TD3: twin critics, target smoothing and delayed actor updates (the paper's open \
             question 1).",
        ),
    };
    Choice {
        name: backbone.name(),
        label,
        help: help.to_string(),
    }
}

fn ensemble_weights(weights: EnsembleWeights) -> Choice {
    let (label, help) = match weights {
        EnsembleWeights::Mean => (
            "mean",
            "The plain mean of the members' actions, as in the paper.",
        ),
        EnsembleWeights::Learned => (
            "learned",
            "Softmax weights trained to maximise the critics' value (the paper's open question 2).",
        ),
    };
    Choice {
        name: weights.name(),
        label,
        help: help.to_string(),
    }
}

fn stage_reward(reward: StageReward) -> RewardEntry {
    let (label, help) = match reward {
        StageReward::F1 => (
            "f1",
            "The paper's stage-1 reward: paid for speed, charged for heading, off-centre driving and grass.",
        ),
        StageReward::F2 => (
            "f2",
            "The paper's stage-2 reward: paid for pointing along the road and staying central.",
        ),
        StageReward::Progress => (
            "progress",
            "The laps recipe's reward (not the paper's): progress along the centre line and new tiles, \
             a charge per tick and a crash penalty.",
        ),
    };
    let weights = reward.weights_key();
    RewardEntry {
        choice: Choice {
            name: reward.name(),
            label,
            help: help.to_string(),
        },
        weights,
        keys: FIELDS
            .iter()
            .filter(|f| f.path.len() == 3 && f.path[0] == "stages" && f.path[1] == weights)
            .map(|f| f.key)
            .collect(),
    }
}

/// The catalogue, built from the enums' `ALL` lists, the schema and the library's constants.
pub fn catalogue_of_library() -> Catalogue {
    Catalogue {
        methods: Method::ALL
            .into_iter()
            .map(|m| {
                let (label, help) = method_text(m);
                MethodEntry {
                    choice: Choice {
                        name: m.name(),
                        label,
                        help: help.to_string(),
                    },
                    unused_settings: m.unused_settings(),
                }
            })
            .collect(),
        feature_sets: FeatureSet::ALL.into_iter().map(feature_set).collect(),
        backbones: Backbone::ALL.into_iter().map(backbone).collect(),
        ensemble_weights: EnsembleWeights::ALL
            .into_iter()
            .map(ensemble_weights)
            .collect(),
        stage_rewards: StageReward::ALL.into_iter().map(stage_reward).collect(),
        live_fields: FIELDS.iter().filter(|f| f.live).map(|f| f.key).collect(),
        test_tracks: TestTracks {
            seed_start: DEVELOPMENT_TRACKS.seed_start,
            episodes: DEVELOPMENT_TRACKS.episodes,
            label: DEVELOPMENT_TRACKS.describe(),
        },
        constants: Constants {
            ticks_per_s: FPS,
            floats_per_quad: FLOATS_PER_QUAD,
            scene_len: SCENE_LEN,
            max_race_cars: MAX_RACE_CARS,
            max_exact_seed: MAX_EXACT_SEED,
            min_compared_runs: MIN_COMPARED_RUNS,
            max_compared_runs: MAX_COMPARED_RUNS,
        },
    }
}

/// The catalogue as JSON: `{ methods: [{ name, label, help, unusedSettings }], featureSets,
/// backbones, ensembleWeights: [{ name, label, help }], stageRewards: [{ name, label, help,
/// weights, keys }], liveFields, testTracks: { seed_start, episodes, label }, constants:
/// { ticksPerS, floatsPerQuad, sceneLen, maxRaceCars, maxExactSeed, minComparedRuns, maxComparedRuns } }`. The page's menus,
/// labels, live settings and constants come from it; `playground.d.ts` is tested against it.
#[wasm_bindgen]
pub fn catalogue() -> Result<String, JsError> {
    to_json(&catalogue_of_library())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::stages::StageConfig;
    use std::collections::HashSet;

    /// The names of `choices`, and that each is what files write and read for its variant.
    fn names_match_files<T>(choices: &[Choice], all: &[T]) -> Vec<&'static str>
    where
        T: ToJson + crate::json::FromJson + PartialEq + std::fmt::Debug,
    {
        assert_eq!(choices.len(), all.len());
        for (choice, value) in choices.iter().zip(all) {
            assert_eq!(crate::json::to_value(value), choice.name, "{value:?}");
            let back: T = crate::json::from_value(&choice.name.into()).unwrap();
            assert_eq!(&back, value);
            assert!(
                !choice.label.is_empty() && !choice.help.is_empty(),
                "{value:?}"
            );
        }
        let names: Vec<_> = choices.iter().map(|c| c.name).collect();
        let labels: HashSet<_> = choices.iter().map(|c| c.label).collect();
        assert_eq!(
            labels.len(),
            names.len(),
            "labels must tell the values apart: {names:?}"
        );
        names
    }

    #[test]
    fn every_variant_is_listed_once_under_its_file_name_with_a_label() {
        let c = catalogue_of_library();
        let methods: Vec<Choice> = c.methods.iter().map(|m| m.choice.clone()).collect();
        let names = names_match_files(&methods, &Method::ALL);
        assert_eq!(
            names,
            [
                "cnn",
                "sensor",
                "bootstrap",
                "multistage",
                "ensemble",
                "laps"
            ]
        );
        for (entry, m) in c.methods.iter().zip(Method::ALL) {
            assert_eq!(entry.choice.name.parse::<Method>(), Ok(m));
            assert_eq!(entry.unused_settings, m.unused_settings());
        }
        let sets = names_match_files(&c.feature_sets, &FeatureSet::ALL);
        assert_eq!(sets, ["paper", "lookahead", "track"]);
        for set in sets {
            assert!(set.parse::<FeatureSet>().is_ok(), "{set}");
        }
        assert_eq!(
            names_match_files(&c.backbones, &Backbone::ALL),
            ["ddpg", "td3"]
        );
        assert_eq!(
            names_match_files(&c.ensemble_weights, &EnsembleWeights::ALL),
            ["mean", "learned"]
        );
        let rewards: Vec<Choice> = c.stage_rewards.iter().map(|r| r.choice.clone()).collect();
        assert_eq!(
            names_match_files(&rewards, &StageReward::ALL),
            ["F1", "F2", "Progress"]
        );
    }

    #[test]
    fn each_reward_names_its_weights_and_the_live_fields_are_the_schemas() {
        let c = catalogue_of_library();
        let stages = crate::json::to_value(&StageConfig::default());
        let mut reward_keys = HashSet::new();
        for r in &c.stage_rewards {
            assert!(
                stages[r.weights].is_object(),
                "stages.{} holds no weights",
                r.weights
            );
            assert!(
                !r.keys.is_empty(),
                "{}: no schema field sets its weights",
                r.weights
            );
            for key in &r.keys {
                let f = FIELDS.iter().find(|f| f.key == *key).unwrap();
                assert!(
                    f.live,
                    "{key} is a reward weight but does not reach a running trainer"
                );
                assert!(key.starts_with(r.weights), "{key} under {}", r.weights);
                assert!(reward_keys.insert(*key), "{key} listed twice");
            }
        }
        let live: Vec<_> = FIELDS.iter().filter(|f| f.live).map(|f| f.key).collect();
        assert_eq!(c.live_fields, live);
        // Every live field is a reward weight, a speed cap or the stage switch.
        for key in &c.live_fields {
            let f = FIELDS.iter().find(|f| f.key == *key).unwrap();
            assert_eq!(f.path[0], "stages", "{key}");
            assert!(reward_keys.contains(key) || f.path.len() == 2, "{key}");
        }
    }

    #[test]
    fn the_constants_are_the_librarys() {
        let c = catalogue_of_library().constants;
        assert_eq!(c.ticks_per_s, 50.0);
        assert_eq!(c.floats_per_quad, 8);
        assert_eq!(c.scene_len, 84 * 96 * 3);
        assert_eq!(c.max_race_cars, MAX_RACE_CARS);
        assert_eq!(c.max_exact_seed, 2f64.powi(53) - 1.0);
        let json = crate::json::to_value(&catalogue_of_library());
        assert_eq!(json["constants"]["sceneLen"], 84 * 96 * 3);
        assert_eq!(json["methods"][5]["unusedSettings"][0], "members");
        assert_eq!(json["testTracks"]["episodes"], DEVELOPMENT_TRACKS.episodes);
    }
}
