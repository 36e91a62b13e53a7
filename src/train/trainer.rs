//! The episode loop (paper Algorithm 1 around a learner): act with exploration noise, step the
//! environment, pay the stage reward, store the transition, replay crashes, update. Chunked
//! (`run(steps)`, `run_for(seconds)`) so a browser worker can interleave training with messages.

use serde::{Deserialize, Serialize};

use super::agent::{AgentFile, Method, Policy, PolicyConfig, TrainingSummary};
use super::bootstrap::CrashReplay;
use super::features::{to_env_action, FeatureSet, Normalisation};
use super::stages::{StageConfig, StageReward};
use super::TrainError;
use crate::env::reward::{f1, f2, lap_position, progress_reward};
use crate::env::{Env, EnvConfig, Termination};
use crate::rl::noise::{OrnsteinUhlenbeck, OuConfig};
use crate::rl::{Backbone, Batch, ReplayBuffer};
use crate::rng::Rng;

/// Everything that defines a training run. One-line doc per field; `racer train --config FILE`
/// reads this as JSON (missing fields take the method's preset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// The paper's method this run reproduces.
    pub method: Method,
    /// Learner: backbone, ensemble size and weighting, net hyper-parameters.
    pub policy: PolicyConfig,
    /// Which sensors feed the nets.
    pub features: FeatureSet,
    /// Episodes to train.
    pub episodes: u32,
    /// Seed of nets, noise and replay sampling.
    pub seed: u64,
    /// Seed of the training tracks, separate from `seed` (training tracks never collide with the
    /// evaluation tracks, see [`train_track_seed`]).
    pub track_seed: u64,
    /// Shaped rewards, stage switch and speed caps.
    pub stages: StageConfig,
    /// Crash bootstrapping.
    pub crash_replay: CrashReplay,
    /// Exploration noise.
    pub noise: OuConfig,
    /// Env steps before the first update (acting with the initial policy and noise meanwhile).
    pub warmup_steps: u32,
    /// Updates per env step after the warm-up.
    pub updates_per_step: u32,
    /// Multiplies the stage reward before it reaches the critic (f1 pays hundreds per tick;
    /// 0.01 keeps Q values near 1–100, where Adam's default step sizes work).
    pub reward_scale: f32,
    /// Paper §IV: the episode ends with −100 as soon as the car is on grass.
    pub grass_terminates: bool,
    /// Tick limit of an episode (gym's TimeLimit).
    pub max_steps: u32,
    /// A completed lap is a terminal state for the critic (it is for gym). The laps recipe turns
    /// this off: with a reward for progress, a terminal lap end is worth less than driving on,
    /// and the critic learned to skip a tile rather than finish.
    pub lap_is_terminal: bool,
    /// Ticks each decision of the actor is held for (1 = a decision every tick, as the paper);
    /// a transition spans them, its reward their sum. 1–8.
    pub action_repeat: u32,
    /// A training episode in which the car reaches no new tile for this many ticks ends as a
    /// crash (`Stalled`, paid the crash penalty); `None` = never. Without it a car that stands
    /// still loses only 0.1 per tick under gym's reward, no worse than crashing.
    pub stall_ticks: Option<u32>,
    /// Replay size and update interval of the CNN method (pixel training only).
    pub pixels: super::pixels::PixelConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig::preset(Method::Sensor)
    }
}

/// One env step at a time, the way both trainers (sensor vectors and pixels) advance; the
/// chunked `run` / `run_for` loops are written once over it.
pub(super) trait Ticking {
    /// True once every episode has been trained.
    fn is_finished(&self) -> bool;
    /// One env step (with its updates); the episode's log if it ended.
    fn step_once(&mut self) -> Result<Option<EpisodeLog>, TrainError>;
}

/// Up to `max_steps` steps, stopping early when training is finished; the episodes that ended.
pub(super) fn run_steps(
    t: &mut impl Ticking,
    max_steps: u32,
) -> Result<Vec<EpisodeLog>, TrainError> {
    let mut done = Vec::new();
    for _ in 0..max_steps {
        if t.is_finished() {
            break;
        }
        if let Some(log) = t.step_once()? {
            done.push(log);
        }
    }
    Ok(done)
}

