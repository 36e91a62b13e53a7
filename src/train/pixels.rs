//! Training and driving on pixels: the paper's CNN baseline (§III-A, Tables I–II). The
//! episode loop is the vector trainer's ([`crate::train::Trainer`]) with frames for states:
//! the same tracks, noise, stage rewards, speed caps, grass termination, crash replay, reward
//! scale, warm-up and time-limit handling, so the CNN row of Table V differs from the sensor
//! rows only in what the nets see.
//!
//! What pixels change:
//! - After every step the car's 96×96×3 observation is rendered and cropped to the 84×96×3
//!   scene ([`crate::env::raster::crop_scene`]); frames go into a [`PixelReplay`], once each.
//! - A CNN update costs about a hundred sensor-net updates, so the learner updates once every
//!   [`PixelConfig::update_every`] env steps (each time `updates_per_step` updates) instead of
//!   after every step.
//! - The replay holds [`PixelConfig::replay_capacity`] transitions (DDPG's `buffer_capacity`
//!   of 10⁶ would be 24 GB of frames).

use serde::{Deserialize, Serialize};

use super::stages::StageConfig;
use super::trainer::{run_seconds, run_steps, train_track_seed, EpisodeLog, EpisodeSums};
use super::trainer::{Ticking, TrainConfig};
use super::{features::to_env_action, Method, TrainError};
use crate::env::consts::{STATE_H, STATE_W};
use crate::env::raster::crop_scene;
use crate::env::{Env, EnvConfig, EnvError, Termination};
use crate::nn::cnn::FRAME_LEN;
use crate::rl::cnn_ddpg::{CnnDdpg, CnnDdpgWeights};
use crate::rl::noise::OrnsteinUhlenbeck;
use crate::rl::pixel_replay::{
    FrameId, PixelBatch, PixelReplay, PixelTransition, DEFAULT_PIXEL_REPLAY_CAPACITY,
};
use crate::rl::Backbone;
use crate::rng::Rng;

/// The settings only pixel training has. One-line doc per field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PixelConfig {
    /// Transitions the pixel replay holds (memory ≈ 25.7 KB each: 10,000 ≈ 257 MB).
    pub replay_capacity: usize,
    /// Env steps per round of updates (a CNN update is ~100× a sensor-net update; 4 keeps
    /// training at a pace a browser tab can follow).
    pub update_every: u32,
    /// λ of the actor's pre-tanh penalty λ·mean ‖pre‖² (0 = plain DDPG; see
    /// [`CnnDdpg::set_pre_tanh_l2`]). Without it the CNN actor drives steer and gas to +1
    /// within ~100 updates and never recovers; 1.0 keeps both in tanh's working range.
    pub pre_tanh_l2: f32,
}

impl Default for PixelConfig {
    fn default() -> Self {
        PixelConfig {
            replay_capacity: DEFAULT_PIXEL_REPLAY_CAPACITY,
            update_every: 4,
            pre_tanh_l2: 1.0,
        }
    }
}

impl PixelConfig {
    /// Rejects a zero capacity or update interval.
    pub fn validate(&self) -> Result<(), TrainError> {
        if self.replay_capacity == 0 || self.update_every == 0 {
            return Err(TrainError::Config(format!(
                "pixels: replay_capacity and update_every must be at least 1, got {} and {}",
                self.replay_capacity, self.update_every
            )));
        }
        Ok(())
    }
}

/// Renders a car's view and crops it to what the CNN sees, into buffers allocated once.
#[derive(Clone, Debug)]
pub struct PixelObserver {
    /// The full 96×96×3 observation.
    observation: Vec<u8>,
    /// Its 84×96×3 scene.
    frame: Vec<u8>,
}

impl Default for PixelObserver {
    fn default() -> Self {
        PixelObserver {
            observation: vec![0; STATE_H * STATE_W * 3],
            frame: vec![0; FRAME_LEN],
        }
    }
}

impl PixelObserver {
    /// Renders car `car` of `env` and returns its 84×96×3 frame.
    pub fn observe(&mut self, env: &Env, car: usize) -> Result<&[u8], TrainError> {
        env.observation(car, &mut self.observation)?;
        crop_scene(&self.observation, &mut self.frame).map_err(EnvError::Render)?;
        Ok(&self.frame)
    }

    /// The frame of the last [`PixelObserver::observe`].
    pub fn frame(&self) -> &[u8] {
        &self.frame
    }
}

