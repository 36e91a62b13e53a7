//! TD3 (Fujimoto et al. 2018) as an alternative backbone (paper §VII, future work 1: "how about
//! using other backbone RL algorithms?"), with the same API as [`crate::rl::Ddpg`] and readable
//! top to bottom in [`Td3::update`].
//!
//! Differences from DDPG (Algorithm 1), all from the TD3 paper:
//! 1. Twin critics; the target uses the smaller of the two target critics (clipped double Q).
//! 2. Target policy smoothing: a' = clip(μ'(s') + clip(N(0, 0.2²), −0.5, 0.5), −1, 1).
//! 3. Delayed policy updates: the actor and all targets are updated every 2nd critic update.
//!
//! Differences from the TD3 paper: Lillicrap's initialisation and learning rates and the
//! paper's Table III/IV nets (TD3 used 400-300 nets, lr 1e-3 for both and τ = 0.005), so that
//! the comparison with DDPG changes only the algorithm.

use super::ddpg::DdpgConfig;
use super::nets::{actor_spec, critic_spec, ensure_len, Tracked, TrackedParams};
use super::replay::Batch;
use super::UpdateStats;
use crate::json::{FromJson, ToJson};
use crate::nn::{check_len, mse_loss, NnError};
use crate::rng::Rng;

/// The TD3-specific hyper-parameters.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct Td3Params {
    /// Standard deviation of the target policy smoothing noise.
    pub policy_noise: f32,
    /// The smoothing noise is clipped to ±this.
    pub noise_clip: f32,
    /// Critic updates per actor (and target) update.
    pub policy_delay: u32,
}

impl Default for Td3Params {
    fn default() -> Self {
        Td3Params {
            policy_noise: 0.2,
            noise_clip: 0.5,
            policy_delay: 2,
        }
    }
}

impl Td3Params {
    /// An error naming the first field that is out of range.
    pub fn validate(&self) -> Result<(), NnError> {
        if !(self.policy_noise.is_finite() && self.policy_noise >= 0.0) {
            return Err(NnError(format!(
                "policy_noise must be finite and ≥ 0, got {}",
                self.policy_noise
            )));
        }
        if !(self.noise_clip.is_finite() && self.noise_clip >= 0.0) {
            return Err(NnError(format!(
                "noise_clip must be finite and ≥ 0, got {}",
                self.noise_clip
            )));
        }
        if self.policy_delay == 0 {
            return Err(NnError::new("policy_delay must be ≥ 1"));
        }
        Ok(())
    }
}

/// Every hyper-parameter of TD3: DDPG's plus the TD3 extras.
#[derive(Clone, Debug, Default, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct Td3Config {
    /// Learning rates, γ, τ, batch, buffer and net sizes, as for DDPG.
    pub ddpg: DdpgConfig,
    /// Smoothing noise and policy delay.
    pub td3: Td3Params,
}

/// Adds clipped Gaussian smoothing noise to target actions `a` in place and clips them to the
/// tanh range [−1, 1] (TD3's target policy smoothing).
pub fn smooth_target_actions(a: &mut [f32], p: &Td3Params, rng: &mut Rng) {
    for v in a.iter_mut() {
        let eps = (p.policy_noise as f64 * rng.normal()) as f32;
        *v = (*v + eps.clamp(-p.noise_clip, p.noise_clip)).clamp(-1.0, 1.0);
    }
}

/// A TD3 learner: actor, twin critics, their targets and optimisers.
#[derive(Clone, Debug)]
pub struct Td3 {
    cfg: Td3Config,
    state_dim: usize,
    action_dim: usize,
    actor: Tracked,
    critics: [Tracked; 2],
    /// Draws the target smoothing noise.
    rng: Rng,
    /// Critic updates so far (drives the policy delay).
    updates: u64,
    /// The last actor objective, reported on steps without an actor update.
    last_actor_q: f32,
    a2: Vec<f32>,
    y: Vec<f32>,
    dq: Vec<f32>,
}

/// Everything needed to rebuild a trained TD3 agent.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct Td3Weights {
    /// The configuration it was trained with.
    pub config: Td3Config,
    /// State width.
    pub state_dim: usize,
    /// Action width.
    pub action_dim: usize,
    /// Actor and its target.
    pub actor: TrackedParams,
    /// Both critics and their targets.
    pub critics: [TrackedParams; 2],
}