/// Steps until `seconds` have passed on `now`, reading the clock every `steps_per_read` steps.
pub(super) fn run_seconds(
    t: &mut impl Ticking,
    seconds: f64,
    now: &dyn Fn() -> f64,
    steps_per_read: u32,
) -> Result<Vec<EpisodeLog>, TrainError> {
    let start = now();
    let mut done = Vec::new();
    while !t.is_finished() && now() - start < seconds {
        done.extend(run_steps(t, steps_per_read)?);
    }
    Ok(done)
}

/// Longest action repeat, ticks.
pub const MAX_ACTION_REPEAT: u32 = 8;

/// Seeds of training tracks have the top bit set; evaluation seeds given on the command line
/// must be below 2^63, so the two sets never meet.
pub fn train_track_seed(track_seed: u64, episode: u32) -> u64 {
    let mut rng = Rng::derive(track_seed, episode as u64 + 1);
    rng.next_u64() | (1 << 63)
}

impl TrainConfig {
    /// The paper's settings for `method` (§III, Table V).
    pub fn preset(method: Method) -> TrainConfig {
        let mut policy = PolicyConfig::default();
        // Lillicrap's τ = 0.001 barely moves the targets in a 400-episode budget (~50k updates);
        // 0.005 learned clearly better here (docs/tuning.md).
        policy.net.tau = 0.005;
        let mut cfg = TrainConfig {
            method,
            policy,
            features: FeatureSet::Paper,
            episodes: 400,
            seed: 0,
            track_seed: 1,
            stages: StageConfig::default(),
            crash_replay: CrashReplay::default(),
            noise: OuConfig::default(),
            warmup_steps: 1000,
            updates_per_step: 1,
            reward_scale: 0.01,
            grass_terminates: true,
            max_steps: crate::env::consts::MAX_EPISODE_STEPS,
            lap_is_terminal: true,
            action_repeat: 1,
            stall_ticks: None,
            pixels: super::pixels::PixelConfig::default(),
        };
        match method {
            Method::Sensor | Method::Cnn => {}
            Method::Bootstrap => {
                cfg.crash_replay = CrashReplay::paper();
                cfg.stages.speed_cap = Some(60.0);
            }
            Method::Multistage => {
                cfg.crash_replay = CrashReplay::paper();
                cfg.stages.speed_cap = Some(60.0);
                cfg.stages.stage2_speed_cap = Some(40.0);
                cfg.stages.stage_switch = Some(cfg.episodes / 2);
            }
            Method::Ensemble => {
                cfg.crash_replay = CrashReplay::paper();
                cfg.stages.speed_cap = Some(40.0);
                cfg.policy.ensemble_size = 5;
            }
            Method::Laps => {
                // docs/methods.md, "The laps recipe", gives the evidence for each choice.
                cfg.episodes = 1000;
                cfg.policy.backbone = Backbone::Td3;
                cfg.policy.ensemble_size = 1;
                cfg.features = FeatureSet::Track;
                cfg.stages.stage1_reward = StageReward::Progress;
                // ~2 per decision at speed and −100 on a crash: 0.1 keeps Q near 1–50.
                cfg.reward_scale = 0.1;
                cfg.warmup_steps = 5000;
                cfg.stall_ticks = Some(100);
                cfg.lap_is_terminal = false;
                cfg.action_repeat = 2;
                cfg.noise.sigma = 0.1;
                cfg.policy.net.batch_size = 128;
                cfg.policy.net.actor_lr = 3e-4;
                cfg.policy.net.critic_lr = 3e-4;
            }
        }
        cfg
    }

