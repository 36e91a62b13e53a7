//! Keeping the best agent of a run: every few episodes the learner, as it is at that moment,
//! drives a fixed set of validation tracks without noise, and the agent with the highest mean
//! unshaped gym score so far is kept. Long runs do not improve monotonically (docs/results.md:
//! 812.6 after 1200 episodes, 732.4 after 400 more), so the last weights are not always the best.
//!
//! Validation tracks are their own seed range, apart from the evaluation tracks (0..100 in every
//! report) and from training tracks (≥ 2^63). Validation drives as gym evaluates: no grass
//! termination, the 1000-tick limit.

use super::episode::EpisodeLog;
use super::trainer::Trainer;
use crate::agent::eval::{evaluate, EvalConfig};
use crate::agent::file::AgentFile;
use crate::config::error::TrainError;
use crate::json::ToJson;

/// Where validation tracks start unless told otherwise: far from the 100 evaluation tracks.
pub const DEFAULT_VALIDATION_SEED: u64 = 1_000_000;

/// One validation: after how many episodes, and how the learner drove.
#[derive(Clone, Debug, PartialEq, ToJson)]
pub struct ValidationPoint {
    /// Episodes trained when the learner was validated.
    pub episodes: u32,
    /// Mean unshaped gym score over the validation tracks.
    pub gym_score: f64,
    /// Share of validation tracks whose lap was completed, 0–1.
    pub laps_completed: f64,
}

/// Validates a run every `every` episodes and keeps the best agent.
pub struct BestKeeper {
    every: u32,
    eval: EvalConfig,
    points: Vec<ValidationPoint>,
    best: Option<(usize, AgentFile)>,
}

impl BestKeeper {
    /// Validates every `every` episodes on `episodes` tracks from seed `seed_start` on.
    pub fn new(every: u32, episodes: u32, seed_start: u64) -> Result<BestKeeper, TrainError> {
        if every == 0 {
            return Err(TrainError::Config(
                "validate every 0 episodes: give at least 1".into(),
            ));
        }
        let eval = EvalConfig {
            episodes,
            seed_start,
            grass_terminates: false,
            ..EvalConfig::default()
        };
        eval.validate()?;
        Ok(BestKeeper {
            every,
            eval,
            points: Vec::new(),
            best: None,
        })
    }

    /// Call when an episode has just ended (and before the next step): validates the learner if
    /// this is a validation point (every `every` episodes, and when training has finished).
    pub fn episode_ended(
        &mut self,
        training: &Trainer,
    ) -> Result<Option<&ValidationPoint>, TrainError> {
        let done = training.episodes_done();
        let due = done.is_multiple_of(self.every) || training.finished();
        if !due || self.points.last().is_some_and(|p| p.episodes == done) {
            return Ok(None);
        }
        self.validate(training).map(Some)
    }

    /// Validates the learner as it is now, whatever the episode count: before training, this
    /// makes a run that continues an agent (`--init`) keep the agent it started from unless
    /// training beats it.
    pub fn validate(&mut self, training: &Trainer) -> Result<&ValidationPoint, TrainError> {
        let done = training.episodes_done();
        let mut driver = training.driver()?;
        let report = evaluate(&mut driver, &self.eval)?;
        self.points.push(ValidationPoint {
            episodes: done,
            gym_score: report.avg_gym_score,
            laps_completed: report.laps_completed,
        });
        let idx = self.points.len() - 1;
        // Ties keep the earlier agent.
        let better = self
            .best
            .as_ref()
            .is_none_or(|(b, _)| report.avg_gym_score > self.points[*b].gym_score);
        if better {
            self.best = Some((idx, training.agent_file()?));
        }
        Ok(&self.points[idx])
    }

    /// Every validation so far, in order.
    pub fn points(&self) -> &[ValidationPoint] {
        &self.points
    }

    /// The best validation and its agent, once there has been one.
    pub fn best(&self) -> Option<(&ValidationPoint, &AgentFile)> {
        self.best.as_ref().map(|(i, f)| (&self.points[*i], f))
    }

    /// The validation settings (tracks, tick limit, no grass termination).
    pub fn eval_config(&self) -> &EvalConfig {
        &self.eval
    }
}

