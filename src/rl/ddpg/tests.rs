use super::*;

fn fast_cfg() -> DdpgConfig {
    DdpgConfig {
        actor_lr: 1e-3,
        tau: 0.01,
        ..DdpgConfig::default()
    }
}

#[test]
fn paper_nets_have_642_and_11073_parameters() {
    let d = Ddpg::new(DdpgConfig::default(), 7, 2, 1).unwrap();
    assert_eq!(d.actor().net.param_count(), 642);
    assert_eq!(d.critic().net.param_count(), 11_073);
}

#[test]
fn learns_a_one_step_bandit() {
    let mut d = Ddpg::new(fast_cfg(), 3, 2, 7).unwrap();
    let mut rng = Rng::new(8);
    let mut b = Batch::new(64, 3, 2);
    let s = [0.2, -0.4, 0.1];
    let before = bandit::miss(bandit::act(|a| d.act_into(&s, a)));
    for _ in 0..1500 {
        bandit::fill(&mut b, &mut rng, 0);
        d.update(&b).unwrap();
    }
    let after = bandit::miss(bandit::act(|a| d.act_into(&s, a)));
    assert!(
        before > 0.5,
        "initial action already at the target: {before}"
    );
    assert!(
        after < 0.15,
        "actor did not move to the target: {before} → {after}"
    );
}

#[test]
fn same_seed_and_batches_give_bit_identical_training() {
    let run = || {
        let mut d = Ddpg::new(fast_cfg(), 7, 2, 11).unwrap();
        let mut rng = Rng::new(12);
        let mut b = Batch::new(64, 7, 2);
        for _ in 0..10 {
            bandit::fill(&mut b, &mut rng, 0);
            d.update(&b).unwrap();
        }
        d.weights()
    };
    assert_eq!(run(), run());
    let other = Ddpg::new(fast_cfg(), 7, 2, 13).unwrap();
    assert_ne!(
        other.weights().actor,
        Ddpg::new(fast_cfg(), 7, 2, 11).unwrap().weights().actor
    );
}

#[test]
fn save_load_round_trip_gives_bit_identical_actions() {
    let mut d = Ddpg::new(fast_cfg(), 7, 2, 3).unwrap();
    let mut rng = Rng::new(4);
    let mut b = Batch::new(64, 7, 2);
    for _ in 0..20 {
        bandit::fill(&mut b, &mut rng, 0);
        d.update(&b).unwrap();
    }
    let json = crate::json::to_string(&d.weights());
    let mut e = Ddpg::from_weights(&crate::config::json::read_strict(&json).unwrap()).unwrap();
    for k in 0..50 {
        let s: Vec<f32> = (0..7).map(|i| ((k * 7 + i) as f32 * 0.37).sin()).collect();
        let x = bandit::act(|a| d.act_into(&s, a));
        let y = bandit::act(|a| e.act_into(&s, a));
        assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits));
    }
    assert_eq!(e.weights(), d.weights());
}

#[test]
fn wrong_shapes_in_an_agent_file_are_named_errors() {
    let d = Ddpg::new(DdpgConfig::default(), 7, 2, 3).unwrap();
    let mut w = d.weights();
    w.critic.net.layers[2].weights.truncate(10);
    let err = Ddpg::from_weights(&w).unwrap_err();
    assert!(err.0.contains("critic layer 2"), "{err}");
    let mut w = d.weights();
    w.state_dim = 9;
    let err = Ddpg::from_weights(&w).unwrap_err();
    assert!(
        err.0.contains("actor layer 0") && err.0.contains("expected shape 9×64"),
        "{err}"
    );
}

#[test]
fn invalid_configs_are_rejected_with_the_field_name() {
    let cases: Vec<(DdpgConfig, &str)> = vec![
        (
            DdpgConfig {
                actor_lr: f32::NAN,
                ..DdpgConfig::default()
            },
            "actor_lr",
        ),
        (
            DdpgConfig {
                critic_lr: 0.0,
                ..DdpgConfig::default()
            },
            "critic_lr",
        ),
        (
            DdpgConfig {
                batch_size: 0,
                ..DdpgConfig::default()
            },
            "batch_size",
        ),
        (
            DdpgConfig {
                tau: 0.0,
                ..DdpgConfig::default()
            },
            "tau",
        ),
        (
            DdpgConfig {
                tau: 1.5,
                ..DdpgConfig::default()
            },
            "tau",
        ),
        (
            DdpgConfig {
                gamma: -0.1,
                ..DdpgConfig::default()
            },
            "gamma",
        ),
        (
            DdpgConfig {
                gamma: f32::NAN,
                ..DdpgConfig::default()
            },
            "gamma",
        ),
        (
            DdpgConfig {
                batch_size: MAX_BATCH + 1,
                ..DdpgConfig::default()
            },
            "batch_size must be from 1 to 4096",
        ),
        (
            DdpgConfig {
                critic_joint_hidden: vec![64, MAX_LAYER_WIDTH + 1],
                ..DdpgConfig::default()
            },
            "critic_joint_hidden: a layer of 2049 is wider than 2048",
        ),
        (
            DdpgConfig {
                actor_hidden: vec![8; MAX_LAYERS + 1],
                ..DdpgConfig::default()
            },
            "actor_hidden",
        ),
    ];
    for (cfg, field) in cases {
        let err = Ddpg::new(cfg, 7, 2, 0).unwrap_err();
        assert!(err.0.contains(field), "{err}");
    }
}

#[test]
fn non_finite_weights_make_update_an_error() {
    let mut d = Ddpg::new(DdpgConfig::default(), 3, 2, 1).unwrap();
    let mut b = Batch::new(8, 3, 2);
    bandit::fill(&mut b, &mut Rng::new(2), 0);
    b.r[0] = f32::INFINITY;
    let err = d.update(&b).unwrap_err();
    assert!(err.0.contains("NaN or infinite"), "{err}");
    let short = Batch {
        len: 9,
        ..Batch::new(8, 3, 2)
    };
    assert!(d.update(&short).is_err());
}
