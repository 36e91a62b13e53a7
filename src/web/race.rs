//! Watching and racing: one track, up to four cars, each driven by an agent (a loaded file or the
//! policy being trained, without exploration noise) or by the keyboard.
//!
//! Each car's run ends on its own: when it has visited every tile (its lap), or, with grass
//! ending on, when it is on the grass (it then brakes to a stop where it is). A car that finished
//! its lap drives on. The race goes on until every car's run has ended or the tick limit, and
//! [`WasmRace::results`] ranks the cars by what they achieved, not by a shaped reward.

use wasm_bindgen::prelude::*;

use super::snapshot::{CarView, Proposer};
use super::{js_error, seed_from_js, BadInput, WasmTrainer};
use crate::env::{Action, Env, EnvConfig};
use crate::train::{AgentFile, Driver};

/// Most cars in a race: enough for "baseline vs ensemble vs you", few enough to follow.
pub const MAX_RACE_CARS: usize = 4;

/// Who drives one car.
enum Seat {
    Agent(Box<Driver>),
    Human,
}

/// How one car's run ended (or stands, while it goes on).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct CarResult {
    /// Index of the car (its seat and colour).
    pub car: usize,
    /// "Lap", "Grass", "TimeLimit", "OutOfBounds", or "Running".
    pub ending: String,
    /// Ticks until the run ended (or so far).
    pub ticks: u32,
    /// Tiles visited.
    pub tiles: usize,
    /// Tiles of the track.
    pub tile_count: usize,
    /// Gym's return: 1000/N per tile, −0.1 per tick (no −100: gym has no grass ending).
    pub gym_score: f64,
    /// Place in the ranking, 1 = first.
    pub place: usize,
}

/// Orders results as a race ranks them: a finished lap first (sooner is better), then more
/// tiles, then fewer ticks for them.
fn rank(results: &mut [CarResult]) {
    let lap = |r: &CarResult| r.ending == "Lap";
    let mut order: Vec<usize> = (0..results.len()).collect();
    order.sort_by(|&a, &b| {
        let (x, y) = (&results[a], &results[b]);
        lap(y)
            .cmp(&lap(x))
            .then(y.tiles.cmp(&x.tiles))
            .then(x.ticks.cmp(&y.ticks))
            .then(a.cmp(&b))
    });
    for (place, i) in order.into_iter().enumerate() {
        results[i].place = place + 1;
    }
}

/// Cars are added first (`addAgent`, `addTrainerAgent`, `addHuman`), then `start` builds the
/// env; `step` advances every car by one tick.
#[wasm_bindgen]
pub struct WasmRace {
    seats: Vec<Seat>,
    env: Option<Env>,
    grass_terminates: bool,
    max_steps: u32,
    actions: Vec<Action>,
    view: CarView,
    /// Per car: how its run ended, once it has.
    ended: Vec<Option<Ended>>,
    done: bool,
}

/// A car's run as it stood when it ended.
#[derive(Clone, Copy, Debug)]
struct Ended {
    ending: &'static str,
    ticks: u32,
    tiles: usize,
    gym_score: f64,
}

impl Ended {
    fn now(env: &Env, car: usize, ending: &'static str) -> Ended {
        Ended {
            ending,
            ticks: env.steps(),
            tiles: env.visited_count(car),
            gym_score: env.total_reward(car),
        }
    }
}

/// What a car whose run ended on the grass does: stop where it is.
const PARKED: Action = Action {
    steer: 0.0,
    gas: 0.0,
    brake: 1.0,
};

impl WasmRace {
    fn seat(&mut self, seat: Seat) -> Result<usize, JsError> {
        if self.env.is_some() {
            return Err(JsError::new("cars must be added before start()"));
        }
        if self.seats.len() == MAX_RACE_CARS {
            return Err(JsError::new(&format!(
                "a race has at most {MAX_RACE_CARS} cars"
            )));
        }
        self.seats.push(seat);
        Ok(self.seats.len() - 1)
    }

    fn env(&self) -> Result<&Env, JsError> {
        self.env
            .as_ref()
            .ok_or_else(|| JsError::new("start() the race first"))
    }

