//! Training on pixels: the paper's CNN baseline (§III-A, Tables I–II). The episode loop is the
//! one [`crate::train::Trainer`] runs for every method, with frames for states (`PixelSenses`):
//! the same tracks, noise, stage rewards, speed caps, action repeat, stalls, grass termination,
//! crash replay, reward scale, warm-up and time-limit handling, so the CNN row of Table V differs
//! from the sensor rows only in what the nets see.
//!
//! What pixels change:
//! - After every decision the car's 96×96×3 observation is rendered and cropped to the 84×96×3
//!   scene ([`PixelObserver`], as when the agent drives); frames go into a [`PixelReplay`],
//!   once each.
//! - A CNN update costs about a hundred sensor-net updates, so the learner updates once every
//!   [`PixelConfig::update_every`] env steps (each time `updates_per_step` updates) instead of
//!   after every step.
//! - The replay holds [`PixelConfig::replay_capacity`] transitions (DDPG's `buffer_capacity`
//!   of 10⁶ would be 24 GB of frames).
//!
//! [`PixelConfig::update_every`]: crate::config::preset::PixelConfig::update_every
//! [`PixelConfig::replay_capacity`]: crate::config::preset::PixelConfig::replay_capacity

use super::bootstrap::RecentCopies;
use super::senses::{Pace, Senses};
use crate::agent::frame::PixelObserver;
use crate::agent::policy::{Observation, Policy};
use crate::config::error::TrainError;
use crate::config::preset::{Backbone, Method, TrainConfig};
use crate::env::Env;
use crate::rl::cnn_ddpg::CnnDdpg;
use crate::rl::noise::OrnsteinUhlenbeck;
use crate::rl::pixel_replay::{FrameId, PixelBatch, PixelReplay, PixelTransition};
use crate::rng::Rng;

/// Where the episode in progress stands in the replay: the frames and action the next
/// transition starts from.
#[derive(Clone, Copy, Debug)]
struct Cursor {
    prev_frame: FrameId,
    frame: FrameId,
    prev_action: [f32; 2],
}

/// The CNN baseline's side of the episode loop: car 0's rendered frame, in a replay of frames.
pub(super) struct PixelSenses {
    observer: PixelObserver,
    replay: PixelReplay,
    batch: PixelBatch,
    /// Where the episode stands in the replay (`None` until [`Senses::begin`]).
    cursor: Option<Cursor>,
    /// The action of the decision in force, as executed.
    action: [f32; 2],
    update_every: u32,
}

impl PixelSenses {
    /// The replay and buffers for `cfg` (method `cnn`, DDPG backbone), and `cfg`'s pixel
    /// settings applied to `cnn`.
    pub(super) fn new(cfg: &TrainConfig, cnn: &mut CnnDdpg) -> Result<PixelSenses, TrainError> {
        cfg.pixels.validate()?;
        cnn.set_pre_tanh_l2(cfg.pixels.pre_tanh_l2)
            .map_err(|e| TrainError::Config(format!("pixels: {e}")))?;
        if cfg.method != Method::Cnn || cfg.policy.backbone != Backbone::Ddpg {
            return Err(TrainError::Config(format!(
                "pixel training runs the cnn method on the ddpg backbone, not method {} on {:?}",
                cfg.method.name(),
                cfg.policy.backbone
            )));
        }
        Ok(PixelSenses {
            observer: PixelObserver::default(),
            replay: PixelReplay::new(cfg.pixels.replay_capacity)?,
            batch: PixelBatch::new(cfg.policy.net.batch_size),
            cursor: None,
            action: [0.0; 2],
            update_every: cfg.pixels.update_every,
        })
    }
}

impl Senses for PixelSenses {
    fn begin(&mut self, env: &Env) -> Result<(), TrainError> {
        let frame = self.replay.push_frame(self.observer.observe(env, 0)?)?;
        // The first transition's previous frame and action: the reset frame again, no action.
        self.cursor = Some(Cursor {
            prev_frame: frame,
            frame,
            prev_action: [0.0; 2],
        });
        Ok(())
    }

    fn act(
        &mut self,
        policy: &mut Policy,
        noise: &mut [OrnsteinUhlenbeck],
        rng: &mut Rng,
    ) -> Result<[f32; 2], TrainError> {
        let seen = Observation::Frame(self.observer.frame());
        policy.act_explore(seen, noise, rng, &mut self.action)
    }

    fn store(&mut self, env: &Env, reward: f32, terminal: bool) -> Result<(), TrainError> {
        let next_frame = self.replay.push_frame(self.observer.observe(env, 0)?)?;
        let c = self.cursor.ok_or_else(|| {
            TrainError::Config("a pixel transition was stored before its episode began".into())
        })?;
        self.replay.push(&PixelTransition {
            prev_frame: c.prev_frame,
            frame: c.frame,
            next_frame,
            prev_action: c.prev_action,
            action: self.action,
            reward,
            done: terminal,
        })?;
        self.cursor = Some(Cursor {
            prev_frame: c.frame,
            frame: next_frame,
            prev_action: self.action,
        });
        Ok(())
    }

    fn replay(&mut self) -> &mut dyn RecentCopies {
        &mut self.replay
    }

    fn can_sample(&self) -> bool {
        self.replay.len() >= self.batch.len
    }

    fn sample(&mut self, rng: &mut Rng) -> Result<(), TrainError> {
        Ok(self.replay.sample(&mut self.batch, rng)?)
    }

    fn update(&self, policy: &mut Policy) -> Result<(), TrainError> {
        policy.update_on_frames(&self.batch).map(drop)
    }

