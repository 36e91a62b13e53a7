//! The paper's multi-stage training (§III-C): which shaped reward and which speed cap apply in
//! which episode. Stage 1 trains on f1 (speed, heading, margin, grass) with cap 60; stage 2 on
//! f2 (steering only) with cap 40. A single-stage method is stage 1 for ever.

use crate::json::{FromJson, ToJson};

use crate::env::reward::{F1Weights, F2Weights, ProgressWeights};

/// The reward schedule and speed caps of a training run; every number can change at run time.
#[derive(Clone, Debug, Default, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct StageConfig {
    /// Weights of f1, the stage-1 reward and the evaluation reward.
    pub f1: F1Weights,
    /// Weights of f2, the stage-2 reward.
    pub f2: F2Weights,
    /// The reward of stage 1 (the only stage of a single-stage method): the paper's f1, or the
    /// progress reward of the laps recipe.
    pub stage1_reward: StageReward,
    /// Weights of the progress reward.
    pub progress: ProgressWeights,
    /// First episode (0-based) of stage 2; `None` = a single stage.
    pub stage_switch: Option<u32>,
    /// Speed cap of stage 1 in m/s (the paper's bootstrapping speed limit, 60); `None` = off.
    pub speed_cap: Option<f64>,
    /// Speed cap of stage 2 in m/s (the paper's 40); `None` = off.
    pub stage2_speed_cap: Option<f64>,
}

/// Which shaped reward a stage pays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ToJson, FromJson)]
pub enum StageReward {
    /// The paper's f1.
    #[default]
    F1,
    /// The paper's f2.
    F2,
    /// Progress along the centre line, a tick charge and a crash penalty, weighted to gym's
    /// totals (the laps recipe; not the paper's).
    Progress,
}

every_variant!(
    /// Every stage reward, the paper's two first.
    StageReward: F1, F2, Progress
);

impl StageReward {
    /// The name in files (`"stage1_reward": "Progress"`), as serde writes it.
    pub fn name(self) -> &'static str {
        match self {
            StageReward::F1 => "F1",
            StageReward::F2 => "F2",
            StageReward::Progress => "Progress",
        }
    }

    /// The key of its weights in [`StageConfig`] (`stages.f1`, …), which is also how the
    /// schema's keys of those weights begin (`f1Speed`).
    pub fn weights_key(self) -> &'static str {
        match self {
            StageReward::F1 => "f1",
            StageReward::F2 => "f2",
            StageReward::Progress => "progress",
        }
    }
}

/// What applies during one episode.
#[derive(Clone, Copy, Debug, PartialEq, ToJson)]
pub struct Stage {
    /// 1 or 2.
    pub number: u8,
    /// The reward paid.
    pub reward: StageReward,
    /// The speed cap, m/s.
    pub speed_cap: Option<f64>,
}

impl StageConfig {
    /// The stage in force during `episode` (0-based).
    pub fn stage(&self, episode: u32) -> Stage {
        match self.stage_switch {
            Some(switch) if episode >= switch => Stage {
                number: 2,
                reward: StageReward::F2,
                speed_cap: self.stage2_speed_cap,
            },
            _ => Stage {
                number: 1,
                reward: self.stage1_reward,
                speed_cap: self.speed_cap,
            },
        }
    }

    /// The speed cap a trained agent drives with: the one of the last stage it trained in.
    pub fn final_speed_cap(&self) -> Option<f64> {
        if self.stage_switch.is_some() {
            self.stage2_speed_cap
        } else {
            self.speed_cap
        }
    }

    /// Rejects NaN weights, caps ≤ 0 and a stage switch at or beyond the episode count.
    pub fn validate(&self, episodes: u32) -> Result<(), String> {
        self.f1.validate().map_err(|e| e.to_string())?;
        self.f2.validate().map_err(|e| e.to_string())?;
        self.progress.validate().map_err(|e| e.to_string())?;
        if self.stage1_reward == StageReward::F2 {
            return Err("stage 1 pays f1 or the progress reward, not f2".into());
        }
        for (name, cap) in [
            ("speed cap", self.speed_cap),
            ("stage-2 speed cap", self.stage2_speed_cap),
        ] {
            if let Some(c) = cap {
                if !(c.is_finite() && c > 0.0) {
                    return Err(format!("{name} must be a positive number of m/s, got {c}"));
                }
            }
        }
        if let Some(s) = self.stage_switch {
            if s == 0 || s >= episodes {
                return Err(format!(
                    "stage switch {s} must be between 1 and the episode count − 1 ({})",
                    episodes.saturating_sub(1)
                ));
            }
        }
        Ok(())
    }
}

/// How far a car held at `speed_cap_m_per_s` gets in `max_steps` ticks of 1/50 s, m.
pub fn cap_reach_m(speed_cap_m_per_s: f64, max_steps: u32) -> f64 {
    speed_cap_m_per_s * max_steps as f64 * crate::env::consts::DT
}

/// A one-line warning when a speed cap cannot finish a lap of `track_length_m` within
/// `max_steps` ticks (e.g. "40 m/s × 20 s = 800 m < this track's 976 m: no lap can be
/// completed"), or `None` when it can.
pub fn cap_warning(speed_cap_m_per_s: f64, max_steps: u32, track_length_m: f64) -> Option<String> {
    let reach = cap_reach_m(speed_cap_m_per_s, max_steps);
    (reach < track_length_m).then(|| {
        format!(
            "{} m/s × {} s = {:.0} m < this track's {:.0} m: no lap can be completed",
            speed_cap_m_per_s,
            max_steps as f64 * crate::env::consts::DT,
            reach,
            track_length_m
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_two_starts_at_the_switch_with_its_own_cap() {
        let cfg = StageConfig {
            stage_switch: Some(100),
            speed_cap: Some(60.0),
            stage2_speed_cap: Some(40.0),
            ..StageConfig::default()
        };
        assert_eq!(cfg.stage(99).number, 1);
        assert_eq!(cfg.stage(99).speed_cap, Some(60.0));
        assert_eq!(cfg.stage(100).reward, StageReward::F2);
        assert_eq!(cfg.stage(100).speed_cap, Some(40.0));
        assert_eq!(cfg.final_speed_cap(), Some(40.0));
    }

    #[test]
    fn a_cap_too_slow_for_the_track_says_so() {
        assert_eq!(cap_reach_m(40.0, 1000), 800.0);
        let w = cap_warning(40.0, 1000, 976.4).expect("800 m < 976 m");
        assert_eq!(
            w,
            "40 m/s × 20 s = 800 m < this track's 976 m: no lap can be completed"
        );
        assert_eq!(cap_warning(50.0, 1000, 976.4), None);
    }

    #[test]
    fn bad_schedules_are_refused() {
        let mut cfg = StageConfig {
            stage_switch: Some(500),
            ..StageConfig::default()
        };
        assert!(cfg.validate(400).is_err());
        cfg.stage_switch = Some(200);
        assert!(cfg.validate(400).is_ok());
        cfg.speed_cap = Some(0.0);
        assert!(cfg.validate(400).unwrap_err().contains("speed cap"));
        cfg.speed_cap = Some(f64::NAN);
        assert!(cfg.validate(400).is_err());
    }
}
