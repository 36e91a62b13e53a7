//! Shapes and parameter counts of Tables I–II, gradient checks, agent-file round trips and bad input.

use super::arch::FINAL_LAYER_RANGE;
use super::*;

fn frames(batch: usize, rng: &mut Rng) -> Vec<u8> {
    (0..batch * FRAME_LEN)
        .map(|_| (rng.next_u64() >> 56) as u8)
        .collect()
}

fn random(n: usize, rng: &mut Rng) -> Vec<f32> {
    (0..n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect()
}

fn table(rows: &[(&str, &[usize], usize)]) -> Vec<LayerInfo> {
    rows.iter()
        .map(|&(name, shape, count)| LayerInfo {
            name: name.to_string(),
            output_shape: shape.to_vec(),
            param_count: count,
        })
        .collect()
}

#[test]
fn actor_matches_table_1() {
    let actor = CnnActor::new(&mut Rng::new(1));
    assert_eq!(actor.param_count(), 23_410);
    let want = table(&[
        ("conv1", &[20, 23, 16], 1200),
        ("conv2", &[6, 7, 32], 4608),
        ("conv3", &[2, 2, 32], 9216),
        ("dense1", &[64], 8256),
        ("dense2", &[2], 130),
    ]);
    assert_eq!(actor.layers(), want);
}

#[test]
fn critic_matches_table_2() {
    let critic = CnnCritic::new(&mut Rng::new(1));
    assert_eq!(critic.param_count(), 103_873);
    let want = table(&[
        ("conv1", &[20, 23, 32], 4800),
        ("conv2", &[6, 7, 64], 18432),
        ("conv3", &[2, 2, 64], 36864),
        ("dense1", &[128], 33408),
        ("dense2", &[64], 8256),
        ("dense3", &[32], 2080),
        ("dense4", &[1], 33),
    ]);
    assert_eq!(critic.layers(), want);
}

#[test]
fn outputs_have_the_batch_shape_and_init_is_small_and_seeded() {
    let mut rng = Rng::new(2);
    let mut actor = CnnActor::new(&mut rng);
    let mut critic = CnnCritic::new(&mut rng);
    let (prev, cur) = (frames(3, &mut rng), frames(3, &mut rng));
    let a = actor.forward(&cur).unwrap().to_vec();
    assert_eq!(a.len(), 3 * ACTION_DIM);
    assert!(a.iter().all(|v| v.abs() < 0.1), "{a:?}");
    let q = critic.forward(&prev, &cur, &random(12, &mut rng)).unwrap();
    assert_eq!(q.len(), 3);
    let again = CnnActor::new(&mut Rng::new(2));
    assert_eq!(again.params(), actor.params());
    let last = &actor.params()[23_410 - 130..];
    assert!(last.iter().all(|v| v.abs() <= FINAL_LAYER_RANGE));
    let first = &actor.params()[..1200];
    let lim = 1.0 / 75f32.sqrt();
    assert!(first.iter().all(|v| v.abs() <= lim) && first.iter().any(|v| v.abs() > lim / 2.0));
}

#[test]
fn wrong_lengths_are_errors() {
    let mut rng = Rng::new(3);
    let mut actor = CnnActor::new(&mut rng);
    let mut critic = CnnCritic::new(&mut rng);
    let f = frames(2, &mut rng);
    assert!(actor.forward(&f[1..]).is_err());
    actor.forward(&f).unwrap();
    assert!(actor.backward(&[0.0; 3], 0.0).is_err());
    let err = critic.forward(&f, &f[..FRAME_LEN], &[0.0; 8]).unwrap_err();
    assert!(err.0.contains("CnnCritic frames"), "{err}");
    assert!(critic.forward(&f, &f, &[0.0; 7]).is_err());
    critic.forward(&f, &f, &[0.0; 8]).unwrap();
    assert!(critic.backward(&[0.0; 3]).is_err());
    assert!(critic.action_grad(&[0.0; 2]).is_ok());
}

/// Compares central differences of `loss` with `grads` at the indices `idx` of a tensor
/// set through `set`. A step that carries a ReLU pre-activation across zero biases the
/// difference quotient, and a conv weight moves many of them, so each index passes if either
/// of two step sizes agrees (a wrong gradient fails at both). Errors are judged relative to
/// the largest gradient in `scale`, the tensor's layer, so tiny gradients are not judged on
/// rounding noise.
fn check_grads(
    set: &mut dyn FnMut(usize, f32),
    loss: &mut dyn FnMut() -> f64,
    idx: &[usize],
    base: &[f32],
    grads: &[f32],
    scale: &[f32],
) {
    let floor = 1e-2 * scale.iter().fold(0f64, |m, &g| m.max(f64::from(g.abs())));
    for &i in idx {
        let ana = f64::from(grads[i]);
        let mut nums = Vec::new();
        for eps in [1e-3f32, 2e-4] {
            set(i, base[i] + eps);
            let lp = loss();
            set(i, base[i] - eps);
            let lm = loss();
            set(i, base[i]);
            nums.push((lp - lm) / (2.0 * f64::from(eps)));
        }
        let ok = |num: f64| (num - ana).abs() <= 3e-2 * num.abs().max(ana.abs()) + floor;
        assert!(
            nums.iter().any(|&n| ok(n)),
            "index {i}: numeric {nums:?} analytic {ana}"
        );
    }
}

/// Checks `per_layer` randomly drawn parameters of every layer.
fn check_params(
    layers: &[LayerInfo],
    per_layer: usize,
    rng: &mut Rng,
    set: &mut dyn FnMut(usize, f32),
    loss: &mut dyn FnMut() -> f64,
    base: &[f32],
    grads: &[f32],
) {
    let mut start = 0;
    for l in layers {
        let idx: Vec<usize> = (0..per_layer)
            .map(|_| start + rng.below(l.param_count))
            .collect();
        let scale = &grads[start..start + l.param_count];
        check_grads(set, loss, &idx, base, grads, scale);
        start += l.param_count;
    }
}

/// Scales the final layer up so that gradients reaching the convolutions are not tiny
/// relative to f32 rounding; the check is about the algebra, not the initial scale.
fn enlarge_final_layer(params: &mut [f32], final_len: usize) {
    let n = params.len();
    params[n - final_len..].iter_mut().for_each(|v| *v *= 100.0);
}

/// The loss is `Σ action·r + pre_l2·Σ pre²`, so the pre-tanh penalty is checked too.
#[test]
fn actor_gradients_match_finite_differences() {
    let mut rng = Rng::new(4);
    let actor = std::cell::RefCell::new(CnnActor::new(&mut rng));
    enlarge_final_layer(actor.borrow_mut().params_mut(), 130);
    let f = frames(2, &mut rng);
    let r = random(4, &mut rng);
    let pre_l2 = 0.3f32;
    let out = actor.borrow_mut().forward(&f).unwrap().to_vec();
    assert_eq!(out.len(), 4);
    let pre = actor.borrow().pre_activations().to_vec();
    let tanh: Vec<f32> = pre.iter().map(|&p| p.tanh()).collect();
    assert!(out.iter().zip(&tanh).all(|(a, b)| (a - b).abs() < 1e-6));
    actor.borrow_mut().zero_grad();
    actor.borrow_mut().backward(&r, pre_l2).unwrap();
    let (base, grads) = {
        let a = actor.borrow();
        (a.params().to_vec(), a.grads().to_vec())
    };
    let layers = actor.borrow().layers();
    let mut set = |i: usize, v: f32| actor.borrow_mut().params_mut()[i] = v;
    let mut loss = || -> f64 {
        let mut a = actor.borrow_mut();
        let y = a.forward(&f).unwrap();
        let q: f64 = y
            .iter()
            .zip(&r)
            .map(|(&y, &r)| f64::from(y) * f64::from(r))
            .sum();
        let sq: f64 = a
            .pre_activations()
            .iter()
            .map(|&p| f64::from(p).powi(2))
            .sum();
        q + f64::from(pre_l2) * sq
    };
    check_params(&layers, 6, &mut rng, &mut set, &mut loss, &base, &grads);
}

#[test]
fn the_pre_tanh_penalty_pulls_a_saturated_output_back() {
    let mut rng = Rng::new(12);
    let mut actor = CnnActor::new(&mut rng);
    let n = actor.param_count();
    // A final bias of +12 saturates both outputs: tanh' is ~1e-10 there.
    actor.params_mut()[n - 2..].fill(12.0);
    let f = frames(1, &mut rng);
    assert!(actor.forward(&f).unwrap().iter().all(|&a| a == 1.0));
    let bias_grads = |actor: &mut CnnActor, pre_l2: f32| {
        actor.zero_grad();
        // dL/da < 0: the critic wants still larger actions.
        actor.backward(&[-1.0, -1.0], pre_l2).unwrap();
        actor.grads()[n - 2..].to_vec()
    };
    let without = bias_grads(&mut actor, 0.0);
    assert!(without.iter().all(|g| g.abs() < 1e-6), "{without:?}");
    let with = bias_grads(&mut actor, 0.01);
    // d/dpre of 0.01·pre² at pre ≈ 12: about +0.24, a descent step lowers the bias.
    assert!(with.iter().all(|&g| g > 0.1), "{with:?}");
}

#[test]
fn critic_gradients_match_finite_differences() {
    let mut rng = Rng::new(5);
    let critic = std::cell::RefCell::new(CnnCritic::new(&mut rng));
    enlarge_final_layer(critic.borrow_mut().params_mut(), 33);
    let (prev, cur) = (frames(2, &mut rng), frames(2, &mut rng));
    let actions = std::cell::RefCell::new(random(8, &mut rng));
    let r = random(2, &mut rng);
    let act = actions.borrow().clone();
    critic.borrow_mut().forward(&prev, &cur, &act).unwrap();
    let head_only = critic.borrow_mut().action_grad(&r).unwrap().to_vec();
    assert!(critic.borrow().grads().iter().all(|&g| g == 0.0));
    critic.borrow_mut().zero_grad();
    let da = critic.borrow_mut().backward(&r).unwrap().to_vec();
    assert_eq!(da, head_only);
    let (base, grads) = {
        let c = critic.borrow();
        (c.params().to_vec(), c.grads().to_vec())
    };
    let layers = critic.borrow().layers();
    let mut loss = || -> f64 {
        let mut c = critic.borrow_mut();
        let q = c.forward(&prev, &cur, &actions.borrow()).unwrap();
        q.iter()
            .zip(&r)
            .map(|(&q, &r)| f64::from(q) * f64::from(r))
            .sum()
    };
    let mut set = |i: usize, v: f32| critic.borrow_mut().params_mut()[i] = v;
    check_params(&layers, 5, &mut rng, &mut set, &mut loss, &base, &grads);
    let mut set_action = |i: usize, v: f32| actions.borrow_mut()[i] = v;
    let all: Vec<usize> = (0..act.len()).collect();
    check_grads(&mut set_action, &mut loss, &all, &act, &da, &da);
}

#[test]
fn soft_update_interpolates() {
    let mut a = CnnActor::new(&mut Rng::new(6));
    let b = CnnActor::new(&mut Rng::new(7));
    let a0 = a.params().to_vec();
    a.soft_update_from(&b, 0.25);
    for ((&x, &x0), &y) in a.params().iter().zip(&a0).zip(b.params()) {
        assert!((x - (0.25 * y + 0.75 * x0)).abs() <= 1e-7);
    }
    a.soft_update_from(&b, 1.0);
    assert_eq!(a.params(), b.params());
}

#[test]
fn weights_round_trip_through_json() {
    let mut rng = Rng::new(8);
    let mut critic = CnnCritic::new(&mut rng);
    let json = crate::json::to_string(&critic);
    let mut back: CnnCritic = crate::config::json::read_strict(&json).unwrap();
    assert_eq!(back.params(), critic.params());
    let (p, c) = (frames(1, &mut rng), frames(1, &mut rng));
    let q1 = critic
        .forward(&p, &c, &[0.1, 0.2, 0.3, 0.4])
        .unwrap()
        .to_vec();
    assert_eq!(back.forward(&p, &c, &[0.1, 0.2, 0.3, 0.4]).unwrap(), q1);
    let actor = CnnActor::new(&mut rng);
    let json = crate::json::to_string(&actor);
    let back: CnnActor = crate::config::json::read_strict(&json).unwrap();
    assert_eq!(back.params(), actor.params());
}

#[test]
fn wrong_weights_are_refused_with_the_layer_named() {
    let actor = CnnActor::new(&mut Rng::new(9));
    let good = crate::json::to_value(&actor);
    let mut bad = good.clone();
    bad["layers"][1]["kernel_shape"] = serde_json::json!([3, 3, 16, 31]);
    let err = crate::config::json::read_value::<CnnActor>(&bad)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("layer conv2") && err.contains("kernel shape"),
        "{err}"
    );
    let mut bad = good.clone();
    bad["layers"][3]["bias"] = serde_json::json!([0.0]);
    let err = crate::config::json::read_value::<CnnActor>(&bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("layer dense1 bias"), "{err}");
    let mut bad = good.clone();
    bad["layers"][4]["kernel"] = serde_json::json!([1.0, 2.0]);
    let err = crate::config::json::read_value::<CnnActor>(&bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("layer dense2 kernel"), "{err}");
    let err = crate::config::json::read_value::<CnnCritic>(&good)
        .unwrap_err()
        .to_string();
    assert!(err.contains("expected CnnCritic"), "{err}");
}
