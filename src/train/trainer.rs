//! The episode loop (paper Algorithm 1 around a learner), one for every method: act with
//! exploration noise, step the environment, pay the stage reward, store the transition, replay
//! crashes, update. What the agent observes (a sensor vector, or the CNN's frames) is the one
//! part that differs, behind `train::senses::Senses`. Chunked (`run(steps)`,
//! `run_for(seconds)`) so a browser worker can interleave training with messages; the CLI, the
//! Table V runs and the browser facade all train through [`Trainer`].

use super::bootstrap::replay_crash;
use super::episode::{train_track_seed, training_summary, EpisodeLog, EpisodeSums};
use super::pixels::PixelSenses;
use super::senses::{Senses, SensorSenses};
use crate::agent::eval::Driver;
use crate::agent::file::AgentFile;
use crate::agent::policy::Policy;
use crate::config::error::TrainError;
use crate::config::features::{to_env_action, Normalisation};
use crate::config::preset::TrainConfig;
use crate::config::stages::StageConfig;
use crate::env::track::Track;
use crate::env::{Env, EnvConfig, Termination};
use crate::rl::noise::OrnsteinUhlenbeck;
use crate::rng::Rng;

/// A training run in progress, whichever method and whatever its learner sees.
pub struct Trainer {
    cfg: TrainConfig,
    env: Env,
    policy: Policy,
    /// What the policy observes and the replay that keeps it.
    senses: Box<dyn Senses>,
    /// One exploration process per member of the policy.
    noise: Vec<OrnsteinUhlenbeck>,
    rng: Rng,
    episode: u32,
    total_steps: u64,
    updates: u64,
    in_episode: bool,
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

impl Trainer {
    /// A fresh run of `cfg.method`: nets initialised from `cfg.seed`, empty replay.
    pub fn new(cfg: TrainConfig) -> Result<Trainer, TrainError> {
        cfg.validate()?;
        let policy = Policy::new(&cfg.policy, cfg.method, cfg.features.dim(), cfg.seed)?;
        Trainer::with_policy(cfg, policy)
    }

    /// Continues training a loaded agent under `cfg`. The agent must have been trained with the
    /// same method, backbone and features ([`AgentFile::check_continues_with`]).
    pub fn from_agent(
        cfg: TrainConfig,
        file: &AgentFile,
        policy: Policy,
    ) -> Result<Trainer, TrainError> {
        file.check_continues_with(&cfg)?;
        Trainer::with_policy(cfg, policy)
    }

    /// Continues the run `file` was saved from, after its `history` (the run's episode logs, in
    /// order, one per episode the file's summary counts): the episode counter, steps, updates
    /// and exploration σ carry on, and the next episode trains on the track the run would have
    /// used next. The replay buffer starts empty, as the file holds none.
    pub fn resume(
        file: &AgentFile,
        policy: Policy,
        history: Vec<EpisodeLog>,
    ) -> Result<Trainer, TrainError> {
        let summary = &file.summary;
        if history.len() != summary.episodes as usize {
            return Err(TrainError::AgentFile(format!(
                "the saved run's episode logs ({}) do not match its agent file's episode count ({})",
                history.len(),
                summary.episodes
            )));
        }
        let mut trainer = Trainer::from_agent(file.config.clone(), file, policy)?;
        trainer.resume_at(history, summary.steps, summary.updates)?;
        Ok(trainer)
    }

    /// Moves a fresh run on to after `history`, with `total_steps` and `updates` taken.
    fn resume_at(
        &mut self,
        history: Vec<EpisodeLog>,
        total_steps: u64,
        updates: u64,
    ) -> Result<(), TrainError> {
        let budget = self.cfg.episodes;
        let episodes = u32::try_from(history.len())
            .ok()
            .filter(|&n| n <= budget)
            .ok_or_else(|| {
                TrainError::AgentFile(format!(
                    "the saved run has {} episodes, more than the {budget} it was given",
                    history.len()
                ))
            })?;
        if let Some((k, log)) = (0..).zip(&history).find(|(k, log)| log.episode != *k) {
            return Err(TrainError::AgentFile(format!(
                "the saved run's log {k} is of episode {}: the logs are not the run's, in order",
                log.episode
            )));
        }
        let ticks: u64 = history.iter().map(|l| u64::from(l.length)).sum();
        if total_steps < ticks {
            return Err(TrainError::AgentFile(format!(
                "the saved run took {total_steps} steps, fewer than its episodes' {ticks} ticks"
            )));
        }
        // σ decays once per finished episode; the run goes on where its decay had got to.
        for n in &mut self.noise {
            (0..episodes).for_each(|_| n.end_episode());
        }
        self.episode = episodes;
        self.total_steps = total_steps;
        self.updates = updates;
        self.history = history;
        Ok(())
    }

