//! Evaluation with the paper's Table V metrics on tracks never used in training: average reward
//! (the sum of f1 over an episode), average episode length (ticks until crash or limit) and
//! average speed, beside the unshaped gym score, the share of laps completed and the
//! termination causes; plus the Fig. 4 state→action bins. No exploration noise.

use std::collections::BTreeMap;

use crate::json::{FromJson, ToJson};

use super::frame::PixelObserver;
use super::insight::Insight;
use super::policy::Policy;
use crate::config::error::TrainError;
use crate::config::features::{observe, to_env_action, FeatureSet, Normalisation};
use crate::env::reward::{f1, F1Weights};
use crate::env::{Action, Env, EnvConfig, Termination};

/// A trained policy with everything that shapes its actions: features, normalisation, speed cap.
#[derive(Clone, Debug)]
pub struct Driver {
    /// The learner.
    pub policy: Policy,
    /// What it sees.
    pub features: FeatureSet,
    /// How those features are scaled.
    pub normalisation: Normalisation,
    /// The speed cap it drives with (its last training stage's), m/s.
    pub speed_cap: Option<f64>,
    /// The evaluation reward's weights (always f1, as the paper evaluates).
    pub f1: F1Weights,
    /// Ticks each decision is held for, as in training (`TrainConfig::action_repeat`).
    pub action_repeat: u32,
    /// The decision in force and the env tick it was taken on.
    held: Option<(u32, [f32; 2])>,
    raw: Vec<f32>,
    state: Vec<f32>,
    pixels: PixelObserver,
}

impl Driver {
    /// A driver from its parts.
    pub fn new(
        policy: Policy,
        features: FeatureSet,
        normalisation: Normalisation,
        speed_cap: Option<f64>,
        f1: F1Weights,
    ) -> Driver {
        let dim = features.dim();
        Driver {
            policy,
            features,
            normalisation,
            speed_cap,
            f1,
            action_repeat: 1,
            held: None,
            raw: vec![0.0; dim],
            state: vec![0.0; dim],
            pixels: PixelObserver::default(),
        }
    }

    /// The deterministic action for car `car` of `env`, and the raw actor output: a new
    /// decision on every `action_repeat`-th tick of the episode, the held one between.
    pub fn act(&mut self, env: &Env, car: usize) -> Result<(Action, [f32; 2]), TrainError> {
        let tick = env.steps();
        let held = self
            .held
            .filter(|(at, _)| tick > *at && tick - at < self.action_repeat);
        let out = match held {
            Some((_, out)) => out,
            None => {
                let out = self.decide(env, car)?;
                self.held = Some((tick, out));
                out
            }
        };
        let speed = env.sensors(car).speed;
        Ok((to_env_action(out, speed, self.speed_cap), out))
    }

    fn decide(&mut self, env: &Env, car: usize) -> Result<[f32; 2], TrainError> {
        Ok(match &mut self.policy {
            // The CNN sees the 84×96 crop of its own rendered view, not the sensors.
            Policy::Cnn(cnn) => cnn.act(self.pixels.observe(env, car)?)?,
            policy => {
                observe(env, car, self.features, &mut self.raw);
                self.normalisation.apply(&self.raw, &mut self.state);
                policy.act(&self.state)?
            }
        })
    }
}

/// A run of consecutive track seeds: episode i drives the track of `seed_start + i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson)]
pub struct TrackSet {
    /// Seed of the first track.
    pub seed_start: u64,
    /// Tracks (one episode each).
    pub episodes: u32,
}

impl TrackSet {
    /// "tracks 0–99": how captions and help name the set.
    pub fn describe(&self) -> String {
        match self.episodes {
            1 => format!("track {}", self.seed_start),
            n => format!(
                "tracks {}–{}",
                self.seed_start,
                self.seed_start + u64::from(n) - 1
            ),
        }
    }
}

