//! DDPG (Lillicrap et al.), exactly the paper's Algorithm 1, readable top to bottom in
//! [`Ddpg::update`].
//!
//! Differences from Algorithm 1 as printed in the paper:
//! 1. The target is `y = r + γ(1 − done)Q'(s', μ'(s'))`: transitions that end an episode do
//!    not bootstrap from s' (Algorithm 1 omits the terminal case; every implementation has it).
//! 2. The actor step uses the critic *after* this update's critic step (as CleanRL and the
//!    original code do; Algorithm 1 leaves the order implicit).
//! 3. Acting, exploration noise, the replay buffer and the loop over episodes belong to the
//!    trainer; this module is the learner (`act` + `update`).
//! 4. Adam moments are not saved with the weights; a loaded agent restarts Adam.

use super::nets::{actor_spec, critic_spec, ensure_len, Tracked, TrackedParams};
use super::replay::Batch;
use super::UpdateStats;
use crate::json::{FromJson, ToJson};
use crate::nn::{mse_loss, NnError};
use crate::rng::Rng;

/// Largest minibatch.
pub const MAX_BATCH: usize = 4096;
/// Widest hidden layer.
pub const MAX_LAYER_WIDTH: usize = 2048;
/// Most hidden layers in one of a net's stacks.
pub const MAX_LAYERS: usize = 8;

/// Every hyper-parameter of DDPG. Defaults are Lillicrap et al.'s and the paper's nets.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct DdpgConfig {
    /// Adam step size of the actor.
    pub actor_lr: f32,
    /// Adam step size of the critic.
    pub critic_lr: f32,
    /// Discount factor γ, in [0, 1].
    pub gamma: f32,
    /// Soft target update rate τ, in (0, 1].
    pub tau: f32,
    /// Minibatch size N the trainer samples.
    pub batch_size: usize,
    /// Replay buffer capacity the trainer allocates.
    pub buffer_capacity: usize,
    /// Hidden layer widths of the actor (Table III: one layer of 64).
    pub actor_hidden: Vec<usize>,
    /// Critic layers that see only the state (Table IV: 64, 64).
    pub critic_state_hidden: Vec<usize>,
    /// Critic layers after the actions are concatenated (Table IV: 64, 32).
    pub critic_joint_hidden: Vec<usize>,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            actor_lr: 1e-4,
            critic_lr: 1e-3,
            gamma: 0.99,
            tau: 0.001,
            batch_size: 64,
            buffer_capacity: 1_000_000,
            actor_hidden: vec![64],
            critic_state_hidden: vec![64, 64],
            critic_joint_hidden: vec![64, 32],
        }
    }
}

impl DdpgConfig {
    /// An error naming the first field that is out of range.
    pub fn validate(&self) -> Result<(), NnError> {
        for (name, lr) in [("actor_lr", self.actor_lr), ("critic_lr", self.critic_lr)] {
            if !(lr.is_finite() && lr > 0.0) {
                return Err(NnError(format!("{name} must be finite and > 0, got {lr}")));
            }
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(NnError(format!(
                "gamma must be in [0, 1], got {}",
                self.gamma
            )));
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return Err(NnError(format!("tau must be in (0, 1], got {}", self.tau)));
        }
        if self.batch_size == 0 || self.buffer_capacity == 0 {
            return Err(NnError(format!(
                "batch_size and buffer_capacity must be > 0, got {} and {}",
                self.batch_size, self.buffer_capacity
            )));
        }
        // Bounded here, where every learner (trained, or read from an agent file's weights) is
        // built, so no size reaches an allocation unchecked.
        if self.batch_size > MAX_BATCH {
            return Err(NnError(format!(
                "batch_size must be from 1 to {MAX_BATCH}, got {}",
                self.batch_size
            )));
        }
        for (name, layers) in [
            ("actor_hidden", &self.actor_hidden),
            ("critic_state_hidden", &self.critic_state_hidden),
            ("critic_joint_hidden", &self.critic_joint_hidden),
        ] {
            if layers.len() > MAX_LAYERS {
                return Err(NnError(format!(
                    "{name} has {} layers, at most {MAX_LAYERS}",
                    layers.len()
                )));
            }
            if let Some(w) = layers.iter().find(|&&w| w > MAX_LAYER_WIDTH) {
                return Err(NnError(format!(
                    "{name}: a layer of {w} is wider than {MAX_LAYER_WIDTH}"
                )));
            }
        }
        if self
            .actor_hidden
            .iter()
            .chain(&self.critic_state_hidden)
            .chain(&self.critic_joint_hidden)
            .any(|&h| h == 0)
        {
            return Err(NnError::new("hidden layer widths must be > 0"));
        }
        Ok(())
    }
}

/// A DDPG learner: actor μ, critic Q, their targets and optimisers.
#[derive(Clone, Debug)]
pub struct Ddpg {
    cfg: DdpgConfig,
    state_dim: usize,
    action_dim: usize,
    actor: Tracked,
    critic: Tracked,
    /// TD targets y, `[N]`.
    y: Vec<f32>,
    /// dL/dQ, `[N]`.
    dq: Vec<f32>,
}

