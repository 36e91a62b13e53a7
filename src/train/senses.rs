//! What the agent observes and how the replay keeps it: the parts of the one episode loop
//! ([`crate::train::Trainer`]) that differ between the sensor methods, which see a normalised
//! state vector ([`SensorSenses`]), and the CNN baseline, which sees frames
//! ([`crate::train::pixels::PixelSenses`]). Everything else (tracks, noise, stage rewards,
//! speed caps, action repeat, stalls, crash replay, warm-up, updates) is the loop's, the same
//! for both.

use super::bootstrap::RecentCopies;
use crate::agent::policy::{Observation, Policy};
use crate::config::error::TrainError;
use crate::config::features::{observe, FeatureSet, Normalisation};
use crate::config::preset::TrainConfig;
use crate::env::Env;
use crate::rl::noise::OrnsteinUhlenbeck;
use crate::rl::{Batch, ReplayBuffer};
use crate::rng::Rng;

/// The observation side of a training run: observe, act on what was observed, store the
/// transition, sample and update.
pub(super) trait Senses: Send {
    /// Observes the first state of an episode in `env`.
    fn begin(&mut self, env: &Env) -> Result<(), TrainError>;

    /// The exploring action on the state observed last ([`Policy::act_explore`]); what the
    /// replay stores for it is kept for [`Senses::store`].
    fn act(
        &mut self,
        policy: &mut Policy,
        noise: &mut [OrnsteinUhlenbeck],
        rng: &mut Rng,
    ) -> Result<[f32; 2], TrainError>;

    /// Observes the state the last decision led to, stores the transition (its scaled
    /// `reward`, and whether it ended in a `terminal` state) and makes that state the one acted
    /// on next.
    fn store(&mut self, env: &Env, reward: f32, terminal: bool) -> Result<(), TrainError>;

    /// The replay, for [`crate::train::bootstrap::replay_crash`].
    fn replay(&mut self) -> &mut dyn RecentCopies;

    /// True once the replay holds a minibatch.
    fn can_sample(&self) -> bool;

    /// Draws a minibatch from the replay.
    fn sample(&mut self, rng: &mut Rng) -> Result<(), TrainError>;

    /// One gradient update of `policy` on the minibatch drawn last.
    fn update(&self, policy: &mut Policy) -> Result<(), TrainError>;

    /// How often the loop updates the learner and reads the clock.
    fn pace(&self) -> Pace;
}

/// How often the loop updates the learner and reads the clock: a frame update costs about a
/// hundred state-vector updates, so the two sides pace the loop differently.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Pace {
    /// Env steps per round of updates (1: after every transition).
    pub(super) steps_per_update: u32,
    /// Env steps between two readings of the clock in [`crate::train::Trainer::run_for`].
    pub(super) steps_per_clock_read: u32,
}

/// The sensor methods' side: the raw features of car 0, normalised, in a replay of vectors.
pub(super) struct SensorSenses {
    features: FeatureSet,
    norm: Normalisation,
    raw: Vec<f32>,
    state: Vec<f32>,
    next_state: Vec<f32>,
    /// What the replay stores as the action of the decision in force.
    replay_action: Vec<f32>,
    replay: ReplayBuffer,
    batch: Batch,
}

impl SensorSenses {
    /// Buffers for `cfg`'s features and a replay of `cfg.policy.net.buffer_capacity` rows with
    /// actions `replay_action_dim` wide.
    pub(super) fn new(cfg: &TrainConfig, replay_action_dim: usize) -> Result<Self, TrainError> {
        let dim = cfg.features.dim();
        let net = &cfg.policy.net;
        Ok(SensorSenses {
            features: cfg.features,
            norm: Normalisation::for_features(cfg.features),
            raw: vec![0.0; dim],
            state: vec![0.0; dim],
            next_state: vec![0.0; dim],
            replay_action: vec![0.0; replay_action_dim],
            replay: ReplayBuffer::new(net.buffer_capacity, dim, replay_action_dim)?,
            batch: Batch::new(net.batch_size, dim, replay_action_dim),
        })
    }
}

impl Senses for SensorSenses {
    fn begin(&mut self, env: &Env) -> Result<(), TrainError> {
        observe(env, 0, self.features, &mut self.raw);
        self.norm.apply(&self.raw, &mut self.state);
        Ok(())
    }

    fn act(
        &mut self,
        policy: &mut Policy,
        noise: &mut [OrnsteinUhlenbeck],
        rng: &mut Rng,
    ) -> Result<[f32; 2], TrainError> {
        let seen = Observation::State(&self.state);
        policy.act_explore(seen, noise, rng, &mut self.replay_action)
    }

    fn store(&mut self, env: &Env, reward: f32, terminal: bool) -> Result<(), TrainError> {
        observe(env, 0, self.features, &mut self.raw);
        self.norm.apply(&self.raw, &mut self.next_state);
        self.replay.push(
            &self.state,
            &self.replay_action,
            reward,
            &self.next_state,
            terminal,
        )?;
        std::mem::swap(&mut self.state, &mut self.next_state);
        Ok(())
    }

    fn replay(&mut self) -> &mut dyn RecentCopies {
        &mut self.replay
    }

    fn can_sample(&self) -> bool {
        self.replay.len() >= self.batch.len
    }

    fn sample(&mut self, rng: &mut Rng) -> Result<(), TrainError> {
        Ok(self.replay.sample(&mut self.batch, rng)?)
    }

    fn update(&self, policy: &mut Policy) -> Result<(), TrainError> {
        policy.update(&self.batch).map(drop)
    }

    fn pace(&self) -> Pace {
        Pace {
            steps_per_update: 1,
            steps_per_clock_read: 64,
        }
    }
}