    /// Steps every car: agents act on the env, humans take `human` (steer, gas, brake). Returns
    /// whether the race has ended: every car's run has, or the tick limit.
    pub fn step_with(&mut self, human: Action) -> Result<bool, Box<dyn std::error::Error>> {
        if self.done {
            return Err(Box::new(BadInput(
                "the race is over: start() a new one".into(),
            )));
        }
        let env = self
            .env
            .as_mut()
            .ok_or_else(|| BadInput("start() the race first".into()))?;
        for (i, seat) in self.seats.iter_mut().enumerate() {
            self.actions[i] = match (seat, self.ended[i]) {
                (
                    _,
                    Some(Ended {
                        ending: "Grass", ..
                    }),
                ) => PARKED,
                (Seat::Agent(driver), _) => driver.act(env, i)?.0,
                (Seat::Human, _) => human,
            };
        }
        let outcome = env.step(&self.actions)?;
        for i in 0..self.seats.len() {
            if self.ended[i].is_some() {
                continue;
            }
            if env.lap_completed(i) {
                self.ended[i] = Some(Ended::now(env, i, "Lap"));
            } else if self.grass_terminates && env.sensors(i).on_grass {
                self.ended[i] = Some(Ended::now(env, i, "Grass"));
            }
        }
        if outcome.done {
            // The tick limit, or a car off the playfield: every run still going ends here.
            let why = match outcome.termination {
                crate::env::Termination::OutOfBounds => "OutOfBounds",
                _ => "TimeLimit",
            };
            for (i, e) in self.ended.iter_mut().enumerate() {
                if e.is_none() {
                    *e = Some(Ended::now(env, i, why));
                }
            }
        }
        self.done = outcome.done || self.ended.iter().all(Option::is_some);
        Ok(self.done)
    }

    /// Every car's result so far, ranked.
    pub fn car_results(&self) -> Result<Vec<CarResult>, BadInput> {
        let env = self
            .env
            .as_ref()
            .ok_or_else(|| BadInput("start() the race first".into()))?;
        let mut results: Vec<CarResult> = (0..self.seats.len())
            .map(|car| {
                let e = self.ended[car].unwrap_or_else(|| Ended::now(env, car, "Running"));
                CarResult {
                    car,
                    ending: e.ending.into(),
                    ticks: e.ticks,
                    tiles: e.tiles,
                    tile_count: env.track().len(),
                    gym_score: e.gym_score,
                    place: 0,
                }
            })
            .collect();
        rank(&mut results);
        Ok(results)
    }
}

#[wasm_bindgen]
impl WasmRace {
    /// An empty race. `grass_terminates`: end on grass as in training (the paper's setting);
    /// `max_steps`: tick limit (1000 in gym).
    #[wasm_bindgen(constructor)]
    pub fn new(grass_terminates: bool, max_steps: f64) -> Result<WasmRace, JsError> {
        let max_steps =
            super::count_from_js(max_steps, "max_steps", 1, u32::MAX).map_err(js_error)?;
        Ok(WasmRace {
            seats: Vec::new(),
            env: None,
            grass_terminates,
            max_steps,
            actions: Vec::new(),
            view: CarView::default(),
            ended: Vec::new(),
            done: false,
        })
    }

    /// Adds a car driven by the agent in `agent_json`; returns its index. A file that is not an
    /// agent, or is for another version, is refused with a message and adds nothing.
    #[wasm_bindgen(js_name = addAgent)]
    pub fn add_agent(&mut self, agent_json: JsValue) -> Result<usize, JsError> {
        let text = super::text_arg(&agent_json, "the agent file").map_err(js_error)?;
        let (file, policy) = AgentFile::from_json(&text).map_err(js_error)?;
        self.seat(Seat::Agent(Box::new(Driver::from_file(&file, policy))))
    }

    /// Adds a car driven by `trainer`'s policy as it is now, without noise.
    #[wasm_bindgen(js_name = addTrainerAgent)]
    pub fn add_trainer_agent(&mut self, trainer: &WasmTrainer) -> Result<usize, JsError> {
        let driver = trainer.trainer().driver().map_err(js_error)?;
        self.seat(Seat::Agent(Box::new(driver)))
    }

    /// Adds a car for the keyboard.
    #[wasm_bindgen(js_name = addHuman)]
    pub fn add_human(&mut self) -> Result<usize, JsError> {
        self.seat(Seat::Human)
    }

    /// Builds the env for the cars added and starts on the track of `seed`.
    pub fn start(&mut self, seed: f64) -> Result<(), JsError> {
        let seed = seed_from_js(seed)?;
        if self.seats.is_empty() {
            return Err(JsError::new("add at least one car before start()"));
        }
        // The race ends each car's run itself (grass, lap); the env only keeps the tick limit.
        let mut env = Env::new(EnvConfig {
            num_cars: self.seats.len(),
            grass_terminates: false,
            max_steps: self.max_steps,
            lap_ends_episode: false,
        })
        .map_err(js_error)?;
        env.reset(seed);
        self.actions = vec![Action::default(); self.seats.len()];
        self.ended = vec![None; self.seats.len()];
        self.done = false;
        self.view.truncate(self.seats.len());
        self.env = Some(env);
        Ok(())
    }

