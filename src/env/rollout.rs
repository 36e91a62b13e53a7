//! The determinism rollout: a scripted single-car drive whose hash pins the physics, the track
//! and the rewards, natively and in wasm alike.

use super::{Action, Env, EnvConfig};

/// The golden value of [`rollout_hash`]`(7, 5000)`, asserted natively and in wasm: any change
/// to the physics, the track or the rewards changes it.
pub const ROLLOUT_HASH_GOLDEN: u64 = 0x2015_d03e_dcc0_ff64;

/// The scripted action of the determinism rollout at step `k`: sinusoidal steering and phases
/// of gas, coasting and braking, all from the step index (no RNG).
pub fn scripted_action(k: u64) -> Action {
    let phase = (k / 50) % 4;
    Action {
        steer: 0.3 * libm::sin(k as f64 * 0.017) + 0.15 * libm::sin(k as f64 * 0.093),
        gas: [0.3, 0.6, 0.1, 0.0][phase as usize],
        brake: if phase == 3 {
            0.3 + 0.1 * (k % 7) as f64
        } else {
            0.0
        },
    }
}

/// FNV-1a over the bit patterns of the hull position, angle, speed and step reward of each step
/// of a scripted single-car rollout of `steps` steps starting on `seed` (a new episode on seed+1,
/// seed+2, … whenever one ends). Bit-identical across targets, so it pins determinism.
pub fn rollout_hash(seed: u64, steps: u64) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut hash = OFFSET;
    let mut mix = |v: f64| {
        for byte in v.to_bits().to_le_bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(PRIME);
        }
    };
    let mut episode_seed = seed;
    let mut env = match Env::new(EnvConfig::default()) {
        Ok(env) => env,
        Err(_) => return 0,
    };
    env.reset(episode_seed);
    for k in 0..steps {
        let outcome = match env.step(&[scripted_action(k)]) {
            Ok(o) => o,
            Err(_) => return 0,
        };
        let car = env.car(0);
        mix(car.position().x);
        mix(car.position().y);
        mix(car.angle());
        mix(car.speed());
        mix(outcome.rewards[0]);
        if outcome.done {
            episode_seed = episode_seed.wrapping_add(1);
            env.reset(episode_seed);
        }
    }
    hash
}
