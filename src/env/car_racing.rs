//! [`Env`]: one track, its cars and gym's reward bookkeeping (see the module's docs).

use super::action::Action;
use super::car::Car;
use super::consts::*;
use super::contact::TileShapes;
use super::multi;
use super::reward::TileLedger;
use super::sensors::{NearestPointFinder, Sensors};
use super::track::Track;
use crate::rng::Rng;

use super::error::EnvError;
use super::outcome::{Rewards, StepOutcome, Termination};

/// What kind of episode the env runs.
#[derive(Clone, Debug, PartialEq, crate::json::ToJson, crate::json::FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct EnvConfig {
    /// Cars on the track, 1..=8. One car is CarRacing-v0; more is MultiCarRacing-v0 (§8).
    pub num_cars: usize,
    /// The paper's option: end the episode with −100 as soon as a car is on grass (the §9
    /// sensor: hull origin outside every tile and kerb). Off in gym.
    pub grass_terminates: bool,
    /// Steps after which the episode is truncated (gym's TimeLimit, 1000).
    pub max_steps: u32,
    /// End the episode when a car has visited every tile (gym). Off for a race, which ranks the
    /// cars that finish and lets the others go on.
    pub lap_ends_episode: bool,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            num_cars: 1,
            grass_terminates: false,
            max_steps: MAX_EPISODE_STEPS,
            lap_ends_episode: true,
        }
    }
}

impl EnvConfig {
    /// One car (CarRacing-v0) under `grass_terminates`, ending at `max_steps`: what training and
    /// evaluation drive.
    pub fn one_car(grass_terminates: bool, max_steps: u32) -> EnvConfig {
        EnvConfig {
            grass_terminates,
            max_steps,
            ..EnvConfig::default()
        }
    }
}

/// Seed stream label of the start-grid permutation (keeps it independent of the track's draws).
const GRID_STREAM: u64 = 0x6772_6964;

/// The environment: a track, 1–8 cars, gym's rewards and the §9 sensors.
#[derive(Clone, Debug)]
pub struct Env {
    pub(super) cfg: EnvConfig,
    pub(super) track: Track,
    pub(super) cars: Vec<Car>,
    pub(super) sensors: Vec<Sensors>,
    pub(super) ledger: TileLedger,
    /// Tiles any wheel or hull has touched (they are drawn in plain ROAD_COLOR, §5.1).
    pub(super) touched: Vec<bool>,
    /// The tiles prepared for contact tests.
    pub(super) shapes: TileShapes,
    pub(super) finder: NearestPointFinder,
    /// Per car: the nearest-point search's memory.
    pub(super) nearest_hints: Vec<usize>,
    pub(super) steps: u32,
    pub(super) time_s: f64,
    pub(super) termination: Termination,
}

impl Env {
    /// An env for `cfg`, already reset on seed 0 so it can be stepped at once.
    pub fn new(cfg: EnvConfig) -> Result<Env, EnvError> {
        if cfg.num_cars == 0 {
            return Err(EnvError::NoCars);
        }
        if cfg.num_cars > MAX_CARS {
            return Err(EnvError::TooManyCars {
                requested: cfg.num_cars,
            });
        }
        if cfg.max_steps == 0 {
            return Err(EnvError::ZeroMaxSteps);
        }
        let track = Track::generate(0);
        let mut env = Env {
            finder: NearestPointFinder::new(&track),
            shapes: TileShapes::new(&track, cfg.num_cars),
            ledger: TileLedger::new(track.len(), cfg.num_cars),
            track,
            cars: Vec::new(),
            sensors: Vec::new(),
            touched: Vec::new(),

            nearest_hints: Vec::new(),
            steps: 0,
            time_s: 0.0,
            termination: Termination::Running,
            cfg,
        };
        env.reset(0);
        Ok(env)
    }

    /// Starts a new episode on the track of `seed`: builds the cars on the start grid and runs
    /// gym's reset step (one physics step with no action; it visits the tiles under the wheels,
    /// usually 2, and that reward surfaces in the first real step, §5.2).
    pub fn reset(&mut self, seed: u64) {
        // Generation is deterministic, so a reset on the same seed can keep the track.
        if self.track.seed != seed {
            self.track = Track::generate(seed);
            self.finder = NearestPointFinder::new(&self.track);
        }
        // Fresh contact caches: no candidates gathered, no wheel memories.
        self.shapes = TileShapes::new(&self.track, self.cfg.num_cars);
        let n = self.cfg.num_cars;
        let mut rng = Rng::derive(seed, GRID_STREAM);
        self.cars = multi::start_grid(&self.track, n, &mut rng)
            .into_iter()
            .map(|(p, angle)| Car::new(p, angle))
            .collect();
        self.ledger = TileLedger::new(self.track.len(), n);
        self.touched = vec![false; self.track.len()];
        self.nearest_hints = vec![0; n];
        self.sensors = vec![Sensors::default(); n];
        self.steps = 0;
        self.time_s = 0.0;
        self.termination = Termination::Running;
        self.physics_step();
    }

