//! Fingerprints that pin determinism: one short, fixed training run per method and option,
//! whose episode history hashes to a pinned value on every platform. Native tests, the wasm
//! tests on node and the page in Chromium (`referenceRuns()`) all assert the same values, so a
//! change in the env, the nets, a learner or the trainer that changes behaviour anywhere shows.

use super::{EpisodeLog, Trainer};
use crate::config::error::TrainError;
use crate::config::features::FeatureSet;
use crate::config::preset::{Backbone, EnsembleWeights, Method};
use crate::config::TrainConfig;

/// FNV-1a over the bit patterns of every episode's stage reward, gym score and length: a
/// fingerprint of a whole training run.
pub fn history_fingerprint(history: &[EpisodeLog]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for l in history {
        eat(l.stage_reward.to_bits());
        eat(l.gym_score.to_bits());
        eat(l.length as u64);
    }
    h
}

/// Every pinned run: its name and the fingerprint it has on every platform. The values change
/// whenever the env, the nets, a learner or the trainer change behaviour.
pub const REFERENCE_RUNS: &[(&str, u64)] = &[
    ("bootstrap", 0x97ec_9e36_c8ec_ad09),
    ("sensor", 0x8eee_15ef_cb29_3fc4),
    ("multistage", 0xa2ae_ea9c_4d8b_2d43),
    ("ensemble", 0x3f82_3f9e_4a34_8622),
    ("ensemble-td3", 0x07b8_9dcb_05f8_07dd),
    ("ensemble-learned", 0xe643_fd51_87c2_9fef),
    ("lookahead", 0x69d2_ff57_a2fc_151e),
    ("cnn", 0xe2ab_e781_b9fd_25b1),
    ("laps", 0xea5e_6780_f982_8bf9),
];

/// The configuration of the pinned run `name`: the method's preset, cut short (a few
/// episodes, a small replay, an early start of learning) so every run takes seconds.
pub fn reference_config(name: &str) -> Option<TrainConfig> {
    let method = match name {
        "bootstrap" => Method::Bootstrap,
        "sensor" | "lookahead" => Method::Sensor,
        "multistage" => Method::Multistage,
        "ensemble" | "ensemble-td3" | "ensemble-learned" => Method::Ensemble,
        "cnn" => Method::Cnn,
        "laps" => Method::Laps,
        _ => return None,
    };
    let mut cfg = TrainConfig::preset(method);
    cfg.episodes = 5;
    cfg.warmup_steps = 64;
    cfg.policy.net.buffer_capacity = 5_000;
    match name {
        "multistage" => cfg.stages.stage_switch = Some(2),
        "ensemble" | "ensemble-td3" | "ensemble-learned" => {
            cfg.episodes = 3;
            cfg.max_steps = 300;
            cfg.policy.ensemble_size = 3;
        }
        "lookahead" => cfg.features = FeatureSet::Lookahead,
        "cnn" => {
            // A CNN update costs ~100 sensor-net updates: a few dozen of them.
            cfg.episodes = 2;
            cfg.max_steps = 60;
            cfg.warmup_steps = 16;
            cfg.policy.net.batch_size = 8;
            cfg.pixels.replay_capacity = 200;
        }
        "laps" => cfg.episodes = 3,
        _ => {}
    }
    match name {
        "ensemble-td3" => cfg.policy.backbone = Backbone::Td3,
        "ensemble-learned" => cfg.policy.ensemble_weights = EnsembleWeights::Learned,
        _ => {}
    }
    Some(cfg)
}

/// The fingerprint of the pinned run `name` on this platform.
pub fn reference_fingerprint(name: &str) -> Result<u64, TrainError> {
    let cfg = reference_config(name)
        .ok_or_else(|| TrainError::Config(format!("no reference run '{name}'")))?;
    let mut t = Trainer::new(cfg)?;
    while !t.finished() {
        t.run(1000)?;
    }
    Ok(history_fingerprint(t.history()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_reference_run_has_a_valid_configuration_and_names_are_unique() {
        for (i, (name, _)) in REFERENCE_RUNS.iter().enumerate() {
            let cfg = reference_config(name).expect("a configuration");
            cfg.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(REFERENCE_RUNS[..i].iter().all(|(n, _)| n != name));
        }
        assert!(reference_config("nope").is_none());
    }
}