    /// A run that continues from an existing policy: the CNN trains on frames, every other
    /// learner on the sensor vector.
    pub fn with_policy(cfg: TrainConfig, mut policy: Policy) -> Result<Trainer, TrainError> {
        cfg.validate()?;
        let senses: Box<dyn Senses> = match &mut policy {
            Policy::Cnn(cnn) => Box::new(PixelSenses::new(&cfg, cnn)?),
            sensor => Box::new(SensorSenses::new(&cfg, sensor.replay_action_dim())?),
        };
        let env = Env::new(EnvConfig::one_car(cfg.grass_terminates, cfg.max_steps))?;
        let noise = (0..policy.members())
            .map(|_| OrnsteinUhlenbeck::new(cfg.noise.clone(), 2))
            .collect();
        Ok(Trainer {
            rng: Rng::derive(cfg.seed, 0x7EA1),
            env,
            policy,
            senses,
            noise,
            episode: 0,
            total_steps: 0,
            updates: 0,
            in_episode: false,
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

    /// Raises the episode budget by `more`, so a finished run trains on ("train N more").
    pub fn add_episodes(&mut self, more: u32) -> Result<(), TrainError> {
        self.cfg.add_episodes(more)
    }

    /// Every finished episode's log.
    pub fn history(&self) -> &[EpisodeLog] {
        &self.history
    }

    /// The last finished episode's index and car 0's pose (x, y, angle) after each of its ticks.
    pub fn last_path(&self) -> Option<(u32, &[[f32; 3]])> {
        self.last_path.as_ref().map(|(e, p)| (*e, p.as_slice()))
    }

    /// The track episode `episode` trains on.
    pub fn track_of(&self, episode: u32) -> Track {
        Track::generate(train_track_seed(self.cfg.track_seed, episode))
    }

    /// True for the CNN baseline, whose policy acts on frames.
    pub fn is_pixels(&self) -> bool {
        matches!(self.policy, Policy::Cnn(_))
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
        let mut done = Vec::new();
        for _ in 0..max_steps {
            if self.finished() {
                break;
            }
            if let Some(log) = self.tick()? {
                done.push(log);
            }
        }
        Ok(done)
    }

    /// Runs until `seconds` have passed on the caller's clock (`now` in seconds; passed in so
    /// that wasm, which has no std::time, can use `performance.now()`). Checks the clock every
    /// 64 steps, every 4 on pixels.
    pub fn run_for(
        &mut self,
        seconds: f64,
        now: &dyn Fn() -> f64,
    ) -> Result<Vec<EpisodeLog>, TrainError> {
        let start = now();
        let mut done = Vec::new();
        while !self.finished() && now() - start < seconds {
            done.extend(self.run(self.senses.pace().steps_per_clock_read)?);
        }
        Ok(done)
    }

    fn begin_episode(&mut self) -> Result<(), TrainError> {
        self.env
            .reset(train_track_seed(self.cfg.track_seed, self.episode));
        for n in &mut self.noise {
            n.reset();
        }
        self.sums = EpisodeSums::start(&self.env);
        self.progress = (self.env.visited_count(0), 0);
        self.transitions = 0;
        self.senses.begin(&self.env)?;
        self.in_episode = true;
        Ok(())
    }

    /// One env step, its transition, and the updates that follow it.
    fn tick(&mut self) -> Result<Option<EpisodeLog>, TrainError> {
        if !self.in_episode {
            self.begin_episode()?;
        }
        let stage = self.cfg.stages.stage(self.episode);
        let repeat = self.cfg.action_repeat.max(1);
        // A decision every `action_repeat` ticks; the ticks between repeat its actor output.
        if self.env.steps().is_multiple_of(repeat) {
            self.held = self
                .senses
                .act(&mut self.policy, &mut self.noise, &mut self.rng)?;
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
        let crashed = termination.is_crash();
        // A time-limit cut is not a terminal state: the critic still bootstraps from s'.
        let terminal =
            crashed || (self.cfg.lap_is_terminal && termination == Termination::AllTilesVisited);
        self.senses
            .store(&self.env, reward as f32 * self.cfg.reward_scale, terminal)?;
        self.transitions += 1;
        if crashed {
            replay_crash(
                &self.cfg.crash_replay,
                self.senses.replay(),
                self.transitions as usize,
            );
        }
        self.learn()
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

    /// After the warm-up, on every step that is due, `updates_per_step` updates.
    fn learn(&mut self) -> Result<(), TrainError> {
        let warm = self.total_steps >= self.cfg.warmup_steps as u64;
        let due = self
            .total_steps
            .is_multiple_of(self.senses.pace().steps_per_update as u64);
        if !warm || !due || !self.senses.can_sample() {
            return Ok(());
        }
        for _ in 0..self.cfg.updates_per_step {
            self.senses.sample(&mut self.rng)?;
            self.senses
                .update(&mut self.policy)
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
            // The fixed normalisation of the features the sensor nets see (the CNN's file
            // carries it too, for its feature set).
            Normalisation::for_features(self.cfg.features),
            self.policy.weights()?,
            training_summary(&self.history, self.total_steps, self.updates),
        ))
    }

    /// A noise-free driver of the learner as it is now.
    pub fn driver(&self) -> Result<Driver, TrainError> {
        let file = self.agent_file()?;
        Ok(Driver::from_file(&file, self.policy.clone()))
    }
}
