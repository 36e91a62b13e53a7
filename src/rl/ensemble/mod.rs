//! The paper's ensemble (§III-D): K actor–critic members share the state; the action taken is
//! the mean of the members' actions; each critic sees the state and *all* K members' actions,
//! as in MADDPG (Lowe et al. 2017). Readable top to bottom in [`Ensemble::update`].
//!
//! Differences from MADDPG:
//! 1. One agent, not K: all members see the same state, share one reward, and the environment
//!    receives one action, the mean of the members' (noisy) actions. In MADDPG each actor
//!    drives its own agent in a multi-agent game.
//! 2. Each critic Q_k sees the state once and the K actions concatenated after its state layers
//!    (Table IV with 2K action inputs: the concatenating layer has 64 + 2K inputs).
//! 3. Critic k's target uses every member's *actual* target actor at s' — all are available,
//!    so MADDPG's approximate inference of other agents' policies is not needed.
//! 4. The replay buffer stores all K members' noisy actions (what the critics learn from) and
//!    the executed aggregate, which learning does not read (kept for analysis and Fig. 4 bins).
//!    Action row layout: `[a_1 (2), …, a_K (2), a_executed (2)]`, width `2K + 2`.
//! 5. Actor k is improved through its own critic with its own action replaced by μ_k(s) and
//!    the other members' actions taken from the replay batch, exactly as MADDPG. This relies
//!    on replayed actions being near the members' current policies (true once exploration
//!    noise is small); with far-off replayed partners each actor learns a best response to
//!    them instead (the ensemble bandit test shows both). Alternatives
//!    not taken: the others' *current* actions μ_j(s) (a joint on-policy gradient that couples
//!    the members more tightly), or one shared critic evaluating the mean action.
//! 6. Members are updated one after another within one update, each seeing the same batch.
//! 7. Optional TD3 members (paper §VII item 1): twin critics per member (each seeing all
//!    actions), smoothing noise on every target actor's action, actor and target updates
//!    every `policy_delay` updates.
//! 8. Optional learned ensemble weights (paper §VII item 2): the action is Σ_j softmax(z)_j
//!    μ_j(s); the K logits z are trained by Adam to maximise the mean over members of
//!    Q_k(s, ā, …, ā), with the weighted action ā placed in every member's action slot (the
//!    critics' value of the ensemble agreeing on ā). Off by default (the paper uses the mean).
//! 9. The paper does not give K; 5 by default, 1–8 allowed.

mod weights;

use super::ddpg::DdpgConfig;
use super::nets::{actor_spec, critic_spec, ensure_len, Tracked, TrackedParams};
use super::replay::Batch;
use super::td3::{smooth_target_actions, Td3Params};
use super::{Backbone, UpdateStats};
use crate::json::{FromJson, ToJson};
use crate::nn::{check_len, copy_row, mse_loss, Adam, NnError};
use crate::rng::Rng;

/// Width of one member's action (steer, gas/brake).
pub const ACTION_DIM: usize = 2;
/// Largest ensemble allowed.
pub const MAX_MEMBERS: usize = 8;

/// Every hyper-parameter of the ensemble.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct EnsembleConfig {
    /// Number of members K, 1–8.
    pub members: usize,
    /// The algorithm every member runs.
    pub backbone: Backbone,
    /// Learning rates, γ, τ, batch, buffer and net sizes, shared by all members.
    pub ddpg: DdpgConfig,
    /// TD3 extras, used when `backbone` is `Td3`.
    pub td3: Td3Params,
    /// Learn softmax weights over members instead of taking the plain mean.
    pub learned_weights: bool,
    /// Adam step size of the weight logits.
    pub weights_lr: f32,
}

impl Default for EnsembleConfig {
    fn default() -> Self {
        EnsembleConfig {
            members: 5,
            backbone: Backbone::Ddpg,
            ddpg: DdpgConfig::default(),
            td3: Td3Params::default(),
            learned_weights: false,
            weights_lr: 1e-3,
        }
    }
}