    /// Replaces the shaped rewards, stage switch and caps after validating them against the
    /// episode count.
    pub(super) fn replace_stages(&mut self, stages: StageConfig) -> Result<(), TrainError> {
        // The whole configuration with the new stages must hold, ranges included.
        let mut next = self.clone();
        next.stages = stages;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Rejects what cannot train: zero episodes, bad rewards or caps, bad net settings.
    pub fn validate(&self) -> Result<(), TrainError> {
        if self.episodes == 0 {
            return Err(TrainError::Config("episodes must be at least 1".into()));
        }
        if self.max_steps == 0 {
            return Err(TrainError::Config("max_steps must be at least 1".into()));
        }
        if !(1..=MAX_ACTION_REPEAT).contains(&self.action_repeat) {
            return Err(TrainError::Config(format!(
                "action_repeat must be 1 to {MAX_ACTION_REPEAT} ticks, got {}",
                self.action_repeat
            )));
        }
        if self.stall_ticks == Some(0) {
            return Err(TrainError::Config(
                "stall_ticks must be at least 1 (or null for no limit)".into(),
            ));
        }
        if !(self.reward_scale.is_finite() && self.reward_scale > 0.0) {
            return Err(TrainError::Config(format!(
                "reward_scale must be a positive number, got {}",
                self.reward_scale
            )));
        }
        let n = &self.noise;
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        if !(non_negative(n.sigma)
            && non_negative(n.theta)
            && (0.0..=1.0).contains(&n.sigma_decay_per_episode))
        {
            return Err(TrainError::Config(
                "noise: sigma and theta must be ≥ 0 and sigma_decay_per_episode in [0, 1]".into(),
            ));
        }
        self.stages
            .validate(self.episodes)
            .map_err(TrainError::Config)?;
        if self.method == Method::Laps {
            if self.features != FeatureSet::Track {
                return Err(TrainError::Config(format!(
                    "the laps method drives on the track features, not {} (drop --features)",
                    self.features.name()
                )));
            }
            if self.policy.backbone != Backbone::Td3 {
                return Err(TrainError::Config(
                    "the laps method is a TD3 recipe (drop --backbone)".into(),
                ));
            }
        }
        self.policy.validate().map_err(TrainError::Config)?;
        self.pixels.validate()?;
        // Every tunable number in the range the schema gives it (the page's fields share it).
        let json = serde_json::to_value(self).map_err(|e| TrainError::Config(e.to_string()))?;
        super::schema::check(&json).map_err(TrainError::Config)?;
        // Sizes last: a config that is wrong in kind says so before it is told it is too big.
        super::config::check_sizes(self)
    }
}

/// One finished training episode, as the learning curves plot it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeLog {
    /// 0-based episode index.
    pub episode: u32,
    /// Stage 1 or 2.
    pub stage: u8,
    /// Sum of the stage's shaped reward (f1 or f2) over the episode.
    pub stage_reward: f64,
    /// Sum of each f1 term over the episode: speed, heading, margin, grass (signed, as paid).
    pub f1_terms: [f64; 4],
    /// The unshaped gym score: the sum of the environment's own step rewards.
    pub gym_score: f64,
    /// Ticks until crash or limit.
    pub length: u32,
    /// Mean speed over the episode, m/s.
    pub mean_speed: f64,
    /// Share of the track's tiles visited.
    pub tiles_fraction: f64,
    /// Why it ended.
    pub termination: Termination,
    /// Speed cap in force, m/s.
    pub speed_cap: Option<f64>,
    /// Exploration σ in force.
    pub noise_sigma: f64,
}

/// Per-episode running sums, shared by the vector and the pixel trainer.
#[derive(Clone, Debug, Default)]
pub(crate) struct EpisodeSums {
    stage_reward: f64,
    f1_terms: [f64; 4],
    gym_score: f64,
    speed: f64,
    /// Ticks so far.
    pub(crate) length: u32,
    /// Car 0's lap position after the last tick, for the progress reward.
    lap_position: f64,
    /// The stage reward of the last tick.
    last_stage_reward: f64,
    /// Tiles car 0 had visited after the last tick.
    visited: usize,
    /// Car 0's pose (x, y, angle) after each tick: the episode's path, for a replay.
    pub(crate) path: Vec<[f32; 3]>,
}

impl EpisodeSums {
    /// Empty sums for an episode that starts in `env`'s current state.
    pub(crate) fn start(env: &Env) -> EpisodeSums {
        EpisodeSums {
            lap_position: lap_position(env.track(), env.sensors(0)),
            visited: env.visited_count(0),
            // Room for every tick up front: no allocation inside the episode.
            path: Vec::with_capacity(env.config().max_steps as usize),
            ..EpisodeSums::default()
        }
    }