/// Where the episode in progress stands in the replay: the frames and action the next
/// transition starts from.
#[derive(Clone, Copy, Debug)]
struct Cursor {
    prev_frame: FrameId,
    frame: FrameId,
    prev_action: [f32; 2],
}

/// A CNN training run in progress, with the outward API of [`crate::train::Trainer`].
pub struct PixelTrainer {
    cfg: TrainConfig,
    env: Env,
    learner: CnnDdpg,
    replay: PixelReplay,
    batch: PixelBatch,
    noise: OrnsteinUhlenbeck,
    rng: Rng,
    observer: PixelObserver,
    /// `None` between episodes.
    cursor: Option<Cursor>,
    episode: u32,
    total_steps: u64,
    updates: u64,
    sums: EpisodeSums,
    history: Vec<EpisodeLog>,
    /// The last finished episode's index and path.
    last_path: Option<(u32, Vec<[f32; 3]>)>,
}

impl Ticking for PixelTrainer {
    fn is_finished(&self) -> bool {
        self.finished()
    }

    fn step_once(&mut self) -> Result<Option<EpisodeLog>, TrainError> {
        self.tick()
    }
}

impl PixelTrainer {
    /// A fresh run of `cfg` (method `cnn`, DDPG backbone): nets initialised from `cfg.seed`,
    /// an empty replay of `cfg.pixels.replay_capacity` transitions.
    pub fn new(cfg: TrainConfig) -> Result<PixelTrainer, TrainError> {
        cfg.validate()?;
        let learner = CnnDdpg::new(cfg.policy.net.clone(), cfg.seed)?;
        PixelTrainer::with_learner(cfg, learner)
    }

    /// A run that continues from an existing learner (e.g. a loaded agent).
    pub fn with_learner(
        cfg: TrainConfig,
        mut learner: CnnDdpg,
    ) -> Result<PixelTrainer, TrainError> {
        cfg.validate()?;
        cfg.pixels.validate()?;
        learner
            .set_pre_tanh_l2(cfg.pixels.pre_tanh_l2)
            .map_err(|e| TrainError::Config(format!("pixels: {e}")))?;
        if cfg.method != Method::Cnn || cfg.policy.backbone != Backbone::Ddpg {
            return Err(TrainError::Config(format!(
                "pixel training runs the cnn method on the ddpg backbone, not method {} on {:?}",
                cfg.method.name(),
                cfg.policy.backbone
            )));
        }
        let env = Env::new(EnvConfig {
            num_cars: 1,
            grass_terminates: cfg.grass_terminates,
            max_steps: cfg.max_steps,
            ..EnvConfig::default()
        })?;
        Ok(PixelTrainer {
            replay: PixelReplay::new(cfg.pixels.replay_capacity)?,
            batch: PixelBatch::new(cfg.policy.net.batch_size),
            noise: OrnsteinUhlenbeck::new(cfg.noise.clone(), 2),
            rng: Rng::derive(cfg.seed, 0x7EA1),
            observer: PixelObserver::default(),
            cursor: None,
            env,
            learner,
            episode: 0,
            total_steps: 0,
            updates: 0,
            sums: EpisodeSums::default(),
            history: Vec::new(),
            last_path: None,
            cfg,
        })
    }