/// The development tracks: what `racer eval`, Table V and the page's Evaluate and agent labels
/// measure by default. Nothing is trained or selected on them (training tracks live above 2^63,
/// validation tracks from 1,000,000 up), but defaults were chosen on them (docs/methods.md), so
/// the published headline numbers are measured again on [`TEST_SET`].
pub const DEVELOPMENT_TRACKS: TrackSet = TrackSet {
    seed_start: 0,
    episodes: 100,
};

/// The test set: 100 tracks no development touched, used only for the published numbers
/// (`make test-set`: `racer table5 --test-set` and the laps recipe's `racer eval`). Disjoint
/// from the development tracks, from the validation tracks (1,000,000 up to the most
/// `--validate-episodes` allows) and from the training tracks (2^63 up); `tests/test_set.rs`
/// checks that no tuning document or command names it.
pub const TEST_SET: TrackSet = TrackSet {
    seed_start: 9_000_000,
    episodes: 100,
};

/// Where and how long to evaluate.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct EvalConfig {
    /// Episodes (one track each).
    pub episodes: u32,
    /// Track seed of the first episode; episode i uses `seed_start + i` (must stay below 2^63,
    /// where training tracks live).
    pub seed_start: u64,
    /// End an episode on grass with −100, as in training (the paper's setting).
    pub grass_terminates: bool,
    /// Tick limit.
    pub max_steps: u32,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            episodes: DEVELOPMENT_TRACKS.episodes,
            seed_start: DEVELOPMENT_TRACKS.seed_start,
            grass_terminates: true,
            max_steps: crate::env::consts::MAX_EPISODE_STEPS,
        }
    }
}

impl EvalConfig {
    /// The tracks this evaluation drives.
    pub fn tracks(&self) -> TrackSet {
        TrackSet {
            seed_start: self.seed_start,
            episodes: self.episodes,
        }
    }

    /// Rejects zero episodes and seeds that reach the training range.
    pub fn validate(&self) -> Result<(), TrainError> {
        if self.episodes == 0 {
            return Err(TrainError::Config(
                "evaluation episodes must be at least 1".into(),
            ));
        }
        if self
            .seed_start
            .checked_add(self.episodes as u64)
            .is_none_or(|end| end > 1 << 63)
        {
            return Err(TrainError::Config(format!(
                "evaluation seeds {}.. reach 2^63, where training tracks live",
                self.seed_start
            )));
        }
        Ok(())
    }
}

/// One evaluated episode.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct EvalEpisode {
    /// Track seed.
    pub seed: u64,
    /// Sum of f1.
    pub reward: f64,
    /// Ticks.
    pub length: u32,
    /// Mean speed, m/s.
    pub mean_speed: f64,
    /// Sum of the environment's step rewards.
    pub gym_score: f64,
    /// Every tile visited.
    pub lap_completed: bool,
    /// Share of the track's tiles visited.
    #[json(default)]
    pub tiles_fraction: f64,
    /// Why it ended.
    pub termination: Termination,
}

/// The Table V metrics and their companions.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct EvalReport {
    /// Mean over episodes of the f1 sum (the paper's "average reward").
    pub avg_reward: f64,
    /// Mean episode length, ticks.
    pub avg_length: f64,
    /// Mean of the episodes' mean speeds, m/s.
    pub avg_speed: f64,
    /// Mean unshaped gym score.
    pub avg_gym_score: f64,
    /// Share of episodes in which every tile was visited, 0–1.
    pub laps_completed: f64,
    /// Episodes evaluated.
    pub episodes: u32,
    /// How many episodes ended each way.
    pub terminations: BTreeMap<String, u32>,
    /// The Fig. 4 state→action bins over every tick.
    pub insight: Insight,
    /// Per-episode results.
    pub per_episode: Vec<EvalEpisode>,
}

