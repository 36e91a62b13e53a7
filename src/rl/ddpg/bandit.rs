use super::*;

/// The action that maximises the bandit's reward −|a − TARGET|².
pub(crate) const TARGET: [f32; 2] = [0.5, -0.3];

/// Fills `b` with one-step episodes: random state, random action in [−1, 1]², reward
/// −|a − TARGET|², done. `action_dim` may exceed 2 (the reward reads the first `2` after
/// `reward_offset`).
pub(crate) fn fill(b: &mut Batch, rng: &mut Rng, reward_offset: usize) {
    let ad = b.action_dim;
    for i in 0..b.len {
        for v in &mut b.s[i * b.state_dim..][..b.state_dim] {
            *v = rng.uniform_f32(-1.0, 1.0);
        }
        for v in &mut b.a[i * ad..][..ad] {
            *v = rng.uniform_f32(-1.0, 1.0);
        }
        let a = &b.a[i * ad + reward_offset..][..2];
        b.r[i] = -((a[0] - TARGET[0]).powi(2) + (a[1] - TARGET[1]).powi(2));
        b.done[i] = 1.0;
    }
}

/// The deterministic action `act_into` writes, as an array.
pub(crate) fn act(act_into: impl FnOnce(&mut [f32]) -> Result<(), NnError>) -> [f32; 2] {
    let mut a = [0.0; 2];
    act_into(&mut a).unwrap();
    a
}

/// Distance of an action from TARGET.
pub(crate) fn miss(a: [f32; 2]) -> f32 {
    ((a[0] - TARGET[0]).powi(2) + (a[1] - TARGET[1]).powi(2)).sqrt()
}