/// Trains `training` to its last episode and calls `on_episode` for each one that ends, with
/// the validation `keeper` made after it, if any. With a keeper the run stops at every episode's
/// end, so the learner is validated exactly as that episode left it (the chunk of steps changes
/// nothing else). `racer train --keep-best` and `racer table5`'s laps row both train this way.
pub fn train_to_end<E: From<TrainError>>(
    training: &mut Trainer,
    mut keeper: Option<&mut BestKeeper>,
    mut on_episode: impl FnMut(&Trainer, &EpisodeLog, Option<&ValidationPoint>) -> Result<(), E>,
) -> Result<(), E> {
    let chunk = if keeper.is_some() { 1 } else { 1000 };
    while !training.finished() {
        for log in training.run(chunk)? {
            let validation = match keeper.as_deref_mut() {
                Some(k) => k.episode_ended(training)?.cloned(),
                None => None,
            };
            on_episode(training, &log, validation.as_ref())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::eval::Driver;
    use crate::config::preset::Method;
    use crate::config::preset::TrainConfig;

    fn short_run(episodes: u32) -> Trainer {
        let mut cfg = TrainConfig::preset(Method::Sensor);
        cfg.episodes = episodes;
        cfg.max_steps = 60;
        cfg.warmup_steps = 20;
        cfg.seed = 3;
        cfg.track_seed = 4;
        Trainer::new(cfg).unwrap()
    }

    /// Steps `t` one tick at a time, calling the keeper whenever an episode ends.
    fn train_with(t: &mut Trainer, keeper: &mut BestKeeper) {
        while !t.finished() {
            if !t.run(1).unwrap().is_empty() {
                keeper.episode_ended(t).unwrap();
            }
        }
    }

    /// After how many episodes each validation ran.
    fn validated_at(keeper: &BestKeeper) -> Vec<u32> {
        keeper.points().iter().map(|p| p.episodes).collect()
    }

    /// The kept agent: asserts it has the highest score of every validation and the episode
    /// count of its own.
    fn kept(keeper: &BestKeeper) -> (&ValidationPoint, &AgentFile) {
        let (best, file) = keeper.best().unwrap();
        let top = keeper
            .points()
            .iter()
            .map(|p| p.gym_score)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(best.gym_score, top);
        assert_eq!(file.summary.episodes, best.episodes);
        (best, file)
    }

    #[test]
    fn the_kept_agent_is_the_best_validated_one_and_drives_to_its_score() {
        let mut t = short_run(5);
        let mut keeper = BestKeeper::new(2, 3, DEFAULT_VALIDATION_SEED).unwrap();
        train_with(&mut t, &mut keeper);
        // Every second episode, plus the end of training.
        assert_eq!(validated_at(&keeper), vec![2, 4, 5]);
        let (best, file) = kept(&keeper);
        // The kept file, reloaded, drives the validation tracks to exactly the recorded score.
        let (file, policy) = AgentFile::from_json(&file.to_json().unwrap()).unwrap();
        let again = evaluate(&mut Driver::from_file(&file, policy), keeper.eval_config()).unwrap();
        assert_eq!(again.avg_gym_score, best.gym_score);
        assert_eq!(file.summary.episodes, best.episodes);
    }

    #[test]
    fn validation_does_not_change_the_training_run() {
        let mut plain = short_run(3);
        while !plain.finished() {
            plain.run(1).unwrap();
        }
        let mut validated = short_run(3);
        let mut keeper = BestKeeper::new(1, 2, DEFAULT_VALIDATION_SEED).unwrap();
        train_with(&mut validated, &mut keeper);
        assert_eq!(keeper.points().len(), 3);
        assert_eq!(
            plain.agent_file().unwrap().to_json().unwrap(),
            validated.agent_file().unwrap().to_json().unwrap()
        );
    }

    #[test]
    fn a_validation_before_training_counts_as_a_candidate() {
        let mut t = short_run(2);
        let mut keeper = BestKeeper::new(1, 2, DEFAULT_VALIDATION_SEED).unwrap();
        let start = keeper.validate(&t).unwrap().clone();
        assert_eq!(start.episodes, 0);
        train_with(&mut t, &mut keeper);
        assert_eq!(validated_at(&keeper), vec![0, 1, 2]);
        kept(&keeper);
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(BestKeeper::new(0, 5, 0).is_err());
        assert!(BestKeeper::new(1, 0, 0).is_err());
        assert!(BestKeeper::new(1, 5, u64::MAX - 2).is_err());
    }
}