    /// One tick for every car; `human` is steer, gas, brake for keyboard cars. Returns whether
    /// the race has ended (`termination` says why).
    pub fn step(&mut self, human: &[f32]) -> Result<bool, JsError> {
        let [steer, gas, brake] = match human {
            &[s, g, b] => [s, g, b].map(f64::from),
            _ => {
                return Err(JsError::new(
                    "step needs [steer, gas, brake] for keyboard cars",
                ))
            }
        };
        self.step_with(Action { steer, gas, brake })
            .map_err(js_error)
    }

    /// Cars in the race.
    #[wasm_bindgen(getter, js_name = numCars)]
    pub fn num_cars(&self) -> usize {
        self.seats.len()
    }

    /// Whether car `car` is an agent (else the keyboard drives it).
    #[wasm_bindgen(js_name = isAgent)]
    pub fn is_agent(&self, car: usize) -> bool {
        matches!(self.seats.get(car), Some(Seat::Agent(_)))
    }

    /// Ticks since start.
    #[wasm_bindgen(getter)]
    pub fn steps(&self) -> u32 {
        self.env.as_ref().map_or(0, Env::steps)
    }

    /// Why the race ended ("Lap", "Grass", "TimeLimit", "OutOfBounds": car 0's ending when it
    /// raced alone, else "AllDone" or the env's limit), or "Running".
    #[wasm_bindgen(getter)]
    pub fn termination(&self) -> String {
        if !self.done {
            return "Running".into();
        }
        match self.ended.as_slice() {
            [Some(only)] => only.ending.into(),
            all if all
                .iter()
                .any(|e| e.is_some_and(|e| e.ending == "TimeLimit")) =>
            {
                "TimeLimit".into()
            }
            all if all
                .iter()
                .any(|e| e.is_some_and(|e| e.ending == "OutOfBounds")) =>
            {
                "OutOfBounds".into()
            }
            _ => "AllDone".into(),
        }
    }

    /// Every car's result, ranked (JSON: `[{car, ending, ticks, tiles, tileCount, gymScore,
    /// place}]`); while the race goes on, running cars show where they stand.
    #[wasm_bindgen(js_name = resultsJson)]
    pub fn results_json(&self) -> Result<String, JsError> {
        let results = self.car_results().map_err(js_error)?;
        serde_json::to_string(&results).map_err(js_error)
    }

    /// Gym return of `car` so far.
    #[wasm_bindgen(js_name = totalReward)]
    pub fn total_reward(&self, car: usize) -> Result<f64, JsError> {
        let env = self.env()?;
        env.check_car(car).map_err(js_error)?;
        Ok(env.total_reward(car))
    }

    /// The track, for drawing.
    pub fn geometry(&self) -> Result<super::TrackGeometry, JsError> {
        Ok(super::TrackGeometry::from_track(self.env()?.track()))
    }

    /// Refreshes every car's view (pose, visited tiles, member actions of agents) and returns
    /// its address (`f64`s, CAR_VIEW_LEN per car; `viewLen` of them).
    #[wasm_bindgen(js_name = viewPtr)]
    pub fn view_ptr(&mut self) -> Result<*const f64, JsError> {
        let env = self
            .env
            .as_ref()
            .ok_or_else(|| JsError::new("start() the race first"))?;
        for (i, seat) in self.seats.iter_mut().enumerate() {
            let proposer = match seat {
                Seat::Agent(d) => Some(Proposer {
                    policy: &mut d.policy,
                    features: d.features,
                    normalisation: &d.normalisation,
                    speed_cap: d.speed_cap,
                }),
                Seat::Human => None,
            };
            self.view.write_car(env, i, proposer).map_err(js_error)?;
        }
        Ok(self.view.buffer.as_ptr())
    }

    /// Number of `f64`s at `viewPtr`.
    #[wasm_bindgen(js_name = viewLen)]
    pub fn view_len(&self) -> usize {
        self.view.buffer.len()
    }

    /// Address of one byte per tile, 1 once any car touched it (valid until the next step).
    #[wasm_bindgen(js_name = touchedPtr)]
    pub fn touched_ptr(&self) -> Result<*const u8, JsError> {
        Ok(self.env()?.tile_touched().as_ptr().cast())
    }

