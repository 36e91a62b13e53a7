//! The sensor-net actor (Table III) and critic (Table IV) architectures, and a network bundled
//! with its target copy and optimiser — the unit DDPG, TD3 and the ensemble are built from.

use crate::json::{FromJson, ToJson};
use crate::nn::init::lillicrap;
use crate::nn::mlp::ExtraInput;
use crate::nn::profile::span;
use crate::nn::{Activation, Adam, Mlp, MlpParams, MlpSpec, NnError};
use crate::rng::Rng;

/// Actor μ(s): `state → hidden… (ReLU) → action (tanh)`. Table III: 7 → 64 → 2, 642 params.
pub fn actor_spec(state_dim: usize, action_dim: usize, hidden: &[usize]) -> MlpSpec {
    let mut layers: Vec<(usize, Activation)> =
        hidden.iter().map(|&h| (h, Activation::Relu)).collect();
    layers.push((action_dim, Activation::Tanh));
    MlpSpec {
        input_dim: state_dim,
        layers,
        extra: None,
    }
}

/// Critic Q(s, a): `state → state_hidden… (ReLU)`, then the `action_inputs` actions are
/// concatenated, `→ joint_hidden… (ReLU) → 1`. Table IV: 7 → 64 → 64, ⊕2 → 64 → 32 → 1,
/// 11,073 params. The ensemble passes all K members' actions (`action_inputs = 2K`).
pub fn critic_spec(
    state_dim: usize,
    action_inputs: usize,
    state_hidden: &[usize],
    joint_hidden: &[usize],
) -> MlpSpec {
    let mut layers: Vec<(usize, Activation)> = state_hidden
        .iter()
        .chain(joint_hidden)
        .map(|&h| (h, Activation::Relu))
        .collect();
    layers.push((1, Activation::Identity));
    MlpSpec {
        input_dim: state_dim,
        layers,
        extra: Some(ExtraInput {
            layer: state_hidden.len(),
            dim: action_inputs,
        }),
    }
}

/// A network, its target copy θ' (initialised equal, then tracking by Polyak averaging) and
/// the Adam state that trains it.
#[derive(Clone, Debug)]
pub struct Tracked {
    /// The trained network θ.
    pub net: Mlp,
    /// The target network θ'.
    pub target: Mlp,
    /// Adam over `net`'s flat parameters.
    pub opt: Adam,
}

/// The serialised form of a [`Tracked`] network (the optimiser state is not saved).
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct TrackedParams {
    /// θ.
    pub net: MlpParams,
    /// θ'.
    pub target: MlpParams,
}

impl Tracked {
    /// A Lillicrap-initialised network of shape `spec` with an equal target, trained at `lr`.
    pub fn new(spec: &MlpSpec, lr: f32, rng: &mut Rng) -> Result<Self, NnError> {
        let mut net = Mlp::new(spec)?;
        lillicrap(&mut net, rng);
        let target = net.clone();
        let opt = Adam::new(net.param_count(), lr)?;
        Ok(Tracked { net, target, opt })
    }

    /// One Adam step on the gradients accumulated in `net`.
    pub fn step(&mut self) -> Result<(), NnError> {
        let (p, g) = self.net.params_and_grads();
        span("Adam", || self.opt.step(p, g))
    }

    /// θ' ← τθ + (1 − τ)θ'.
    pub fn soft_update(&mut self, tau: f32) -> Result<(), NnError> {
        span("target updates", || {
            self.target.soft_update_from(&self.net, tau)
        })
    }

    /// True if no weight of θ or θ' is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        self.net.all_finite() && self.target.all_finite()
    }

    /// An error naming `name` if θ or θ' holds a NaN or infinity (training diverged).
    pub fn check_finite(&self, name: &str) -> Result<(), NnError> {
        if span("finiteness checks", || self.is_finite()) {
            Ok(())
        } else {
            Err(NnError(format!(
                "{name} weights became NaN or infinite: training diverged (lower the learning rates or check rewards for NaN)"
            )))
        }
    }

    /// Serialisable θ and θ'.
    pub fn to_params(&self) -> TrackedParams {
        TrackedParams {
            net: self.net.to_params(),
            target: self.target.to_params(),
        }
    }

    /// Loads θ and θ' after shape validation; `name` prefixes error messages.
    pub fn load_params(&mut self, name: &str, p: &TrackedParams) -> Result<(), NnError> {
        let mut net = self.net.clone();
        net.load_params(name, &p.net)?;
        self.target
            .load_params(&format!("{name} target"), &p.target)?;
        self.net = net;
        Ok(())
    }
}

/// Grows `v` to at least `n` entries; scratch vectors only ever grow.
pub(crate) fn ensure_len(v: &mut Vec<f32>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck;

    #[test]
    fn paper_nets_have_the_table_iii_and_iv_parameter_counts() {
        let actor = Mlp::new(&actor_spec(7, 2, &[64])).unwrap();
        assert_eq!(actor.param_count(), 642);
        let critic = Mlp::new(&critic_spec(7, 2, &[64, 64], &[64, 32])).unwrap();
        assert_eq!(critic.param_count(), 11_073);
        let counts: Vec<usize> = (0..critic.layer_count())
            .map(|l| critic.layer(l).param_len())
            .collect();
        assert_eq!(counts, vec![512, 4160, 4288, 2080, 33]);
    }

    #[test]
    fn full_actor_gradients_match_finite_differences() {
        let mut t = Tracked::new(&actor_spec(7, 2, &[64]), 1e-3, &mut Rng::new(1)).unwrap();
        // Larger weights than the init so the tanh is exercised away from its linear part.
        for v in t.net.params_mut() {
            *v *= 4.0;
        }
        gradcheck::check(&mut t.net, 5, 1, 2, 1e-2);
    }

    #[test]
    fn full_critic_gradients_match_finite_differences() {
        let mut t = Tracked::new(
            &critic_spec(7, 2, &[64, 64], &[64, 32]),
            1e-3,
            &mut Rng::new(3),
        )
        .unwrap();
        // Scale the tiny final layer up so every layer's gradient is well above f32 noise.
        let last = t.net.layer_count() - 1;
        for v in t.net.layer_params_mut(last) {
            *v *= 300.0;
        }
        gradcheck::check(&mut t.net, 4, 7, 4, 1e-2);
    }
}