/// Everything needed to rebuild a trained DDPG agent (an agent file).
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct DdpgWeights {
    /// The configuration it was trained with (it fixes the architecture).
    pub config: DdpgConfig,
    /// State width.
    pub state_dim: usize,
    /// Action width.
    pub action_dim: usize,
    /// Actor θ^μ and θ^μ'.
    pub actor: TrackedParams,
    /// Critic θ^Q and θ^Q'.
    pub critic: TrackedParams,
}

impl Ddpg {
    /// A freshly initialised learner; `seed` fixes the initial weights.
    pub fn new(
        cfg: DdpgConfig,
        state_dim: usize,
        action_dim: usize,
        seed: u64,
    ) -> Result<Self, NnError> {
        cfg.validate()?;
        if state_dim == 0 || action_dim == 0 {
            return Err(NnError(format!(
                "state_dim and action_dim must be > 0, got {state_dim} and {action_dim}"
            )));
        }
        let mut rng = Rng::new(seed);
        let actor = Tracked::new(
            &actor_spec(state_dim, action_dim, &cfg.actor_hidden),
            cfg.actor_lr,
            &mut rng,
        )?;
        let critic = Tracked::new(
            &critic_spec(
                state_dim,
                action_dim,
                &cfg.critic_state_hidden,
                &cfg.critic_joint_hidden,
            ),
            cfg.critic_lr,
            &mut rng,
        )?;
        let n = cfg.batch_size;
        Ok(Ddpg {
            cfg,
            state_dim,
            action_dim,
            actor,
            critic,
            y: vec![0.0; n],
            dq: vec![0.0; n],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DdpgConfig {
        &self.cfg
    }

    /// The actor μ (for inspection, e.g. parameter counts).
    pub fn actor(&self) -> &Tracked {
        &self.actor
    }

    /// The critic Q.
    pub fn critic(&self) -> &Tracked {
        &self.critic
    }

    /// μ(s) for one state, written into `out` (length `action_dim`).
    pub fn act_into(&mut self, state: &[f32], out: &mut [f32]) -> Result<(), NnError> {
        crate::nn::check_len("action output", out, self.action_dim)?;
        out.copy_from_slice(self.actor.net.forward(state, &[], 1)?);
        Ok(())
    }

    /// One DDPG update (critic step, actor step, soft target updates) from a minibatch.
    /// Returns an error if the batch has the wrong shape or the weights became NaN or
    /// infinite; a diverged learner should be discarded (or reloaded from a saved file).
    pub fn update(&mut self, b: &Batch) -> Result<UpdateStats, NnError> {
        b.validate(self.state_dim, self.action_dim)?;
        let n = b.len;
        let gamma = self.cfg.gamma;
        ensure_len(&mut self.y, n);
        ensure_len(&mut self.dq, n);

        // y_i = r_i + γ (1 − done_i) Q'(s_{i+1}, μ'(s_{i+1}))
        let a2 = self.actor.target.forward(&b.s2, &[], n)?;
        let q2 = self.critic.target.forward(&b.s2, a2, n)?;
        for (((y, &r), &d), &q) in self.y.iter_mut().zip(&b.r).zip(&b.done).zip(q2) {
            *y = r + gamma * (1.0 - d) * q;
        }

        // Critic: minimise L = 1/N Σ (y_i − Q(s_i, a_i))²
        let q = self.critic.net.forward(&b.s, &b.a, n)?;
        let critic_loss = mse_loss(q, &self.y[..n], &mut self.dq[..n])?;
        self.critic.net.zero_grads();
        self.critic.net.backward_params(&self.dq[..n], n)?;
        self.critic.step()?;

        // Actor: ascend 1/N Σ ∇_a Q(s, a)|_{a=μ(s)} ∇_θ μ(s), i.e. minimise −mean Q(s, μ(s))
        let a_pi = self.actor.net.forward(&b.s, &[], n)?;
        let q_pi = self.critic.net.forward(&b.s, a_pi, n)?;
        let actor_q = q_pi.iter().sum::<f32>() / n as f32;
        self.dq[..n].fill(-1.0 / n as f32);
        let dl_da = self.critic.net.backward_extra(&self.dq[..n], n)?;
        self.actor.net.zero_grads();
        self.actor.net.backward_params(dl_da, n)?;
        self.actor.step()?;

        // θ' ← τθ + (1 − τ)θ'
        self.critic.soft_update(self.cfg.tau)?;
        self.actor.soft_update(self.cfg.tau)?;

        self.critic.check_finite("critic")?;
        self.actor.check_finite("actor")?;
        Ok(UpdateStats {
            critic_loss,
            actor_q,
        })
    }

    /// The weights and configuration, for an agent file.
    pub fn weights(&self) -> DdpgWeights {
        DdpgWeights {
            config: self.cfg.clone(),
            state_dim: self.state_dim,
            action_dim: self.action_dim,
            actor: self.actor.to_params(),
            critic: self.critic.to_params(),
        }
    }

    /// Rebuilds a learner from saved weights, validating every shape.
    pub fn from_weights(w: &DdpgWeights) -> Result<Self, NnError> {
        let mut d = Ddpg::new(w.config.clone(), w.state_dim, w.action_dim, 0)?;
        d.actor.load_params("actor", &w.actor)?;
        d.critic.load_params("critic", &w.critic)?;
        Ok(d)
    }
}

/// Test helpers shared by the DDPG, TD3 and ensemble tests: a one-step bandit whose best
/// action is a fixed target.
#[cfg(test)]
pub(crate) mod bandit;

#[cfg(test)]
mod tests;
