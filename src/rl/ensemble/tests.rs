//! Tests of the ensemble: shapes, gradients, learning a bandit, agent files.

use super::*;
use crate::nn::gradcheck;
use crate::rl::ddpg::bandit;

/// A small, fast-learning configuration for tests.
pub(super) fn cfg(k: usize, backbone: Backbone) -> EnsembleConfig {
    EnsembleConfig {
        members: k,
        backbone,
        ddpg: DdpgConfig {
            actor_lr: 1e-3,
            tau: 0.01,
            ..DdpgConfig::default()
        },
        ..EnsembleConfig::default()
    }
}

/// The executed deterministic action: every member's action, combined.
fn act(e: &mut Ensemble, s: &[f32]) -> [f32; 2] {
    let mut members = vec![0.0; ACTION_DIM * e.members()];
    e.member_actions(s, &mut members).unwrap();
    e.combine(&members).unwrap()
}

/// Bandit batches for an ensemble: random member actions, executed = their mean, reward
/// −|executed − TARGET|².
fn fill(b: &mut Batch, rng: &mut Rng, k: usize) {
    bandit::fill(b, rng, 0);
    set_executed_and_reward(b, k);
}

/// Bandit batches as the trainer makes them: member actions are the members' current
/// actions plus exploration noise, so replayed "other members' actions" are close to
/// their policies (MADDPG's assumption; with uniformly random others each actor would
/// instead aim at the best response to random partners).
fn fill_on_policy(b: &mut Batch, rng: &mut Rng, e: &mut Ensemble) {
    bandit::fill(b, rng, 0);
    let (k, w, sd) = (e.members(), b.action_dim, b.state_dim);
    let mut m = vec![0.0; 2 * k];
    for i in 0..b.len {
        e.member_actions(&b.s[i * sd..][..sd], &mut m).unwrap();
        for (dst, &a) in b.a[i * w..][..2 * k].iter_mut().zip(&m) {
            *dst = (a + 0.3 * rng.normal() as f32).clamp(-1.0, 1.0);
        }
    }
    set_executed_and_reward(b, k);
}

fn set_executed_and_reward(b: &mut Batch, k: usize) {
    let w = b.action_dim;
    for i in 0..b.len {
        let row = &mut b.a[i * w..][..w];
        let (mut m0, mut m1) = (0.0, 0.0);
        for a in row[..2 * k].chunks_exact(2) {
            m0 += a[0] / k as f32;
            m1 += a[1] / k as f32;
        }
        row[2 * k] = m0;
        row[2 * k + 1] = m1;
        b.r[i] = -((m0 - bandit::TARGET[0]).powi(2) + (m1 - bandit::TARGET[1]).powi(2));
    }
}

#[test]
fn five_member_critics_see_the_state_and_all_ten_actions() {
    let e = Ensemble::new(EnsembleConfig::default(), 7, 1).unwrap();
    assert_eq!(e.members(), 5);
    assert_eq!(e.replay_action_dim(), 12);
    for k in 0..5 {
        let critics: Vec<_> = e.critic_nets(k).unwrap().collect();
        assert_eq!(critics.len(), 1);
        let c = critics[0];
        assert_eq!(c.extra_dim(), 10);
        assert_eq!(c.layer(2).in_dim(), 64 + 10);
        assert_eq!(c.param_count(), 512 + 4160 + (74 * 64 + 64) + 2080 + 33);
        assert_eq!(e.actor_net(k).unwrap().param_count(), 642);
    }
    let td3 = Ensemble::new(cfg(5, Backbone::Td3), 7, 1).unwrap();
    assert_eq!(td3.critic_nets(0).unwrap().count(), 2);
}

#[test]
fn ensemble_critic_gradients_match_finite_differences() {
    let e = Ensemble::new(EnsembleConfig::default(), 7, 2).unwrap();
    let mut c = e.critic_nets(0).unwrap().next().unwrap().clone();
    let last = c.layer_count() - 1;
    c.layer_params_mut(last)
        .iter_mut()
        .for_each(|v| *v *= 300.0);
    gradcheck::check(&mut c, 3, 11, 5, 3e-3);
}

#[test]
fn action_is_the_mean_of_member_actions() {
    let mut e = Ensemble::new(cfg(3, Backbone::Ddpg), 4, 3).unwrap();
    let s = [0.3, -0.1, 0.8, 0.0];
    let mut m = [0.0; 6];
    e.member_actions(&s, &mut m).unwrap();
    let a = act(&mut e, &s);
    let w = 1.0f32 / 3.0;
    assert_eq!(a[0], 0.0 + w * m[0] + w * m[2] + w * m[4]);
    assert_ne!(m[0], m[2], "members should start from different weights");
    assert!(e.combine(&m[..4]).is_err());
}

fn learns_bandit(backbone: Backbone, learned_weights: bool) {
    let k = 3;
    let mut e = Ensemble::new(
        EnsembleConfig {
            learned_weights,
            ..cfg(k, backbone)
        },
        3,
        7,
    )
    .unwrap();
    let mut rng = Rng::new(8);
    let mut b = Batch::new(64, 3, e.replay_action_dim());
    let s = [0.2, -0.4, 0.1];
    let before = bandit::miss(act(&mut e, &s));
    for _ in 0..1000 {
        fill_on_policy(&mut b, &mut rng, &mut e);
        e.update(&b).unwrap();
    }
    let after = bandit::miss(act(&mut e, &s));
    assert!(
        after < 0.15 && after < before,
        "{backbone:?}: mean action did not reach the target: {before} → {after}"
    );
    let w = e.member_weights();
    assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    if learned_weights {
        assert!(
            w.iter().any(|&v| (v - 1.0 / 3.0).abs() > 1e-4),
            "weights never moved: {w:?}"
        );
    }
}

#[test]
fn ddpg_ensemble_learns_a_one_step_bandit() {
    learns_bandit(Backbone::Ddpg, false);
}

#[test]
fn td3_ensemble_with_learned_weights_learns_a_one_step_bandit() {
    learns_bandit(Backbone::Td3, true);
}

#[test]
fn save_load_round_trip_gives_bit_identical_actions() {
    let mut e = Ensemble::new(
        EnsembleConfig {
            learned_weights: true,
            ..cfg(2, Backbone::Td3)
        },
        7,
        3,
    )
    .unwrap();
    let mut b = Batch::new(16, 7, e.replay_action_dim());
    let mut rng = Rng::new(2);
    for _ in 0..4 {
        fill(&mut b, &mut rng, 2);
        e.update(&b).unwrap();
    }
    let json = crate::json::to_string(&e.weights());
    let mut f = Ensemble::from_weights(&crate::config::json::read_strict(&json).unwrap()).unwrap();
    let s = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6, 0.7];
    assert_eq!(
        act(&mut e, &s).map(f32::to_bits),
        act(&mut f, &s).map(f32::to_bits)
    );
    assert_eq!(e.weights(), f.weights());
    let mut w = e.weights();
    w.members.pop();
    assert!(Ensemble::from_weights(&w)
        .unwrap_err()
        .0
        .contains("2 members"));
}

#[test]
fn member_counts_outside_one_to_eight_are_rejected() {
    for k in [0, 9] {
        let err = Ensemble::new(cfg(k, Backbone::Ddpg), 7, 0).unwrap_err();
        assert!(err.0.contains("members"), "{err}");
    }
    assert!(Ensemble::new(cfg(8, Backbone::Ddpg), 7, 0).is_ok());
}