    /// Pays the stage's shaped reward on car 0's post-step sensors, adds the tick to the sums
    /// (f1 terms, the env's own `step_reward`, speed) and returns the stage reward.
    pub(crate) fn record(
        &mut self,
        env: &Env,
        stages: &StageConfig,
        reward: StageReward,
        step_reward: f64,
    ) -> f64 {
        let sensors = env.sensors(0);
        let f1 = f1(sensors, &stages.f1);
        let stage_reward = match reward {
            StageReward::F1 => f1.total,
            StageReward::F2 => f2(sensors, &stages.f2).total,
            StageReward::Progress => {
                let to = lap_position(env.track(), sensors);
                let crashed = env.termination().is_crash();
                let visited = env.visited_count(0);
                let new_tiles =
                    visited.saturating_sub(self.visited) as f64 / env.track().len().max(1) as f64;
                self.visited = visited;
                let r = progress_reward(
                    self.lap_position,
                    to,
                    new_tiles,
                    sensors.on_grass,
                    crashed,
                    &stages.progress,
                );
                self.lap_position = to;
                r
            }
        };
        self.stage_reward += stage_reward;
        self.last_stage_reward = stage_reward;
        for (acc, t) in self
            .f1_terms
            .iter_mut()
            .zip([f1.speed, f1.angle, f1.margin, f1.grass])
        {
            *acc += t;
        }
        self.gym_score += step_reward;
        self.speed += sensors.speed;
        self.length += 1;
        let car = env.car(0);
        let p = car.position();
        self.path.push([p.x as f32, p.y as f32, car.angle() as f32]);
        stage_reward
    }

    /// Replaces the stage reward of the tick just recorded with `reward` (a stall is paid as a
    /// crash) and returns it.
    pub(crate) fn replace_last(&mut self, reward: f64) -> f64 {
        self.stage_reward += reward - self.last_stage_reward;
        self.last_stage_reward = reward;
        reward
    }

    /// The finished episode's log.
    pub(crate) fn log(
        &self,
        episode: u32,
        stage: u8,
        env: &Env,
        termination: Termination,
        speed_cap: Option<f64>,
        noise_sigma: f64,
    ) -> EpisodeLog {
        EpisodeLog {
            episode,
            stage,
            stage_reward: self.stage_reward,
            f1_terms: self.f1_terms,
            gym_score: self.gym_score,
            length: self.length,
            mean_speed: self.speed / self.length.max(1) as f64,
            tiles_fraction: env.visited_count(0) as f64 / env.track().len().max(1) as f64,
            termination,
            speed_cap,
            noise_sigma,
        }
    }
}

/// A training run in progress.
pub struct Trainer {
    cfg: TrainConfig,
    env: Env,
    policy: Policy,
    replay: ReplayBuffer,
    batch: Batch,
    noise: Vec<OrnsteinUhlenbeck>,
    rng: Rng,
    norm: Normalisation,
    episode: u32,
    total_steps: u64,
    updates: u64,
    in_episode: bool,
    raw: Vec<f32>,
    state: Vec<f32>,
    next_state: Vec<f32>,
    replay_action: Vec<f32>,
    sums: EpisodeSums,
    /// Tiles visited and the tick the count last grew, for `stall_ticks`.
    progress: (usize, u32),
    /// The actor output of the decision in force (held for `action_repeat` ticks).
    held: [f32; 2],
    /// Its stage reward so far (None until its first tick).
    held_reward: Option<f64>,
    /// Transitions stored this episode.
    transitions: u32,
    history: Vec<EpisodeLog>,
    /// The last finished episode's index and path.
    last_path: Option<(u32, Vec<[f32; 3]>)>,
}

impl Ticking for Trainer {
    fn is_finished(&self) -> bool {
        self.finished()
    }

    fn step_once(&mut self) -> Result<Option<EpisodeLog>, TrainError> {
        self.tick()
    }
}

impl Trainer {
    /// A fresh run: nets initialised from `cfg.seed`, empty replay.
    pub fn new(cfg: TrainConfig) -> Result<Trainer, TrainError> {
        cfg.validate()?;
        let policy = Policy::new(&cfg.policy, cfg.method, cfg.features.dim(), cfg.seed)?;
        Trainer::with_policy(cfg, policy)
    }