impl Td3 {
    /// A freshly initialised learner; `seed` fixes the weights and the smoothing noise.
    pub fn new(
        cfg: Td3Config,
        state_dim: usize,
        action_dim: usize,
        seed: u64,
    ) -> Result<Self, NnError> {
        cfg.ddpg.validate()?;
        cfg.td3.validate()?;
        if state_dim == 0 || action_dim == 0 {
            return Err(NnError(format!(
                "state_dim and action_dim must be > 0, got {state_dim} and {action_dim}"
            )));
        }
        let d = &cfg.ddpg;
        let mut rng = Rng::new(seed);
        let actor = Tracked::new(
            &actor_spec(state_dim, action_dim, &d.actor_hidden),
            d.actor_lr,
            &mut rng,
        )?;
        let cspec = critic_spec(
            state_dim,
            action_dim,
            &d.critic_state_hidden,
            &d.critic_joint_hidden,
        );
        let critics = [
            Tracked::new(&cspec, d.critic_lr, &mut rng)?,
            Tracked::new(&cspec, d.critic_lr, &mut rng)?,
        ];
        Ok(Td3 {
            cfg,
            state_dim,
            action_dim,
            actor,
            critics,
            rng,
            updates: 0,
            last_actor_q: 0.0,
            a2: Vec::new(),
            y: Vec::new(),
            dq: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Td3Config {
        &self.cfg
    }

    /// μ(s) for one state, written into `out` (length `action_dim`).
    pub fn act_into(&mut self, state: &[f32], out: &mut [f32]) -> Result<(), NnError> {
        check_len("action output", out, self.action_dim)?;
        out.copy_from_slice(self.actor.net.forward(state, &[], 1)?);
        Ok(())
    }

    /// One TD3 update: both critics every call; actor and targets every `policy_delay` calls.
    pub fn update(&mut self, b: &Batch) -> Result<UpdateStats, NnError> {
        b.validate(self.state_dim, self.action_dim)?;
        let n = b.len;
        let (gamma, tau) = (self.cfg.ddpg.gamma, self.cfg.ddpg.tau);
        ensure_len(&mut self.y, n);
        ensure_len(&mut self.dq, n);
        ensure_len(&mut self.a2, n * self.action_dim);

        // a' = clip(μ'(s') + clip(ε, −c, c), −1, 1)
        let a2 = &mut self.a2[..n * self.action_dim];
        a2.copy_from_slice(self.actor.target.forward(&b.s2, &[], n)?);
        smooth_target_actions(a2, &self.cfg.td3, &mut self.rng);

        // y = r + γ (1 − done) min(Q'_1(s', a'), Q'_2(s', a'))
        let [c1, c2] = &mut self.critics;
        let q1 = c1.target.forward(&b.s2, a2, n)?;
        let q2 = c2.target.forward(&b.s2, a2, n)?;
        for ((((y, &r), &d), &q1), &q2) in self.y.iter_mut().zip(&b.r).zip(&b.done).zip(q1).zip(q2)
        {
            *y = r + gamma * (1.0 - d) * q1.min(q2);
        }

        // Both critics regress on the same target.
        let mut critic_loss = 0.0;
        for c in self.critics.iter_mut() {
            let q = c.net.forward(&b.s, &b.a, n)?;
            critic_loss += 0.5 * mse_loss(q, &self.y[..n], &mut self.dq[..n])?;
            c.net.zero_grads();
            c.net.backward_params(&self.dq[..n], n)?;
            c.step()?;
        }
        self.updates += 1;

        // Delayed actor step through Q_1, then all targets.
        if self
            .updates
            .is_multiple_of(self.cfg.td3.policy_delay as u64)
        {
            let c1 = &mut self.critics[0];
            let a_pi = self.actor.net.forward(&b.s, &[], n)?;
            let q_pi = c1.net.forward(&b.s, a_pi, n)?;
            self.last_actor_q = q_pi.iter().sum::<f32>() / n as f32;
            self.dq[..n].fill(-1.0 / n as f32);
            let dl_da = c1.net.backward_extra(&self.dq[..n], n)?;
            self.actor.net.zero_grads();
            self.actor.net.backward_params(dl_da, n)?;
            self.actor.step()?;
            for c in self.critics.iter_mut() {
                c.soft_update(tau)?;
            }
            self.actor.soft_update(tau)?;
        }

        self.critics[0].check_finite("critic 1")?;
        self.critics[1].check_finite("critic 2")?;
        self.actor.check_finite("actor")?;
        Ok(UpdateStats {
            critic_loss,
            actor_q: self.last_actor_q,
        })
    }

    /// The weights and configuration, for an agent file.
    pub fn weights(&self) -> Td3Weights {
        Td3Weights {
            config: self.cfg.clone(),
            state_dim: self.state_dim,
            action_dim: self.action_dim,
            actor: self.actor.to_params(),
            critics: [self.critics[0].to_params(), self.critics[1].to_params()],
        }
    }

    /// Rebuilds a learner from saved weights, validating every shape.
    pub fn from_weights(w: &Td3Weights) -> Result<Self, NnError> {
        let mut t = Td3::new(w.config.clone(), w.state_dim, w.action_dim, 0)?;
        t.actor.load_params("actor", &w.actor)?;
        t.critics[0].load_params("critic 1", &w.critics[0])?;
        t.critics[1].load_params("critic 2", &w.critics[1])?;
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::ddpg::bandit;

    fn fast_cfg() -> Td3Config {
        Td3Config {
            ddpg: DdpgConfig {
                actor_lr: 1e-3,
                tau: 0.01,
                ..DdpgConfig::default()
            },
            ..Td3Config::default()
        }
    }

    #[test]
    fn learns_a_one_step_bandit() {
        let mut t = Td3::new(fast_cfg(), 3, 2, 7).unwrap();
        let mut rng = Rng::new(8);
        let mut b = Batch::new(64, 3, 2);
        let s = [0.2, -0.4, 0.1];
        let before = bandit::miss(bandit::act(|a| t.act_into(&s, a)));
        for _ in 0..2000 {
            bandit::fill(&mut b, &mut rng, 0);
            t.update(&b).unwrap();
        }
        let after = bandit::miss(bandit::act(|a| t.act_into(&s, a)));
        assert!(
            after < 0.15 && after < before,
            "actor did not move to the target: {before} → {after}"
        );
    }

    #[test]
    fn actor_moves_only_every_policy_delay_updates() {
        let mut t = Td3::new(fast_cfg(), 3, 2, 1).unwrap();
        let mut b = Batch::new(16, 3, 2);
        bandit::fill(&mut b, &mut Rng::new(2), 0);
        let p0 = t.actor.net.params().to_vec();
        t.update(&b).unwrap();
        assert_eq!(
            t.actor.net.params(),
            &p0[..],
            "actor changed on a critic-only step"
        );
        t.update(&b).unwrap();
        assert_ne!(
            t.actor.net.params(),
            &p0[..],
            "actor did not change on the delayed step"
        );
    }

    #[test]
    fn smoothing_noise_is_clipped_and_actions_stay_in_range() {
        let p = Td3Params {
            policy_noise: 10.0,
            noise_clip: 0.5,
            policy_delay: 2,
        };
        let mut a = vec![0.0f32; 1000];
        a[0] = 0.9;
        smooth_target_actions(&mut a, &p, &mut Rng::new(3));
        assert!(a[1..].iter().all(|v| v.abs() <= 0.5));
        assert!(a[0] <= 1.0 && a[0] >= 0.399);
    }

    #[test]
    fn save_load_round_trip_gives_bit_identical_actions_and_bad_configs_fail() {
        let mut t = Td3::new(fast_cfg(), 7, 2, 3).unwrap();
        let mut b = Batch::new(32, 7, 2);
        bandit::fill(&mut b, &mut Rng::new(4), 0);
        for _ in 0..4 {
            t.update(&b).unwrap();
        }
        let json = crate::json::to_string(&t.weights());
        let mut u = Td3::from_weights(&crate::config::json::read_strict(&json).unwrap()).unwrap();
        let s = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6, 0.7];
        assert_eq!(
            bandit::act(|a| t.act_into(&s, a)).map(f32::to_bits),
            bandit::act(|a| u.act_into(&s, a)).map(f32::to_bits)
        );
        let bad = Td3Config {
            td3: Td3Params {
                policy_delay: 0,
                ..Td3Params::default()
            },
            ..Td3Config::default()
        };
        assert!(Td3::new(bad, 7, 2, 0)
            .unwrap_err()
            .0
            .contains("policy_delay"));
    }
}