impl EvalReport {
    fn from_episodes(per_episode: Vec<EvalEpisode>, insight: Insight) -> EvalReport {
        let n = per_episode.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EvalEpisode) -> f64| per_episode.iter().map(f).sum::<f64>() / n;
        let mut terminations = BTreeMap::new();
        for e in &per_episode {
            *terminations
                .entry(format!("{:?}", e.termination))
                .or_insert(0) += 1;
        }
        EvalReport {
            avg_reward: mean(&|e| e.reward),
            avg_length: mean(&|e| e.length as f64),
            avg_speed: mean(&|e| e.mean_speed),
            avg_gym_score: mean(&|e| e.gym_score),
            laps_completed: mean(&|e| e.lap_completed as u8 as f64),
            episodes: per_episode.len() as u32,
            terminations,
            insight,
            per_episode,
        }
    }
}

/// An evaluation in progress, advanced in chunks so a browser worker can report progress.
pub struct Evaluator {
    cfg: EvalConfig,
    env: Env,
    episode: u32,
    in_episode: bool,
    sums: (f64, f64, f64),
    insight: Insight,
    done: Vec<EvalEpisode>,
}

impl Evaluator {
    /// Prepares `cfg.episodes` episodes.
    pub fn new(cfg: EvalConfig) -> Result<Evaluator, TrainError> {
        cfg.validate()?;
        let env = Env::new(EnvConfig::one_car(cfg.grass_terminates, cfg.max_steps))?;
        Ok(Evaluator {
            cfg,
            env,
            episode: 0,
            in_episode: false,
            sums: (0.0, 0.0, 0.0),
            insight: Insight::default(),
            done: Vec::new(),
        })
    }

    /// What this evaluation drives: its tracks, rule and tick limit.
    pub fn config(&self) -> &EvalConfig {
        &self.cfg
    }

    /// Share of episodes finished, 0–1.
    pub fn progress(&self) -> f64 {
        self.episode as f64 / self.cfg.episodes as f64
    }

    /// True when every episode has run.
    pub fn finished(&self) -> bool {
        self.episode >= self.cfg.episodes
    }

    /// The environment, for drawing the episode being evaluated.
    pub fn env(&self) -> &Env {
        &self.env
    }

    /// Runs up to `ticks` env steps with `driver`.
    pub fn run(&mut self, driver: &mut Driver, ticks: u32) -> Result<(), TrainError> {
        for _ in 0..ticks {
            if self.finished() {
                break;
            }
            if !self.in_episode {
                self.env.reset(self.cfg.seed_start + self.episode as u64);
                self.sums = (0.0, 0.0, 0.0);
                self.in_episode = true;
            }
            let (action, out) = driver.act(&self.env, 0)?;
            let s = self.env.sensors(0);
            self.insight.record(
                s.speed,
                s.angle_difference,
                s.distance_to_right - s.distance_to_left,
                out[0] as f64,
                out[1] as f64,
            );
            let outcome = self.env.step(&[action])?;
            let s = self.env.sensors(0);
            self.sums.0 += f1(s, &driver.f1).total;
            self.sums.1 += outcome.rewards[0];
            self.sums.2 += s.speed;
            if outcome.done {
                let length = self.env.steps();
                self.done.push(EvalEpisode {
                    seed: self.cfg.seed_start + self.episode as u64,
                    reward: self.sums.0,
                    length,
                    mean_speed: self.sums.2 / length.max(1) as f64,
                    gym_score: self.sums.1,
                    lap_completed: self.env.lap_completed(0),
                    tiles_fraction: self.env.visited_count(0) as f64
                        / self.env.track().len().max(1) as f64,
                    termination: outcome.termination,
                });
                self.episode += 1;
                self.in_episode = false;
            }
        }
        Ok(())
    }

    /// The report over the episodes finished so far.
    pub fn report(&self) -> EvalReport {
        EvalReport::from_episodes(self.done.clone(), self.insight.clone())
    }
}

/// Evaluates `driver` on `cfg.episodes` unseen tracks in one call.
pub fn evaluate(driver: &mut Driver, cfg: &EvalConfig) -> Result<EvalReport, TrainError> {
    let mut ev = Evaluator::new(cfg.clone())?;
    while !ev.finished() {
        ev.run(driver, 10_000)?;
    }
    Ok(ev.report())
}
