//! Watching and racing: one track, up to four cars, each driven by an agent (a loaded file or the
//! policy being trained, without exploration noise) or by the keyboard.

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
}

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

    /// Steps every car: agents act on the env, humans take `human` (steer, gas, brake).
    pub fn step_with(&mut self, human: Action) -> Result<bool, Box<dyn std::error::Error>> {
        let env = self
            .env
            .as_mut()
            .ok_or_else(|| BadInput("start() the race first".into()))?;
        for (i, seat) in self.seats.iter_mut().enumerate() {
            self.actions[i] = match seat {
                Seat::Agent(driver) => driver.act(env, i)?.0,
                Seat::Human => human,
            };
        }
        Ok(env.step(&self.actions)?.done)
    }
}

#[wasm_bindgen]
impl WasmRace {
    /// An empty race. `grass_terminates`: end on grass as in training (the paper's setting);
    /// `max_steps`: tick limit (1000 in gym).
    #[wasm_bindgen(constructor)]
    pub fn new(grass_terminates: bool, max_steps: u32) -> Result<WasmRace, JsError> {
        if max_steps == 0 {
            return Err(JsError::new("max_steps must be at least 1"));
        }
        Ok(WasmRace {
            seats: Vec::new(),
            env: None,
            grass_terminates,
            max_steps,
            actions: Vec::new(),
            view: CarView::default(),
        })
    }

    /// Adds a car driven by the agent in `agent_json`; returns its index. A file that is not an
    /// agent, or is for another version, is refused with a message and adds nothing.
    #[wasm_bindgen(js_name = addAgent)]
    pub fn add_agent(&mut self, agent_json: &str) -> Result<usize, JsError> {
        let (file, policy) = AgentFile::from_json(agent_json).map_err(js_error)?;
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
        let mut env = Env::new(EnvConfig {
            num_cars: self.seats.len(),
            grass_terminates: self.grass_terminates,
            max_steps: self.max_steps,
        })
        .map_err(js_error)?;
        env.reset(seed);
        self.actions = vec![Action::default(); self.seats.len()];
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

    /// Why the race ended, or "Running".
    #[wasm_bindgen(getter)]
    pub fn termination(&self) -> String {
        self.env
            .as_ref()
            .map_or("Running".into(), |e| format!("{:?}", e.termination()))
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
        };
        let driver = trainer.trainer().driver().expect("driver");
        race.seats.push(Seat::Agent(Box::new(driver)));
        race.seats.push(Seat::Human);
        race.actions = vec![Action::default(); 2];
        let mut env = Env::new(EnvConfig {
            num_cars: 2,
            grass_terminates: false,
            max_steps: 100,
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
}
