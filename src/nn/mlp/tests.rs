use super::*;
use crate::nn::gradcheck;
use crate::nn::init::lillicrap;
use crate::rng::Rng;

fn small_spec() -> MlpSpec {
    MlpSpec {
        input_dim: 3,
        layers: vec![
            (6, Activation::Relu),
            (5, Activation::Tanh),
            (2, Activation::Identity),
        ],
        extra: Some(ExtraInput { layer: 1, dim: 2 }),
    }
}

fn random_net(spec: &MlpSpec, seed: u64) -> Mlp {
    let mut net = Mlp::new(spec).unwrap();
    let mut rng = Rng::new(seed);
    for v in net.params_mut() {
        *v = rng.uniform_f32(-1.0, 1.0);
    }
    net
}

#[test]
fn mlp_with_extra_input_gradients_match_finite_differences() {
    let mut net = random_net(&small_spec(), 2);
    gradcheck::check(&mut net, 4, 1, 3, 1e-2);
}

#[test]
fn extra_input_at_the_first_layer_works() {
    let spec = MlpSpec {
        input_dim: 2,
        layers: vec![(4, Activation::Tanh), (1, Activation::Identity)],
        extra: Some(ExtraInput { layer: 0, dim: 3 }),
    };
    let mut net = random_net(&spec, 4);
    assert_eq!(net.layer(0).in_dim(), 5);
    gradcheck::check(&mut net, 3, 1, 5, 1e-2);
}

#[test]
fn forward_of_one_row_equals_the_same_row_inside_a_batch() {
    let mut net = random_net(&small_spec(), 6);
    let x = [0.1, -0.2, 0.3, 0.5, 0.4, -0.9];
    let e = [0.7, -0.1, 0.2, 0.3];
    let both = net.forward(&x, &e, 2).unwrap().to_vec();
    let second = net.forward(&x[3..], &e[2..], 1).unwrap().to_vec();
    assert_eq!(&both[2..], &second[..]);
}

#[test]
fn params_round_trip_and_wrong_shapes_are_named_errors() {
    let mut net = random_net(&small_spec(), 7);
    lillicrap(&mut net, &mut Rng::new(8));
    let p = net.to_params();
    let json = crate::json::to_string(&p);
    let back: MlpParams = crate::config::json::read_strict(&json).unwrap();
    let mut other = Mlp::new(&small_spec()).unwrap();
    other.load_params("critic", &back).unwrap();
    assert_eq!(other.params(), net.params());

    let mut bad = back.clone();
    bad.layers[1].in_dim = 4;
    let err = other.load_params("critic", &bad).unwrap_err();
    assert!(
        err.0.contains("critic layer 1") && err.0.contains("expected shape 8×5"),
        "{err}"
    );
    let mut short = back.clone();
    short.layers[2].weights.pop();
    let err = other.load_params("critic", &short).unwrap_err();
    assert!(
        err.0.contains("critic layer 2") && err.0.contains("expected 10 weights"),
        "{err}"
    );
    let mut nan = back;
    nan.layers[0].bias[0] = f32::NAN;
    assert!(other.load_params("critic", &nan).is_err());
    assert_eq!(
        other.params(),
        net.params(),
        "failed loads must not change the net"
    );
}

#[test]
fn soft_update_moves_by_tau() {
    let a = random_net(&small_spec(), 9);
    let mut t = random_net(&small_spec(), 10);
    let before = t.params().to_vec();
    t.soft_update_from(&a, 0.25).unwrap();
    for ((&n, &o), &s) in t.params().iter().zip(&before).zip(a.params()) {
        assert!((n - (0.25 * s + 0.75 * o)).abs() < 1e-6);
    }
}
