//! DDPG on pixels: the paper's CNN baseline (§III-A), Algorithm 1 with the CNN actor of
//! Table I and the CNN critic of Table II, readable top to bottom in [`CnnDdpg::update`].
//!
//! Inputs, where the paper is silent (the same reading as [`crate::nn::cnn`]):
//! - The actor μ sees the current 84×96×3 frame s_t.
//! - The critic Q sees the previous and the current frame (s_{t−1}, s_t) as 6 channels and the
//!   previous and the evaluated action (a_{t−1}, a) as 4 inputs. Q(s_t, a_t) is therefore
//!   Q([s_{t−1}, s_t], [a_{t−1}, a_t]) and the bootstrap term Q'(s_{t+1}, μ'(s_{t+1})) is
//!   Q'([s_t, s_{t+1}], [a_t, μ'(s_{t+1})]); the actor's gradient ∂Q/∂a is columns 2–3 of the
//!   critic's action gradient.
//!
//! Differences from Algorithm 1 as printed in the paper (those of [`crate::rl::ddpg`], plus
//! what pixels change):
//! 1. The target is `y = r + γ(1 − done)Q'(s', μ'(s'))`: transitions that end an episode do
//!    not bootstrap from s'.
//! 2. The actor step uses the critic *after* this update's critic step.
//! 3. Acting, exploration noise, the replay buffer and the loop over episodes belong to the
//!    trainer ([`crate::train::pixels`]); this module is the learner (`act` + `update`).
//! 4. Adam moments are not saved with the weights; a loaded agent restarts Adam.
//! 5. The architecture is fixed by Tables I–II: [`DdpgConfig`]'s hidden-width fields are not
//!    used, nor is its `buffer_capacity` (a pixel replay of 10⁶ transitions would need 24 GB;
//!    the trainer's `PixelConfig::replay_capacity` sets it).
//! 6. The actor loss may carry a penalty λ·mean ‖pre‖² on its pre-tanh outputs
//!    ([`CnnDdpg::set_pre_tanh_l2`]; the trainer's `PixelConfig::pre_tanh_l2`), which keeps the
//!    actions out of tanh's flat tails, where DDPG's actor gradient vanishes.

use super::pixel_replay::PixelBatch;
use super::{DdpgConfig, UpdateStats};
use crate::json::{FromJson, ToJson};
use crate::nn::cnn::{
    CnnActor, CnnCritic, CnnWeights, ACTION_DIM, CRITIC_ACTION_INPUTS, FRAME_LEN,
};
use crate::nn::{check_len, mse_loss, Adam, NnError};
use crate::rng::Rng;

/// A pixel DDPG learner: CNN actor μ and critic Q, their targets μ' and Q', and one Adam per
/// trained net.
#[derive(Clone, Debug)]
pub struct CnnDdpg {
    cfg: DdpgConfig,
    actor: CnnActor,
    actor_target: CnnActor,
    actor_opt: Adam,
    critic: CnnCritic,
    critic_target: CnnCritic,
    critic_opt: Adam,
    /// The critic's 4-wide action input being assembled, `[N × 4]`.
    q_actions: Vec<f32>,
    /// TD targets y, `[N]`.
    y: Vec<f32>,
    /// dL/dQ, `[N]`.
    dq: Vec<f32>,
    /// dL/dμ(s) for the actor's backward pass, `[N × 2]`.
    da: Vec<f32>,
    /// Weight of the actor's pre-tanh penalty (see [`CnnDdpg::set_pre_tanh_l2`]).
    pre_tanh_l2: f32,
}

/// Everything needed to rebuild a trained pixel DDPG agent (the weights of an agent file).
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct CnnDdpgWeights {
    /// The configuration it was trained with.
    pub config: DdpgConfig,
    /// θ^μ.
    pub actor: CnnWeights,
    /// θ^μ'.
    pub actor_target: CnnWeights,
    /// θ^Q.
    pub critic: CnnWeights,
    /// θ^Q'.
    pub critic_target: CnnWeights,
}