    /// Advances one step of 0.02 s with one action per car. Errors (nothing is changed then):
    /// the wrong number of actions, a NaN or infinite channel, or an episode that has ended.
    pub fn step(&mut self, actions: &[Action]) -> Result<StepOutcome, EnvError> {
        if self.termination != Termination::Running {
            return Err(EnvError::EpisodeDone {
                termination: self.termination,
            });
        }
        if actions.len() != self.cars.len() {
            return Err(EnvError::WrongActionCount {
                expected: self.cars.len(),
                got: actions.len(),
            });
        }
        for (car, a) in actions.iter().enumerate() {
            for (channel, value) in [("steer", a.steer), ("gas", a.gas), ("brake", a.brake)] {
                if !value.is_finite() {
                    return Err(EnvError::NonFiniteAction {
                        car,
                        channel,
                        value,
                    });
                }
            }
        }
        for (car, a) in self.cars.iter_mut().zip(actions) {
            car.apply_action(a);
        }
        self.physics_step();
        self.steps += 1;

        let n = self.cars.len();
        let mut rewards = Rewards {
            values: [0.0; MAX_CARS],
            len: n,
        };
        let mut termination = Termination::Running;
        for i in 0..n {
            rewards.values[i] = self.ledger.close_step(i);
            if self.cfg.lap_ends_episode && self.ledger.all_visited(i) {
                termination = Termination::AllTilesVisited;
            }
        }
        // The −100 replacements, most severe last so it names the termination (§5.2, §8).
        if self.cfg.grass_terminates {
            for i in 0..n {
                if self.sensors[i].on_grass {
                    rewards.values[i] = CRASH_REWARD;
                    termination = Termination::Grass;
                }
            }
        }
        for i in 0..n {
            let p = self.cars[i].position();
            // Written so that a NaN position would also count as out (it cannot happen).
            if !(p.x.abs() <= PLAYFIELD && p.y.abs() <= PLAYFIELD) {
                rewards.values[i] = CRASH_REWARD;
                termination = Termination::OutOfBounds;
            }
        }
        if termination == Termination::Running && self.steps >= self.cfg.max_steps {
            termination = Termination::TimeLimit;
        }
        self.termination = termination;
        Ok(StepOutcome {
            rewards,
            done: termination != Termination::Running,
            termination,
        })
    }

    /// One world step for every car: contacts and tile rewards on the pose before integration,
    /// then integration (§4.5, §4.6), then car–car contacts (§8), then the sensors (§9).
    fn physics_step(&mut self) {
        let Env {
            track,
            cars,
            ledger,
            touched,
            shapes,
            ..
        } = self;
        for (i, car) in cars.iter_mut().enumerate() {
            shapes.gather(track, i, car);
            shapes.recolour_under_hull(track, i, car, touched);
            car.step(|wheel, pose| {
                shapes.wheel_touches_road(track, pose, i, wheel, ledger, touched)
            });
        }
        if cars.len() > 1 {
            multi::resolve_contacts(cars);
        }
        self.time_s += DT;
        for (i, car) in self.cars.iter().enumerate() {
            let on_grass = self.shapes.on_grass(&self.track, i, car.position());
            self.sensors[i] = Sensors::measure_with_grass(
                car,
                &self.track,
                &self.finder,
                &mut self.nearest_hints[i],
                on_grass,
            );
        }
    }

    /// The current track.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// Number of cars.
    pub fn num_cars(&self) -> usize {
        self.cars.len()
    }

    /// Car `i`. Panics when `i >= num_cars()`, like slice indexing; see [`Env::cars`].
    pub fn car(&self, i: usize) -> &Car {
        &self.cars[i]
    }

    /// All cars.
    pub fn cars(&self) -> &[Car] {
        &self.cars
    }

    /// Post-step sensors of car `i` (also valid right after reset). Panics when
    /// `i >= num_cars()`; see [`Env::all_sensors`].
    pub fn sensors(&self, i: usize) -> &Sensors {
        &self.sensors[i]
    }

    /// Sensors of every car.
    pub fn all_sensors(&self) -> &[Sensors] {
        &self.sensors
    }

    /// True once car `i` has visited every tile: its lap (what ends a gym episode).
    pub fn lap_completed(&self, i: usize) -> bool {
        self.ledger.all_visited(i)
    }

    /// Tiles car `i` has visited (gym's `tile_visited_count`; 2 or 3 after reset).
    pub fn visited_count(&self, i: usize) -> usize {
        self.ledger.visited_count(i)
    }

    /// Per tile: touched by any wheel or hull this episode, so drawn in plain ROAD_COLOR (§5.1).
    pub fn tile_touched(&self) -> &[bool] {
        &self.touched
    }

    /// Gym's cumulative reward of car `i`, including the reset step's tiles and excluding the
    /// −100 replacements (as gym).
    pub fn total_reward(&self, i: usize) -> f64 {
        self.ledger.cumulative(i)
    }

    /// Real steps taken since reset (the reset step is not counted).
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Simulated time, s, including the reset step (0.02 right after reset, as gym's `t`).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// True once the episode has ended.
    pub fn is_done(&self) -> bool {
        self.termination != Termination::Running
    }

    /// Why the episode ended, or `Running`.
    pub fn termination(&self) -> Termination {
        self.termination
    }

    /// Checks a car index, for callers (such as the web facade) that take indices from users.
    pub fn check_car(&self, car: usize) -> Result<(), EnvError> {
        if car < self.cars.len() {
            Ok(())
        } else {
            Err(EnvError::NoSuchCar {
                car,
                num_cars: self.cars.len(),
            })
        }
    }
}