impl EnsembleConfig {
    /// An error naming the first field that is out of range.
    pub fn validate(&self) -> Result<(), NnError> {
        if !(1..=MAX_MEMBERS).contains(&self.members) {
            return Err(NnError(format!(
                "members must be 1–{MAX_MEMBERS}, got {}",
                self.members
            )));
        }
        self.ddpg.validate()?;
        if self.backbone == Backbone::Td3 {
            self.td3.validate()?;
        }
        if !(self.weights_lr.is_finite() && self.weights_lr > 0.0) {
            return Err(NnError(format!(
                "weights_lr must be finite and > 0, got {}",
                self.weights_lr
            )));
        }
        Ok(())
    }

    fn policy_delay(&self) -> u64 {
        match self.backbone {
            Backbone::Ddpg => 1,
            Backbone::Td3 => self.td3.policy_delay as u64,
        }
    }
}

/// One member: an actor and its critic (two for TD3), with targets and optimisers.
#[derive(Clone, Debug)]
struct Member {
    actor: Tracked,
    critics: Vec<Tracked>,
}

/// A saved member.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct MemberParams {
    /// Actor and its target.
    pub actor: TrackedParams,
    /// Critic(s) and their targets.
    pub critics: Vec<TrackedParams>,
}

/// Everything needed to rebuild a trained ensemble (an agent file).
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct EnsembleParams {
    /// The configuration it was trained with.
    pub config: EnsembleConfig,
    /// State width.
    pub state_dim: usize,
    /// The members in order.
    pub members: Vec<MemberParams>,
    /// Ensemble weight logits (all zero = plain mean).
    pub logits: Vec<f32>,
}

/// The K-member ensemble learner.
#[derive(Clone, Debug)]
pub struct Ensemble {
    cfg: EnsembleConfig,
    state_dim: usize,
    members: Vec<Member>,
    /// Softmax logits of the ensemble weights (used only with `learned_weights`).
    logits: Vec<f32>,
    logit_opt: Adam,
    /// Draws TD3 smoothing noise.
    rng: Rng,
    updates: u64,
    last_actor_q: f32,
    /// Scratch, `[N×2K]`: the replay's member actions; the same with member k's replaced by
    /// μ_k(s); the target actions at s'.
    joint: Vec<f32>,
    joint_pi: Vec<f32>,
    joint2: Vec<f32>,
    /// Scratch, `[N]`: targets, dL/dQ, min over twin target critics.
    y: Vec<f32>,
    dq: Vec<f32>,
    qmin: Vec<f32>,
    /// Scratch, `[N×2]`: dL/da_k; ā and dL/dā for the weight step.
    da: Vec<f32>,
    abar: Vec<f32>,
    /// Scratch for the logit gradient, `[K]`.
    grad_z: Vec<f32>,
}

/// Copies `src` (`[n×w]`) into columns `col..col + w` of `dst` (`[n×dst_w]`).
fn put_cols(dst: &mut [f32], dst_w: usize, col: usize, src: &[f32], w: usize) {
    for (d, s) in dst.chunks_exact_mut(dst_w).zip(src.chunks_exact(w)) {
        copy_row(&mut d[col..col + w], s);
    }
}

/// Copies columns `col..col + w` of `src` (`[n×src_w]`) into `dst` (`[n×w]`).
fn get_cols(dst: &mut [f32], w: usize, src: &[f32], src_w: usize, col: usize) {
    for (d, s) in dst.chunks_exact_mut(w).zip(src.chunks_exact(src_w)) {
        copy_row(d, &s[col..col + w]);
    }
}