    /// A run that continues from an existing policy (e.g. a loaded agent).
    pub fn with_policy(cfg: TrainConfig, policy: Policy) -> Result<Trainer, TrainError> {
        cfg.validate()?;
        let env = Env::new(EnvConfig {
            num_cars: 1,
            grass_terminates: cfg.grass_terminates,
            max_steps: cfg.max_steps,
            ..EnvConfig::default()
        })?;
        let dim = cfg.features.dim();
        let adim = policy.replay_action_dim();
        let batch_size = cfg.policy.net.batch_size;
        let replay = ReplayBuffer::new(cfg.policy.net.buffer_capacity, dim, adim)?;
        let noise = (0..policy.members())
            .map(|_| OrnsteinUhlenbeck::new(cfg.noise.clone(), 2))
            .collect();
        Ok(Trainer {
            rng: Rng::derive(cfg.seed, 0x7EA1),
            norm: Normalisation::for_features(cfg.features),
            env,
            policy,
            replay,
            batch: Batch::new(batch_size, dim, adim),
            noise,
            episode: 0,
            total_steps: 0,
            updates: 0,
            in_episode: false,
            raw: vec![0.0; dim],
            state: vec![0.0; dim],
            next_state: vec![0.0; dim],
            replay_action: vec![0.0; adim],
            sums: EpisodeSums::default(),
            progress: (0, 0),
            held: [0.0; 2],
            held_reward: None,
            transitions: 0,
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
    pub fn policy(&self) -> &Policy {
        &self.policy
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
    /// 64 steps.
    pub fn run_for(
        &mut self,
        seconds: f64,
        now: &dyn Fn() -> f64,
    ) -> Result<Vec<EpisodeLog>, TrainError> {
        run_seconds(self, seconds, now, 64)
    }

    fn begin_episode(&mut self) {
        self.env
            .reset(train_track_seed(self.cfg.track_seed, self.episode));
        for n in &mut self.noise {
            n.reset();
        }
        self.sums = EpisodeSums::start(&self.env);
        self.progress = (self.env.visited_count(0), 0);
        self.transitions = 0;
        observe(&self.env, 0, self.cfg.features, &mut self.raw);
        self.norm.apply(&self.raw, &mut self.state);
        self.in_episode = true;
    }

    /// One env step, its transition, and the updates that follow it.
    fn tick(&mut self) -> Result<Option<EpisodeLog>, TrainError> {
        if !self.in_episode {
            self.begin_episode();
        }
        let stage = self.cfg.stages.stage(self.episode);
        let repeat = self.cfg.action_repeat.max(1);
        // A decision every `action_repeat` ticks; the ticks between repeat its actor output.
        if self.env.steps().is_multiple_of(repeat) {
            self.held = self.policy.act_explore(
                &self.state,
                &mut self.noise,
                &mut self.rng,
                &mut self.replay_action,
            )?;
            self.held_reward = None;
        }
        let speed = self.env.sensors(0).speed;
        let action = to_env_action(self.held, speed, stage.speed_cap);
        let mut outcome = self.env.step(&[action])?;
        let stalled = self.stalled();
        if stalled {
            outcome.done = true;
            outcome.termination = Termination::Stalled;
        }
        let mut stage_reward = self.sums.record(
            &self.env,
            &self.cfg.stages,
            stage.reward,
            outcome.rewards[0],
        );
        if stalled {
            stage_reward = self.sums.replace_last(-self.cfg.stages.progress.crash);
        }
        self.total_steps += 1;
        let reward = match self.held_reward {
            Some(sum) => sum + stage_reward,
            None => stage_reward,
        };
        self.held_reward = Some(reward);

        if outcome.done || self.env.steps().is_multiple_of(repeat) {
            self.transition(reward, outcome.termination)?;
        }
        if !outcome.done {
            return Ok(None);
        }
        let log = self.end_episode(stage.number, stage.speed_cap, outcome.termination);
        Ok(Some(log))
    }

    /// Stores the decision that just ended (its summed reward, ended by `termination` or by the
    /// next decision), replays a crash, and learns.
    fn transition(&mut self, reward: f64, termination: Termination) -> Result<(), TrainError> {
        observe(&self.env, 0, self.cfg.features, &mut self.raw);
        self.norm.apply(&self.raw, &mut self.next_state);
        let crashed = termination.is_crash();
        // A time-limit cut is not a terminal state: the critic still bootstraps from s'.
        let terminal =
            crashed || (self.cfg.lap_is_terminal && termination == Termination::AllTilesVisited);
        self.replay.push(
            &self.state,
            &self.replay_action,
            reward as f32 * self.cfg.reward_scale,
            &self.next_state,
            terminal,
        )?;
        self.transitions += 1;
        if crashed {
            self.cfg
                .crash_replay
                .apply(&mut self.replay, self.transitions as usize);
        }
        self.learn()?;
        std::mem::swap(&mut self.state, &mut self.next_state);
        Ok(())
    }

    /// True when the car has reached no new tile for `stall_ticks` (counted after this step).
    fn stalled(&mut self) -> bool {
        let Some(limit) = self.cfg.stall_ticks else {
            return false;
        };
        let visited = self.env.visited_count(0);
        let tick = self.env.steps();
        if visited > self.progress.0 {
            self.progress = (visited, tick);
        }
        !self.env.is_done() && tick - self.progress.1 >= limit
    }

    fn learn(&mut self) -> Result<(), TrainError> {
        if self.total_steps < self.cfg.warmup_steps as u64 || self.replay.len() < self.batch.len {
            return Ok(());
        }
        for _ in 0..self.cfg.updates_per_step {
            self.replay.sample(&mut self.batch, &mut self.rng)?;
            self.policy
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
        let sigma = self.noise.first().map_or(0.0, |n| n.sigma());
        let log = self
            .sums
            .log(self.episode, stage, &self.env, why, speed_cap, sigma);
        self.last_path = Some((self.episode, std::mem::take(&mut self.sums.path)));
        for n in &mut self.noise {
            n.end_episode();
        }
        self.history.push(log.clone());
        self.episode += 1;
        self.in_episode = false;
        log
    }

    /// The agent as a file: config, weights, normalisation and a summary of the run so far.
    pub fn agent_file(&self) -> Result<AgentFile, TrainError> {
        Ok(AgentFile::new(
            self.cfg.clone(),
            self.norm.clone(),
            self.policy.weights()?,
            TrainingSummary::from_history(&self.history, self.total_steps, self.updates),
        ))
    }
}

/// Raw (unnormalised) features of car `car` into `out`.
pub fn observe(env: &Env, car: usize, features: FeatureSet, out: &mut [f32]) {
    let s = env.sensors(car);
    out[..7].copy_from_slice(&s.to_array());
    // The paper's car_angle is a global heading in [0, 2π); wrapped to (−π, π] it is continuous
    // around north, which f1 also assumes.
    out[0] = crate::env::sensors::wrap_pi(s.car_angle) as f32;
    let write_pairs = |out: &mut [f32], ahead: &[crate::env::sensors::Lookahead]| {
        for (pair, l) in out.chunks_exact_mut(2).zip(ahead) {
            pair[0] = l.heading_change as f32;
            pair[1] = l.lateral_m as f32;
        }
    };
    match features {
        FeatureSet::Paper => {}
        FeatureSet::Lookahead => {
            let ahead = s.lookahead(env.track(), &super::features::LOOKAHEAD_DISTANCES_M);
            write_pairs(&mut out[7..], &ahead);
        }
        FeatureSet::Track => {
            let car = env.car(car);
            let (sin, cos) = (libm::sin(s.hull_angle), libm::cos(s.hull_angle));
            let v = car.velocity();
            // The car frame of Sensors::lookahead: forward (−sin, cos), right (cos, sin).
            out[7] = (-v.x * sin + v.y * cos) as f32;
            out[8] = (v.x * cos + v.y * sin) as f32;
            out[9] = car.angular_velocity() as f32;
            let m = 7 + super::features::MOTION_FEATURES;
            let ahead = s.lookahead(env.track(), &super::features::TRACK_LOOKAHEAD_DISTANCES_M);
            write_pairs(&mut out[m..], &ahead);
        }
    }
}
