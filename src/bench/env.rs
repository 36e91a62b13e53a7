//! `racer bench env`'s numbers: env steps per second with and without the 96×96 observation,
//! and the time of a reset; plus the renderer alone. One car, seeded random actions, one thread.

use std::convert::Infallible;

use glam::DVec2;

use super::{per_second, warm_up};
use crate::env::consts::{DT, STATE_H, STATE_W};
use crate::env::raster::{render_state, RenderCar};
use crate::env::track::Track;
use crate::env::{Action, Env, EnvConfig};
use crate::rng::Rng;

/// Bytes of one 96×96×3 observation.
const OBSERVATION_LEN: usize = STATE_W * STATE_H * 3;

/// A uniformly random action: steer in [−1, 1], gas in [0, 1], brake in [0, `max_brake`].
fn random_action(rng: &mut Rng, max_brake: f64) -> Action {
    Action {
        steer: rng.uniform(-1.0, 1.0),
        gas: rng.uniform(0.0, 1.0),
        brake: rng.uniform(0.0, max_brake),
    }
}

/// Sensor-only throughput, steps per second: random actions, the 7 sensors read after every
/// step, resets (new seeds) included, timed for `seconds` after the warm-up.
pub fn sensor_steps_per_s(seconds: f64, now: &dyn Fn() -> f64) -> f64 {
    let Ok(mut env) = Env::new(EnvConfig::default()) else {
        return 0.0;
    };
    let mut rng = Rng::new(1);
    let mut seed = 1;
    let mut round = || -> Result<u64, Infallible> {
        const STEPS: u64 = 10_000;
        for _ in 0..STEPS {
            let done = env
                .step(&[random_action(&mut rng, 0.3)])
                .map_or(true, |o| o.done);
            core::hint::black_box(env.sensors(0).to_array());
            if done {
                seed += 1;
                env.reset(seed);
            }
        }
        Ok(STEPS)
    };
    let Ok(()) = warm_up(now, 2, || round().map(drop));
    let Ok(rate) = per_second(seconds, now, round);
    rate
}

/// Env steps per second with the 96×96 observation rendered after every step (random actions,
/// resets included), timed for `seconds` after the warm-up.
pub fn pixel_steps_per_s(seconds: f64, now: &dyn Fn() -> f64) -> f64 {
    let Ok(mut env) = Env::new(EnvConfig::default()) else {
        return f64::NAN;
    };
    let mut rng = Rng::new(11);
    let mut frame = vec![0u8; OBSERVATION_LEN];
    let mut run = |steps: u64| -> Result<u64, Infallible> {
        for _ in 0..steps {
            if env.is_done() {
                env.reset(rng.next_u64() >> 1);
            }
            let _ = env.step(&[random_action(&mut rng, 0.2)]);
            let _ = env.observation(0, &mut frame);
        }
        Ok(steps)
    };
    let Ok(()) = warm_up(now, 5, || run(100).map(drop));
    let Ok(rate) = per_second(seconds, now, || run(200));
    rate
}

/// Milliseconds per `reset` (track generation with retries, car, reset step), averaged over
/// `seconds` after the warm-up.
pub fn reset_ms(seconds: f64, now: &dyn Fn() -> f64) -> f64 {
    let Ok(mut env) = Env::new(EnvConfig::default()) else {
        return f64::NAN;
    };
    // The warm-up takes other seeds than the timed loop's, so that one keeps generating new
    // tracks.
    let mut warm_up_seed = 1 << 40;
    let Ok(()) = warm_up(now, 0, || -> Result<(), Infallible> {
        env.reset(warm_up_seed);
        warm_up_seed += 1;
        Ok(())
    });
    let mut seed = 0;
    let Ok(resets_per_s) = per_second(seconds, now, || -> Result<u64, Infallible> {
        env.reset(seed);
        seed += 1;
        Ok(1)
    });
    1000.0 / resets_per_s
}

/// Full renders per second of a settled, driving view (one car on track 1, the camera
/// following it round the lap), timed for `seconds` after the warm-up.
pub fn renders_per_s(seconds: f64, now: &dyn Fn() -> f64) -> f64 {
    let track = Track::generate(1);
    let touched = vec![false; track.len()];
    let mut out = vec![0u8; OBSERVATION_LEN];
    let mut frames = 0u64;
    let mut round = || -> Result<u64, Infallible> {
        const FRAMES: u64 = 64;
        for _ in 0..FRAMES {
            let p = track.points[frames as usize % track.len()];
            let car = RenderCar {
                position: p.pos(),
                angle: p.beta,
                velocity: 30.0 * DVec2::new(-libm::sin(p.beta), libm::cos(p.beta)),
                angular_velocity: 0.5,
                steer_angle: 0.1,
                wheel_omega: [50.0; 4],
                wheel_phase: [frames as f64 * 0.3; 4],
                color: [204, 0, 0],
            };
            // A render of a finite car into a right-sized buffer cannot fail.
            let _ = render_state(
                &track,
                &touched,
                &[car],
                0,
                1.0 + frames as f64 * DT,
                &mut out,
            );
            frames += 1;
        }
        Ok(FRAMES)
    };
    let Ok(()) = warm_up(now, 0, || round().map(drop));
    let Ok(rate) = per_second(seconds, now, round);
    rate
}
