//! Weight initialisation as in Lillicrap et al. (DDPG, §7): hidden layers draw weights and
//! biases from U(±1/√fan_in); the final layer from U(±3·10⁻³), so the initial actions and Q
//! estimates are near zero and the tanh output is far from saturation.

use super::Mlp;
use crate::rng::Rng;

/// Half-width of the uniform range used for the final layer's weights and biases.
pub const FINAL_LAYER_RANGE: f32 = 3e-3;

/// Fills `params` (one layer's `W` then `b`) from U(±limit).
pub fn uniform(params: &mut [f32], limit: f32, rng: &mut Rng) {
    for p in params.iter_mut() {
        *p = rng.uniform_f32(-limit, limit);
    }
}

/// The fan-in limit 1/√fan_in of a hidden layer with `fan_in` inputs.
pub fn fan_in_limit(fan_in: usize) -> f32 {
    1.0 / (fan_in.max(1) as f32).sqrt()
}

/// Initialises every layer of `net`: fan-in uniform for hidden layers, U(±3e-3) for the last.
/// The fan-in of the layer that receives the extra (action) input counts those inputs too.
pub fn lillicrap(net: &mut Mlp, rng: &mut Rng) {
    let n = net.layer_count();
    for l in 0..n {
        let limit = if l + 1 == n {
            FINAL_LAYER_RANGE
        } else {
            fan_in_limit(net.layer(l).in_dim())
        };
        uniform(net.layer_params_mut(l), limit, rng);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{Activation, MlpSpec};

    #[test]
    fn hidden_layers_use_fan_in_and_the_last_layer_is_small() {
        let spec = MlpSpec {
            input_dim: 7,
            layers: vec![(64, Activation::Relu), (2, Activation::Tanh)],
            extra: None,
        };
        let mut net = Mlp::new(&spec).unwrap();
        lillicrap(&mut net, &mut Rng::new(1));
        let first = net.layer_params_mut(0).to_vec();
        let lim = 1.0 / 7f32.sqrt();
        assert!(first.iter().all(|v| v.abs() <= lim));
        assert!(
            first.iter().any(|v| v.abs() > 0.5 * lim),
            "range too narrow"
        );
        let last = net.layer_params_mut(1).to_vec();
        assert!(last.iter().all(|v| v.abs() <= FINAL_LAYER_RANGE));
        assert!(last.iter().any(|v| v.abs() > 1e-3));
    }
}