/// Writes `[left_i, right_i]` into each 4-wide row of `out`, where `left` and `right` are
/// 2-wide rows: the critic's (previous action, action) input.
fn pair_actions(out: &mut [f32], left: &[f32], right: &[f32]) {
    let rows = out.chunks_exact_mut(CRITIC_ACTION_INPUTS);
    let pairs = left
        .chunks_exact(ACTION_DIM)
        .zip(right.chunks_exact(ACTION_DIM));
    for (row, (l, r)) in rows.zip(pairs) {
        row[..ACTION_DIM].copy_from_slice(l);
        row[ACTION_DIM..].copy_from_slice(r);
    }
}

impl CnnDdpg {
    /// A freshly initialised learner; `seed` fixes the initial weights.
    pub fn new(cfg: DdpgConfig, seed: u64) -> Result<Self, NnError> {
        cfg.validate()?;
        let mut rng = Rng::new(seed);
        let actor = CnnActor::new(&mut rng);
        let critic = CnnCritic::new(&mut rng);
        let n = cfg.batch_size;
        Ok(CnnDdpg {
            actor_opt: Adam::new(actor.param_count(), cfg.actor_lr)?,
            critic_opt: Adam::new(critic.param_count(), cfg.critic_lr)?,
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            actor,
            critic,
            q_actions: vec![0.0; n * CRITIC_ACTION_INPUTS],
            y: vec![0.0; n],
            dq: vec![0.0; n],
            da: vec![0.0; n * ACTION_DIM],
            pre_tanh_l2: 0.0,
            cfg,
        })
    }