    /// Number of tiles at `touchedPtr`.
    #[wasm_bindgen(js_name = touchedLen)]
    pub fn touched_len(&self) -> Result<usize, JsError> {
        Ok(self.env()?.tile_touched().len())
    }

    /// Renders what car `car` sees, cropped to the CNN's 84 × 96; returns its address.
    #[wasm_bindgen(js_name = scenePtr)]
    pub fn scene_ptr(&mut self, car: usize) -> Result<*const u8, JsError> {
        let env = self
            .env
            .as_ref()
            .ok_or_else(|| JsError::new("start() the race first"))?;
        env.check_car(car).map_err(js_error)?;
        self.view.write_scene(env, car).map_err(js_error)?;
        Ok(self.view.scene.as_ptr())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::{Method, TrainConfig};

    #[test]
    fn a_race_steps_agents_and_the_keyboard_car_together() {
        let mut cfg = TrainConfig::preset(Method::Sensor);
        cfg.policy.net.buffer_capacity = 100;
        let trainer = WasmTrainer::from_config(cfg).expect("valid");
        let mut race = WasmRace {
            seats: Vec::new(),
            env: None,
            grass_terminates: false,
            max_steps: 100,
            actions: Vec::new(),
            view: CarView::default(),
            ended: vec![None; 2],
            done: false,
        };
        let driver = trainer.trainer().driver().expect("driver");
        race.seats.push(Seat::Agent(Box::new(driver)));
        race.seats.push(Seat::Human);
        race.actions = vec![Action::default(); 2];
        let mut env = Env::new(EnvConfig {
            num_cars: 2,
            grass_terminates: false,
            max_steps: 100,
            lap_ends_episode: false,
        })
        .expect("env");
        env.reset(3);
        race.env = Some(env);
        let human = Action {
            steer: 0.0,
            gas: 1.0,
            brake: 0.0,
        };
        for _ in 0..50 {
            race.step_with(human).expect("steps");
        }
        assert_eq!(race.steps(), 50);
        assert!(race.env.as_ref().expect("env").car(1).speed() > 1.0);
    }

    fn result(car: usize, ending: &str, ticks: u32, tiles: usize) -> CarResult {
        CarResult {
            car,
            ending: ending.into(),
            ticks,
            tiles,
            tile_count: 300,
            gym_score: 0.0,
            place: 0,
        }
    }

    #[test]
    fn a_race_ranks_laps_first_then_tiles_then_time() {
        let mut r = vec![
            result(0, "Grass", 80, 40),
            result(1, "Lap", 900, 300),
            result(2, "TimeLimit", 1000, 250),
            result(3, "Lap", 800, 300),
            result(4, "Grass", 60, 40),
        ];
        rank(&mut r);
        let places: Vec<usize> = r.iter().map(|r| r.place).collect();
        assert_eq!(places, vec![5, 2, 3, 1, 4]);
    }

    #[test]
    fn a_car_on_the_grass_ends_its_own_run_and_the_race_goes_on() {
        let mut cfg = TrainConfig::preset(Method::Laps);
        cfg.policy.net.buffer_capacity = 100;
        let trainer = WasmTrainer::from_config(cfg).expect("valid");
        let mut race = WasmRace::new(true, 300.0).expect("race");
        race.add_human().expect("seat");
        race.add_trainer_agent(&trainer).expect("seat");
        race.start(3.0).expect("start");
        // The keyboard car steers hard right at full gas: it is on the grass within a second.
        let off_road = Action {
            steer: 1.0,
            gas: 1.0,
            brake: 0.0,
        };
        let mut ended_at = None;
        while !race.step_with(off_road).expect("steps") {
            if ended_at.is_none() && race.ended[0].is_some() {
                ended_at = Some(race.steps());
            }
        }
        let results = race.car_results().expect("results");
        let ended_at = ended_at.expect("car 0 left the road while the race went on");
        assert_eq!(results[0].ending, "Grass");
        assert_eq!(results[0].ticks, ended_at);
        assert!(
            race.steps() > ended_at + 10,
            "the race went on after car 0's end"
        );
        assert_ne!(results[1].ending, "Running");
        // Parked: the grass car braked to a stop.
        assert!(race.env.as_ref().expect("env").car(0).speed() < 1.0);
        let mut places: Vec<usize> = results.iter().map(|r| r.place).collect();
        places.sort_unstable();
        assert_eq!(places, vec![1, 2]);
        assert!(
            race.step_with(off_road).is_err(),
            "an ended race refuses steps"
        );
    }
}