    fn pace(&self) -> Pace {
        Pace {
            steps_per_update: self.update_every,
            // A step with an update takes tens of milliseconds.
            steps_per_clock_read: 4,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::bootstrap::CrashReplay;
    use crate::config::features::{to_env_action, FeatureSet, Normalisation};
    use crate::config::preset::PixelConfig;
    use crate::env::EnvConfig;
    use crate::train::bootstrap::replay_crash;
    use crate::train::Trainer;

    /// A run small enough for a unit test: two short episodes, tiny replay and batch.
    fn small_cfg() -> TrainConfig {
        let mut cfg = TrainConfig::preset(Method::Cnn);
        cfg.episodes = 2;
        cfg.max_steps = 40;
        cfg.warmup_steps = 16;
        cfg.policy.net.batch_size = 4;
        cfg.pixels = PixelConfig {
            replay_capacity: 200,
            update_every: 4,
            ..PixelConfig::default()
        };
        cfg
    }

    fn cnn(t: &Trainer) -> CnnDdpg {
        match t.policy() {
            Policy::Cnn(cnn) => (**cnn).clone(),
            _ => panic!("the cnn method trains the CNN learner"),
        }
    }

    #[test]
    fn runs_episodes_with_one_update_every_few_steps_and_is_deterministic() {
        let cfg = small_cfg();
        let mut t = Trainer::new(cfg.clone()).unwrap();
        assert!(t.is_pixels());
        let logs = t.run(1000).unwrap();
        assert!(t.finished());
        assert_eq!(logs.len(), 2);
        assert_eq!(t.history(), &logs[..]);
        let steps: u64 = logs.iter().map(|l| l.length as u64).sum();
        assert_eq!(t.total_steps(), steps);
        // Steps 16, 20, … up to the last step (both episodes are longer than the warm-up).
        assert_eq!(t.updates(), (steps - 16) / 4 + 1);
        assert!(logs.iter().all(|l| l.length <= 40 && l.stage == 1));

        let mut again = Trainer::new(cfg).unwrap();
        again.run(1000).unwrap();
        assert_eq!(again.history(), t.history());
        assert_eq!(cnn(&again).weights(), cnn(&t).weights());
    }

    #[test]
    fn frames_are_stored_once_per_transition_and_a_crash_replays_its_episode() {
        let cfg = small_cfg();
        let mut cnn = CnnDdpg::new(cfg.policy.net.clone(), 0).unwrap();
        let mut senses = PixelSenses::new(&cfg, &mut cnn).unwrap();
        assert!(senses
            .store(&Env::new(EnvConfig::default()).unwrap(), 0.0, false)
            .is_err());
        let mut env = Env::new(EnvConfig::default()).unwrap();
        env.reset(3);
        senses.begin(&env).unwrap();
        let frame = senses.observer.frame();
        assert_eq!(frame.len(), crate::nn::cnn::FRAME_LEN);
        assert!(frame.iter().any(|&v| v != frame[0]), "a blank frame");
        let action = crate::env::Action {
            steer: 0.0,
            gas: 0.5,
            brake: 0.0,
        };
        for _ in 0..40 {
            env.step(&[action]).unwrap();
            senses.store(&env, 0.0, false).unwrap();
        }
        assert_eq!(senses.replay.len(), 40);
        // As if the episode had crashed: its 40 transitions (not 50) twice more.
        let crash = CrashReplay {
            crash_replay_ticks: 50,
            crash_replay_copies: 2,
        };
        assert_eq!(replay_crash(&crash, senses.replay(), 40), 80);
        assert_eq!(senses.replay.len(), 120);
    }

    #[test]
    fn bad_settings_are_config_errors() {
        let cfg = small_cfg();
        let sensor = TrainConfig {
            method: Method::Sensor,
            ..cfg.clone()
        };
        let learner = Policy::Cnn(Box::new(CnnDdpg::new(cfg.policy.net.clone(), 0).unwrap()));
        let err = Trainer::with_policy(sensor, learner).err().unwrap();
        assert!(err.to_string().contains("cnn method"), "{err}");
        let mut td3 = cfg.clone();
        td3.policy.backbone = Backbone::Td3;
        assert!(Trainer::new(td3).is_err());
        let mut never = cfg.clone();
        never.pixels.update_every = 0;
        let err = Trainer::new(never).err().unwrap();
        assert!(err.to_string().contains("update_every"), "{err}");
        let mut negative = cfg;
        negative.pixels.pre_tanh_l2 = -0.5;
        let err = Trainer::new(negative).err().unwrap();
        assert!(err.to_string().contains("pre_tanh_l2"), "{err}");
    }

    #[test]
    fn the_driver_acts_like_the_learner_on_the_rendered_frame() {
        let t = Trainer::new(small_cfg()).unwrap();
        let mut env = Env::new(EnvConfig::default()).unwrap();
        env.reset(3);
        let mut learner = cnn(&t);
        let mut driver = crate::agent::Driver::new(
            t.policy().clone(),
            FeatureSet::Paper,
            Normalisation::for_features(FeatureSet::Paper),
            Some(60.0),
            crate::env::reward::F1Weights::default(),
        );
        let (action, out) = driver.act(&env, 0).unwrap();
        let mut observer = PixelObserver::default();
        assert_eq!(
            out,
            learner.act(observer.observe(&env, 0).unwrap()).unwrap()
        );
        assert_eq!(action, to_env_action(out, env.sensors(0).speed, Some(60.0)));
        assert!(driver.act(&env, 1).is_err(), "no second car");
    }
}