    /// Sets λ of the actor loss `−mean Q(s, μ(s)) + λ·mean ‖pre‖²`, with `pre` the actor's
    /// pre-tanh outputs (0 = plain DDPG). A training setting, not part of the weights. An
    /// error unless λ is finite and ≥ 0.
    pub fn set_pre_tanh_l2(&mut self, lambda: f32) -> Result<(), NnError> {
        if !(lambda.is_finite() && lambda >= 0.0) {
            return Err(NnError(format!(
                "pre_tanh_l2 must be a finite number ≥ 0, got {lambda}"
            )));
        }
        self.pre_tanh_l2 = lambda;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &DdpgConfig {
        &self.cfg
    }

    /// The actor μ (for inspection, e.g. parameter counts).
    pub fn actor(&self) -> &CnnActor {
        &self.actor
    }

    /// The critic Q.
    pub fn critic(&self) -> &CnnCritic {
        &self.critic
    }

    /// μ(s) for one 84×96×3 frame: the deterministic action (steer, gas/brake) in [−1, 1]².
    pub fn act(&mut self, frame: &[u8]) -> Result<[f32; 2], NnError> {
        check_len("frame to act on", frame, FRAME_LEN)?;
        let out = self.actor.forward(frame)?;
        Ok([out[0], out[1]])
    }

    /// One DDPG update (critic step, actor step, soft target updates) from a minibatch. An
    /// error if the batch is malformed or the weights became NaN or infinite.
    pub fn update(&mut self, b: &PixelBatch) -> Result<UpdateStats, NnError> {
        b.validate()?;
        let n = b.len;
        let gamma = self.cfg.gamma;
        grow(&mut self.q_actions, n * CRITIC_ACTION_INPUTS);
        grow(&mut self.y, n);
        grow(&mut self.dq, n);
        grow(&mut self.da, n * ACTION_DIM);
        let q_actions = &mut self.q_actions[..n * CRITIC_ACTION_INPUTS];
        let (y, dq, da) = (&mut self.y[..n], &mut self.dq[..n], &mut self.da[..n * 2]);

        // y_i = r_i + γ (1 − done_i) Q'([s_i, s_{i+1}], [a_i, μ'(s_{i+1})])
        let a2 = self.actor_target.forward(&b.next_frames)?;
        pair_actions(q_actions, &b.actions, a2);
        let q2 = self
            .critic_target
            .forward(&b.frames, &b.next_frames, q_actions)?;
        for (((y, &r), &d), &q) in y.iter_mut().zip(&b.rewards).zip(&b.done).zip(q2) {
            *y = r + gamma * (1.0 - d) * q;
        }

        // Critic: minimise L = 1/N Σ (y_i − Q([s_{i−1}, s_i], [a_{i−1}, a_i]))²
        pair_actions(q_actions, &b.prev_actions, &b.actions);
        let q = self.critic.forward(&b.prev_frames, &b.frames, q_actions)?;
        let critic_loss = mse_loss(q, y, dq)?;
        self.critic.zero_grad();
        self.critic.backward(dq)?;
        let (p, g) = self.critic.params_and_grads();
        self.critic_opt.step(p, g)?;

        // Actor: ascend 1/N Σ ∇_a Q(s, a)|_{a=μ(s)} ∇_θ μ(s), i.e. minimise −mean Q(s, μ(s)),
        // with the previous action as stored (only a_t is the actor's), plus λ·mean ‖pre‖².
        let a_pi = self.actor.forward(&b.frames)?;
        pair_actions(q_actions, &b.prev_actions, a_pi);
        let q_pi = self.critic.forward(&b.prev_frames, &b.frames, q_actions)?;
        let actor_q = q_pi.iter().sum::<f32>() / n as f32;
        dq.fill(-1.0 / n as f32);
        let dl_dq_actions = self.critic.action_grad(dq)?;
        for (g, row) in
            (da.chunks_exact_mut(ACTION_DIM)).zip(dl_dq_actions.chunks_exact(CRITIC_ACTION_INPUTS))
        {
            g.copy_from_slice(&row[ACTION_DIM..]);
        }
        self.actor.zero_grad();
        self.actor.backward(da, self.pre_tanh_l2 / n as f32)?;
        let (p, g) = self.actor.params_and_grads();
        self.actor_opt.step(p, g)?;

        // θ' ← τθ + (1 − τ)θ'
        self.critic_target
            .soft_update_from(&self.critic, self.cfg.tau);
        self.actor_target
            .soft_update_from(&self.actor, self.cfg.tau);

        let finite = |ok: bool, name: &str| {
            if ok {
                Ok(())
            } else {
                Err(NnError(format!(
                    "{name} weights became NaN or infinite: training diverged (lower the \
                     learning rates or check rewards for NaN)"
                )))
            }
        };
        finite(
            self.critic.all_finite() && self.critic_target.all_finite(),
            "critic",
        )?;
        finite(
            self.actor.all_finite() && self.actor_target.all_finite(),
            "actor",
        )?;
        Ok(UpdateStats {
            critic_loss,
            actor_q,
        })
    }

    /// The weights and configuration, for an agent file.
    pub fn weights(&self) -> CnnDdpgWeights {
        CnnDdpgWeights {
            config: self.cfg.clone(),
            actor: self.actor.weights(),
            actor_target: self.actor_target.weights(),
            critic: self.critic.weights(),
            critic_target: self.critic_target.weights(),
        }
    }

    /// Rebuilds a learner from saved weights, validating the configuration, every layer's
    /// shape and finiteness; the error names the net and layer.
    pub fn from_weights(w: &CnnDdpgWeights) -> Result<Self, NnError> {
        let mut d = CnnDdpg::new(w.config.clone(), 0)?;
        let prefix = |name: &'static str| move |e: NnError| NnError(format!("{name}: {e}"));
        d.actor.load_weights(&w.actor).map_err(prefix("actor"))?;
        (d.actor_target.load_weights(&w.actor_target)).map_err(prefix("target actor"))?;
        d.critic.load_weights(&w.critic).map_err(prefix("critic"))?;
        (d.critic_target.load_weights(&w.critic_target)).map_err(prefix("target critic"))?;
        let finite = d.actor.all_finite()
            && d.actor_target.all_finite()
            && d.critic.all_finite()
            && d.critic_target.all_finite();
        if !finite {
            return Err(NnError::new("the CNN weights hold NaN or infinite values"));
        }
        Ok(d)
    }
}

/// Grows `v` to at least `n` entries; scratch vectors only ever grow.
fn grow(v: &mut Vec<f32>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::cnn::FRAME_W;

    /// A frame lit on its left or right half (noise around a bright and a dark grey): the
    /// bandit's one feature. Both kinds have the same brightness, so the actor can only tell
    /// them apart by where the light is, not by how much there is.
    fn half_lit(left: bool, rng: &mut Rng) -> Vec<u8> {
        let mut f = vec![0u8; FRAME_LEN];
        for (i, px) in f.chunks_exact_mut(3).enumerate() {
            let lit = (i % FRAME_W < FRAME_W / 2) == left;
            px.fill(if lit { 160 } else { 30 } + (rng.next_u64() >> 58) as u8);
        }
        f
    }

    fn fast_cfg(batch_size: usize) -> DdpgConfig {
        DdpgConfig {
            actor_lr: 3e-4,
            tau: 0.01,
            batch_size,
            ..DdpgConfig::default()
        }
    }

    /// One-step episodes: a frame from `pool`, a random action, reward +steer on frames lit on
    /// the left and −steer on frames lit on the right.
    fn fill_bandit(b: &mut PixelBatch, pool: &[(bool, Vec<u8>)], rng: &mut Rng) {
        for row in 0..b.len {
            let (left, f) = &pool[rng.below(pool.len())];
            let px = row * FRAME_LEN..(row + 1) * FRAME_LEN;
            for frames in [&mut b.prev_frames, &mut b.frames, &mut b.next_frames] {
                frames[px.clone()].copy_from_slice(f);
            }
            let action = [rng.uniform_f32(-1.0, 1.0), rng.uniform_f32(-1.0, 1.0)];
            b.actions[row * 2..row * 2 + 2].copy_from_slice(&action);
            b.prev_actions[row * 2..row * 2 + 2].fill(0.0);
            b.rewards[row] = if *left { action[0] } else { -action[0] };
            b.done[row] = 1.0;
        }
    }

    #[test]
    fn learns_a_one_step_bandit_on_a_frame_feature() {
        let mut d = CnnDdpg::new(fast_cfg(4), 7).unwrap();
        let mut rng = Rng::new(8);
        let pool: Vec<(bool, Vec<u8>)> = (0..16)
            .map(|i| (i % 2 == 0, half_lit(i % 2 == 0, &mut rng)))
            .collect();
        let (left, right) = (half_lit(true, &mut rng), half_lit(false, &mut rng));
        let before = [d.act(&left).unwrap()[0], d.act(&right).unwrap()[0]];
        assert!(before.iter().all(|s| s.abs() < 0.01), "{before:?}");
        let mut b = PixelBatch::new(4);
        for _ in 0..120 {
            fill_bandit(&mut b, &pool, &mut rng);
            d.update(&b).unwrap();
        }
        let after = [d.act(&left).unwrap()[0], d.act(&right).unwrap()[0]];
        assert!(
            after[0] > 0.5 && after[1] < -0.5,
            "steer did not follow the light: left-lit {} → {}, right-lit {} → {}",
            before[0],
            after[0],
            before[1],
            after[1]
        );
    }

    /// One-step episodes where more steer and gas always pay (reward = steer + gas): plain
    /// DDPG drives both into tanh's flat tail, the pre-tanh penalty holds them where
    /// `∂Q/∂a · (1 − tanh²) = 2λ·pre`.
    #[test]
    fn the_pre_tanh_penalty_keeps_actions_out_of_saturation() {
        let mut rng = Rng::new(21);
        let pool = vec![(true, half_lit(true, &mut rng))];
        let run = |lambda: f32| {
            let mut d = CnnDdpg::new(fast_cfg(4), 5).unwrap();
            d.set_pre_tanh_l2(lambda).unwrap();
            let mut rng = Rng::new(22);
            let mut b = PixelBatch::new(4);
            for _ in 0..300 {
                fill_bandit(&mut b, &pool, &mut rng);
                for (row, r) in b.rewards.iter_mut().enumerate() {
                    *r = b.actions[2 * row] + b.actions[2 * row + 1];
                }
                d.update(&b).unwrap();
            }
            d.act(&pool[0].1).unwrap();
            d.actor().pre_activations().to_vec()
        };
        let plain = run(0.0);
        assert!(
            plain.iter().all(|&p| p > 2.0),
            "plain DDPG: pre-tanh {plain:?}"
        );
        let held = run(1.0);
        assert!(
            held.iter().all(|&p| p > 0.1 && p < 1.0),
            "λ = 1: pre-tanh {held:?}"
        );
        let mut d = CnnDdpg::new(fast_cfg(4), 5).unwrap();
        assert!(d.set_pre_tanh_l2(-1.0).is_err() && d.set_pre_tanh_l2(f32::NAN).is_err());
    }

    #[test]
    fn save_load_round_trip_gives_bit_identical_actions() {
        let mut d = CnnDdpg::new(fast_cfg(4), 3).unwrap();
        let mut rng = Rng::new(4);
        let pool = vec![
            (true, half_lit(true, &mut rng)),
            (false, half_lit(false, &mut rng)),
        ];
        let mut b = PixelBatch::new(4);
        for _ in 0..3 {
            fill_bandit(&mut b, &pool, &mut rng);
            d.update(&b).unwrap();
        }
        let json = crate::json::to_string(&d.weights());
        let w: CnnDdpgWeights = crate::config::json::read_strict(&json).unwrap();
        let mut e = CnnDdpg::from_weights(&w).unwrap();
        assert_eq!(e.weights(), d.weights());
        for (_, f) in &pool {
            let (x, y) = (d.act(f).unwrap(), e.act(f).unwrap());
            assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits));
        }
    }

    #[test]
    fn wrong_shapes_and_values_are_named_errors() {
        let mut d = CnnDdpg::new(fast_cfg(2), 1).unwrap();
        let mut w = d.weights();
        w.critic_target.layers[1].kernel_shape = vec![3, 3, 32, 63];
        let err = CnnDdpg::from_weights(&w).unwrap_err();
        assert!(
            err.0.starts_with("target critic") && err.0.contains("conv2"),
            "{err}"
        );
        let mut w = d.weights();
        w.actor.layers[4].bias.pop();
        let err = CnnDdpg::from_weights(&w).unwrap_err();
        assert!(
            err.0.contains("actor") && err.0.contains("dense2 bias"),
            "{err}"
        );
        let mut w = d.weights();
        std::mem::swap(&mut w.actor, &mut w.critic);
        assert!(CnnDdpg::from_weights(&w).is_err());
        let mut w = d.weights();
        w.actor.layers[0].kernel[0] = f32::NAN;
        assert!(CnnDdpg::from_weights(&w).is_err());
        let mut w = d.weights();
        w.config.tau = 0.0;
        assert!(CnnDdpg::from_weights(&w).unwrap_err().0.contains("tau"));

        assert!(d.act(&[0; 10]).is_err());
        let mut b = PixelBatch::new(2);
        b.actions.pop();
        assert!(d.update(&b).is_err());
        let mut b = PixelBatch::new(2);
        b.rewards[0] = f32::INFINITY;
        let err = d.update(&b).unwrap_err();
        assert!(err.0.contains("NaN or infinite"), "{err}");
    }
}