impl Ensemble {
    /// A freshly initialised ensemble for `state_dim` inputs; `seed` fixes all members' weights
    /// (each member draws from its own stream, so members differ).
    pub fn new(cfg: EnsembleConfig, state_dim: usize, seed: u64) -> Result<Self, NnError> {
        cfg.validate()?;
        if state_dim == 0 {
            return Err(NnError::new("state_dim must be > 0"));
        }
        let k = cfg.members;
        let d = &cfg.ddpg;
        let aspec = actor_spec(state_dim, ACTION_DIM, &d.actor_hidden);
        let cspec = critic_spec(
            state_dim,
            ACTION_DIM * k,
            &d.critic_state_hidden,
            &d.critic_joint_hidden,
        );
        let n_critics = match cfg.backbone {
            Backbone::Ddpg => 1,
            Backbone::Td3 => 2,
        };
        let mut members = Vec::with_capacity(k);
        for j in 0..k {
            let mut rng = Rng::derive(seed, j as u64 + 1);
            let actor = Tracked::new(&aspec, d.actor_lr, &mut rng)?;
            let critics = (0..n_critics)
                .map(|_| Tracked::new(&cspec, d.critic_lr, &mut rng))
                .collect::<Result<Vec<_>, _>>()?;
            members.push(Member { actor, critics });
        }
        Ok(Ensemble {
            logit_opt: Adam::new(k, cfg.weights_lr)?,
            rng: Rng::derive(seed, 0),
            cfg,
            state_dim,
            members,
            logits: vec![0.0; k],
            updates: 0,
            last_actor_q: 0.0,
            joint: Vec::new(),
            joint_pi: Vec::new(),
            joint2: Vec::new(),
            y: Vec::new(),
            dq: Vec::new(),
            qmin: Vec::new(),
            da: Vec::new(),
            abar: Vec::new(),
            grad_z: vec![0.0; k],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnsembleConfig {
        &self.cfg
    }

    /// Number of members K.
    pub fn members(&self) -> usize {
        self.members.len()
    }

    /// Width of the replay buffer's action rows: `2K` member actions then the executed 2.
    pub fn replay_action_dim(&self) -> usize {
        ACTION_DIM * self.members.len() + ACTION_DIM
    }

    /// Member `k`'s critic(s) (for inspection, e.g. shapes).
    pub fn critic_nets(&self, k: usize) -> Option<impl Iterator<Item = &crate::nn::Mlp>> {
        self.members
            .get(k)
            .map(|m| m.critics.iter().map(|c| &c.net))
    }

    /// Member `k`'s actor network.
    pub fn actor_net(&self, k: usize) -> Option<&crate::nn::Mlp> {
        self.members.get(k).map(|m| &m.actor.net)
    }

    /// The aggregation weights: softmax of the logits, or 1/K each for the plain mean.
    pub fn member_weights(&self) -> Vec<f32> {
        let mut w = vec![0.0; self.members.len()];
        self.weights_into(&mut w);
        w
    }

    fn weights_into(&self, w: &mut [f32]) {
        if self.cfg.learned_weights {
            weights::softmax(&self.logits, w);
        } else {
            w.fill(1.0 / self.members.len() as f32);
        }
    }

    /// Every member's deterministic action μ_k(s) for one state, into `out` (`[K×2]`), so the
    /// trainer can add noise per member before [`Ensemble::combine`].
    pub fn member_actions(&mut self, state: &[f32], out: &mut [f32]) -> Result<(), NnError> {
        check_len(
            "member actions output",
            out,
            self.members.len() * ACTION_DIM,
        )?;
        for (m, o) in self
            .members
            .iter_mut()
            .zip(out.chunks_exact_mut(ACTION_DIM))
        {
            o.copy_from_slice(m.actor.net.forward(state, &[], 1)?);
        }
        Ok(())
    }

    /// The executed action for the given member actions (`[K×2]`): their mean, or their
    /// learned weighted mean.
    pub fn combine(&self, member_actions: &[f32]) -> Result<[f32; 2], NnError> {
        let k = self.members.len();
        check_len("member actions", member_actions, k * ACTION_DIM)?;
        let mut w = [0.0f32; MAX_MEMBERS];
        self.weights_into(&mut w[..k]);
        let mut out = [0.0f32; 2];
        for (a, &wj) in member_actions.chunks_exact(ACTION_DIM).zip(&w[..k]) {
            out[0] += wj * a[0];
            out[1] += wj * a[1];
        }
        Ok(out)
    }

    /// Writes a replay action row (`[a_1, …, a_K, executed]`) into `out`.
    pub fn replay_action(
        &self,
        member_actions: &[f32],
        executed: [f32; 2],
        out: &mut [f32],
    ) -> Result<(), NnError> {
        let k2 = self.members.len() * ACTION_DIM;
        check_len("member actions", member_actions, k2)?;
        check_len("replay action row", out, k2 + ACTION_DIM)?;
        out[..k2].copy_from_slice(member_actions);
        out[k2..].copy_from_slice(&executed);
        Ok(())
    }

    /// One ensemble update: for every member, its critic step(s), then (every policy delay)
    /// its actor step and soft target updates; then, if enabled, one step of the weights.
    pub fn update(&mut self, b: &Batch) -> Result<UpdateStats, NnError> {
        let k_members = self.members.len();
        let aw = ACTION_DIM * k_members; // critic action inputs
        b.validate(self.state_dim, aw + ACTION_DIM)?;
        let n = b.len;
        let (gamma, tau) = (self.cfg.ddpg.gamma, self.cfg.ddpg.tau);
        for v in [&mut self.joint, &mut self.joint_pi, &mut self.joint2] {
            ensure_len(v, n * aw);
        }
        for v in [&mut self.y, &mut self.dq, &mut self.qmin] {
            ensure_len(v, n);
        }
        ensure_len(&mut self.da, n * ACTION_DIM);
        let joint = &mut self.joint[..n * aw];
        let joint_pi = &mut self.joint_pi[..n * aw];
        let joint2 = &mut self.joint2[..n * aw];
        let (y, dq, qmin) = (&mut self.y[..n], &mut self.dq[..n], &mut self.qmin[..n]);
        let da = &mut self.da[..n * ACTION_DIM];

        // The members' replayed actions a_1..a_K (the executed action is not used).
        get_cols(joint, aw, &b.a, aw + ACTION_DIM, 0);

        // Every target actor's action at s': a'_j = μ'_j(s') (TD3: smoothed).
        for (j, m) in self.members.iter_mut().enumerate() {
            let a2 = m.actor.target.forward(&b.s2, &[], n)?;
            put_cols(joint2, aw, j * ACTION_DIM, a2, ACTION_DIM);
        }
        if self.cfg.backbone == Backbone::Td3 {
            smooth_target_actions(joint2, &self.cfg.td3, &mut self.rng);
        }

        self.updates += 1;
        let actor_step = self.updates.is_multiple_of(self.cfg.policy_delay());
        let (mut critic_loss, mut actor_q) = (0.0, 0.0);
        for (k, m) in self.members.iter_mut().enumerate() {
            // y_k = r + γ (1 − done) min_c Q'_{k,c}(s', a'_1..a'_K)
            qmin.fill(f32::INFINITY);
            for c in m.critics.iter_mut() {
                let q2 = c.target.forward(&b.s2, joint2, n)?;
                qmin.iter_mut().zip(q2).for_each(|(a, &b)| *a = a.min(b));
            }
            for (((y, &r), &d), &q) in y.iter_mut().zip(&b.r).zip(&b.done).zip(qmin.iter()) {
                *y = r + gamma * (1.0 - d) * q;
            }

            // Critic(s) k: minimise mean (y_k − Q_k(s, a_1..a_K))²
            let loss_share = 1.0 / (m.critics.len() * k_members) as f32;
            for c in m.critics.iter_mut() {
                let q = c.net.forward(&b.s, joint, n)?;
                critic_loss += mse_loss(q, y, dq)? * loss_share;
                c.net.zero_grads();
                c.net.backward_params(dq, n)?;
                c.step()?;
            }

            if actor_step {
                // Actor k: ascend Q_k(s, a_1..μ_k(s)..a_K), the others' actions from replay.
                let a_pi = m.actor.net.forward(&b.s, &[], n)?;
                joint_pi.copy_from_slice(joint);
                put_cols(joint_pi, aw, k * ACTION_DIM, a_pi, ACTION_DIM);
                let c0 = &mut m.critics[0];
                let q_pi = c0.net.forward(&b.s, joint_pi, n)?;
                actor_q += q_pi.iter().sum::<f32>() / (n * k_members) as f32;
                dq.fill(-1.0 / n as f32);
                let dl_dall = c0.net.backward_extra(dq, n)?;
                get_cols(da, ACTION_DIM, dl_dall, aw, k * ACTION_DIM);
                m.actor.net.zero_grads();
                m.actor.net.backward_params(da, n)?;
                m.actor.step()?;

                // θ' ← τθ + (1 − τ)θ'
                for c in m.critics.iter_mut() {
                    c.soft_update(tau)?;
                }
                m.actor.soft_update(tau)?;
            }
        }
        if actor_step {
            self.last_actor_q = actor_q;
            if self.cfg.learned_weights {
                self.weight_gradient(&b.s, n)?;
                self.logit_opt.step(&mut self.logits, &self.grad_z)?;
            }
        }

        for (k, m) in self.members.iter().enumerate() {
            // Names are built only for the error (this runs after every update).
            if !m.actor.is_finite() {
                m.actor.check_finite(&format!("member {k} actor"))?;
            }
            for c in &m.critics {
                if !c.is_finite() {
                    c.check_finite(&format!("member {k} critic"))?;
                }
            }
        }
        if !self.logits.iter().all(|v| v.is_finite()) {
            return Err(NnError::new(
                "ensemble weight logits became NaN or infinite",
            ));
        }
        Ok(UpdateStats {
            critic_loss,
            actor_q: self.last_actor_q,
        })
    }

    /// The weights and configuration, for an agent file.
    pub fn weights(&self) -> EnsembleParams {
        EnsembleParams {
            config: self.cfg.clone(),
            state_dim: self.state_dim,
            members: self
                .members
                .iter()
                .map(|m| MemberParams {
                    actor: m.actor.to_params(),
                    critics: m.critics.iter().map(Tracked::to_params).collect(),
                })
                .collect(),
            logits: self.logits.clone(),
        }
    }

    /// Rebuilds an ensemble from saved weights, validating every shape.
    pub fn from_weights(w: &EnsembleParams) -> Result<Self, NnError> {
        let mut e = Ensemble::new(w.config.clone(), w.state_dim, 0)?;
        if w.members.len() != e.members.len() || w.logits.len() != e.members.len() {
            return Err(NnError(format!(
                "ensemble file: config says {} members, file has {} members and {} logits",
                e.members.len(),
                w.members.len(),
                w.logits.len()
            )));
        }
        for (k, (m, p)) in e.members.iter_mut().zip(&w.members).enumerate() {
            m.actor
                .load_params(&format!("member {k} actor"), &p.actor)?;
            if p.critics.len() != m.critics.len() {
                return Err(NnError(format!(
                    "member {k}: expected {} critics, got {}",
                    m.critics.len(),
                    p.critics.len()
                )));
            }
            for (c, (net, cp)) in m.critics.iter_mut().zip(&p.critics).enumerate() {
                net.load_params(&format!("member {k} critic {c}"), cp)?;
            }
        }
        if !w.logits.iter().all(|v| v.is_finite()) {
            return Err(NnError::new(
                "ensemble file: weight logits contain NaN or infinity",
            ));
        }
        e.logits.copy_from_slice(&w.logits);
        Ok(e)
    }
}

#[cfg(test)]
mod tests;