    /// The configuration (including run-time edits).
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }

    /// The environment as it is now, for drawing.
    pub fn env(&self) -> &Env {
        &self.env
    }

    /// The 84×96×3 frame the actor sees now (for showing "what the CNN sees").
    pub fn frame(&self) -> &[u8] {
        self.observer.frame()
    }

    /// Episodes finished so far.
    pub fn episodes_done(&self) -> u32 {
        self.episode
    }

    /// Env steps taken so far.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// Gradient updates made so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// True once every configured episode has run.
    pub fn finished(&self) -> bool {
        self.episode >= self.cfg.episodes
    }

    /// Raises the episode budget by `more` (training a finished run further).
    pub fn add_episodes(&mut self, more: u32) -> Result<(), TrainError> {
        self.cfg.episodes = super::training::more_episodes(self.cfg.episodes, more)?;
        Ok(())
    }

    /// Every finished episode's log.
    pub fn history(&self) -> &[EpisodeLog] {
        &self.history
    }

    /// The last finished episode's index and car 0's pose (x, y, angle) after each of its ticks.
    pub fn last_path(&self) -> Option<(u32, &[[f32; 3]])> {
        self.last_path.as_ref().map(|(e, p)| (*e, p.as_slice()))
    }

    /// The learner.
    pub fn learner(&self) -> &CnnDdpg {
        &self.learner
    }

    /// The learner's weights, for an agent file.
    pub fn agent_weights(&self) -> CnnDdpgWeights {
        self.learner.weights()
    }

    /// Replaces the shaped rewards, stage switch and caps; takes effect on the next tick.
    pub fn set_stages(&mut self, stages: StageConfig) -> Result<(), TrainError> {
        self.cfg.replace_stages(stages)
    }

    /// Runs up to `max_steps` env steps (stopping early when training is finished) and returns
    /// the episodes that ended meanwhile.
    pub fn run(&mut self, max_steps: u32) -> Result<Vec<EpisodeLog>, TrainError> {
        run_steps(self, max_steps)
    }

    /// Runs until `seconds` have passed on the caller's clock (`now` in seconds; passed in so
    /// that wasm, which has no std::time, can use `performance.now()`). Checks the clock every
    /// 4 steps: a step with an update takes tens of milliseconds.
    pub fn run_for(
        &mut self,
        seconds: f64,
        now: &dyn Fn() -> f64,
    ) -> Result<Vec<EpisodeLog>, TrainError> {
        run_seconds(self, seconds, now, 4)
    }

    fn begin_episode(&mut self) -> Result<Cursor, TrainError> {
        self.env
            .reset(train_track_seed(self.cfg.track_seed, self.episode));
        self.noise.reset();
        self.sums = EpisodeSums::start(&self.env);
        let frame = self
            .replay
            .push_frame(self.observer.observe(&self.env, 0)?)?;
        // The first transition's previous frame and action: the reset frame again, no action.
        Ok(Cursor {
            prev_frame: frame,
            frame,
            prev_action: [0.0; 2],
        })
    }

    /// One env step, its transition, and the updates that follow it.
    fn tick(&mut self) -> Result<Option<EpisodeLog>, TrainError> {
        let cursor = match self.cursor {
            Some(c) => c,
            None => self.begin_episode()?,
        };
        let stage = self.cfg.stages.stage(self.episode);
        let mut action = self.learner.act(self.observer.frame())?;
        let mut noise = [0.0f32; 2];
        self.noise.sample(&mut self.rng, &mut noise);
        for (a, n) in action.iter_mut().zip(noise) {
            *a = (*a + n).clamp(-1.0, 1.0);
        }
        let speed = self.env.sensors(0).speed;
        let outcome = self
            .env
            .step(&[to_env_action(action, speed, stage.speed_cap)])?;
        let stage_reward = self.sums.record(
            &self.env,
            &self.cfg.stages,
            stage.reward,
            outcome.rewards[0],
        );
        self.total_steps += 1;

        let next_frame = self
            .replay
            .push_frame(self.observer.observe(&self.env, 0)?)?;
        let crashed = outcome.termination.is_crash();
        // A time-limit cut is not a terminal state: the critic still bootstraps from s'.
        let terminal = crashed || outcome.termination == Termination::AllTilesVisited;
        self.replay.push(&PixelTransition {
            prev_frame: cursor.prev_frame,
            frame: cursor.frame,
            next_frame,
            prev_action: cursor.prev_action,
            action,
            reward: stage_reward as f32 * self.cfg.reward_scale,
            done: terminal,
        })?;
        if crashed {
            self.replay_crash();
        }
        self.learn()?;
        self.cursor = Some(Cursor {
            prev_frame: cursor.frame,
            frame: next_frame,
            prev_action: action,
        });

        if !outcome.done {
            return Ok(None);
        }
        Ok(Some(self.end_episode(
            stage.number,
            stage.speed_cap,
            outcome.termination,
        )))
    }

    /// The paper's crash bootstrapping, as [`crate::train::bootstrap::CrashReplay::apply`]
    /// does it for the vector replay: the crash's last ticks (never reaching into the previous
    /// episode) once more per copy.
    fn replay_crash(&mut self) {
        let cr = &self.cfg.crash_replay;
        let n = cr.crash_replay_ticks.min(self.sums.length as usize);
        if n > 0 {
            for _ in 0..cr.crash_replay_copies {
                self.replay.duplicate_recent(n);
            }
        }
    }

    fn learn(&mut self) -> Result<(), TrainError> {
        let warm = self.total_steps >= self.cfg.warmup_steps as u64;
        let due = self
            .total_steps
            .is_multiple_of(self.cfg.pixels.update_every as u64);
        if !warm || !due || self.replay.len() < self.batch.len {
            return Ok(());
        }
        for _ in 0..self.cfg.updates_per_step {
            self.replay.sample(&mut self.batch, &mut self.rng)?;
            self.learner
                .update(&self.batch)
                .map_err(|e| TrainError::Diverged {
                    episode: self.episode,
                    message: e.to_string(),
                })?;
            self.updates += 1;
        }
        Ok(())
    }

    fn end_episode(&mut self, stage: u8, speed_cap: Option<f64>, why: Termination) -> EpisodeLog {
        let log = self.sums.log(
            self.episode,
            stage,
            &self.env,
            why,
            speed_cap,
            self.noise.sigma(),
        );
        self.last_path = Some((self.episode, std::mem::take(&mut self.sums.path)));
        self.noise.end_episode();
        self.history.push(log.clone());
        self.episode += 1;
        self.cursor = None;
        log
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::bootstrap::CrashReplay;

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

    #[test]
    fn runs_episodes_with_one_update_every_few_steps_and_is_deterministic() {
        let cfg = small_cfg();
        let mut t = PixelTrainer::new(cfg.clone()).unwrap();
        let logs = t.run(1000).unwrap();
        assert!(t.finished());
        assert_eq!(logs.len(), 2);
        assert_eq!(t.history(), &logs[..]);
        let steps: u64 = logs.iter().map(|l| l.length as u64).sum();
        assert_eq!(t.total_steps(), steps);
        // Steps 16, 20, … up to the last step (both episodes are longer than the warm-up).
        assert_eq!(t.updates(), (steps - 16) / 4 + 1);
        assert!(logs.iter().all(|l| l.length <= 40 && l.stage == 1));
        assert_eq!(t.frame().len(), FRAME_LEN);
        assert!(
            t.frame().iter().any(|&v| v != t.frame()[0]),
            "a blank frame"
        );

        let mut again = PixelTrainer::new(cfg).unwrap();
        again.run(1000).unwrap();
        assert_eq!(again.history(), t.history());
        assert_eq!(again.agent_weights(), t.agent_weights());
    }

    #[test]
    fn a_crash_is_replayed_by_handle_within_its_episode() {
        let mut cfg = small_cfg();
        cfg.episodes = 1;
        cfg.crash_replay = CrashReplay {
            crash_replay_ticks: 50,
            crash_replay_copies: 2,
        };
        let mut t = PixelTrainer::new(cfg).unwrap();
        let logs = t.run(1000).unwrap();
        let held = t.replay.len();
        // As if the episode just run had crashed: its 40 ticks (not 50) twice more.
        assert_eq!(logs[0].length, 40);
        t.replay_crash();
        assert_eq!(t.replay.len(), held + 80);
    }

    #[test]
    fn bad_settings_are_config_errors() {
        let cfg = small_cfg();
        let sensor = TrainConfig {
            method: Method::Sensor,
            ..cfg.clone()
        };
        let err = PixelTrainer::new(sensor).err().unwrap();
        assert!(err.to_string().contains("cnn method"), "{err}");
        let mut td3 = cfg.clone();
        td3.policy.backbone = Backbone::Td3;
        assert!(PixelTrainer::new(td3).is_err());
        let mut never = cfg.clone();
        never.pixels.update_every = 0;
        let err = PixelTrainer::new(never).err().unwrap();
        assert!(err.to_string().contains("update_every"), "{err}");
        let mut negative = cfg;
        negative.pixels.pre_tanh_l2 = -0.5;
        let err = PixelTrainer::new(negative).err().unwrap();
        assert!(err.to_string().contains("pre_tanh_l2"), "{err}");
    }

    #[test]
    fn the_driver_acts_like_the_learner_on_the_rendered_frame() {
        let t = PixelTrainer::new(small_cfg()).unwrap();
        let mut env = Env::new(EnvConfig::default()).unwrap();
        env.reset(3);
        let mut learner = t.learner().clone();
        let mut driver = crate::train::Driver::new(
            crate::train::Policy::Cnn(Box::new(t.learner().clone())),
            crate::train::features::FeatureSet::Paper,
            crate::train::features::Normalisation::for_features(
                crate::train::features::FeatureSet::Paper,
            ),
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
