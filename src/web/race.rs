//! Watching and racing for the page: [`crate::agent::race::Race`] (one track, up to four cars,
//! each driven by an agent or the keyboard) behind JavaScript's arguments, with the car-view
//! buffer the worker draws from.

use wasm_bindgen::prelude::*;

use super::args::{car_arg, numbers_arg, seed_arg};
use super::snapshot::{CarView, Proposer};
use super::{js_error, to_json, WasmTrainer};
use crate::agent::race::{Race, Seat, MAX_RACE_CARS};
use crate::agent::{AgentFile, Driver};
use crate::env::{Action, Env};

/// Cars are added first (`addAgent`, `addTrainerAgent`, `addHuman`), then `start` builds the
/// env; `step` advances every car by one tick.
#[wasm_bindgen]
pub struct WasmRace {
    race: Race,
    view: CarView,
}

impl WasmRace {
    fn env(&self) -> Result<&Env, JsError> {
        self.race.env().map_err(js_error)
    }

    /// `start` with the seed already read.
    pub fn start_seed(&mut self, seed: u64) -> Result<(), JsError> {
        self.race.start(seed).map_err(js_error)?;
        self.view.truncate(self.race.num_cars());
        Ok(())
    }

    /// `step` with the keyboard's steer, gas and brake already read.
    pub fn step_action(&mut self, [steer, gas, brake]: [f64; 3]) -> Result<bool, JsError> {
        self.race
            .step(Action { steer, gas, brake })
            .map_err(js_error)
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
            race: Race::new(grass_terminates, max_steps),
            view: CarView::default(),
        })
    }

    /// Adds a car driven by the agent in `agent_json`; returns its index. A file that is not an
    /// agent, or is for another version, is refused with a message and adds nothing.
    #[wasm_bindgen(js_name = addAgent)]
    pub fn add_agent(&mut self, agent_json: JsValue) -> Result<usize, JsError> {
        let text = super::text_arg(&agent_json, "the agent file").map_err(js_error)?;
        let (file, policy) = AgentFile::for_driving(&text).map_err(js_error)?;
        let driver = Driver::from_file(&file, policy);
        self.race
            .add(Seat::Agent(Box::new(driver)))
            .map_err(js_error)
    }

    /// Adds a car driven by `trainer`'s policy as it is now, without noise.
    #[wasm_bindgen(js_name = addTrainerAgent)]
    pub fn add_trainer_agent(&mut self, trainer: &WasmTrainer) -> Result<usize, JsError> {
        let driver = trainer.trainer().driver().map_err(js_error)?;
        self.race
            .add(Seat::Agent(Box::new(driver)))
            .map_err(js_error)
    }

    /// Adds a car for the keyboard.
    #[wasm_bindgen(js_name = addHuman)]
    pub fn add_human(&mut self) -> Result<usize, JsError> {
        self.race.add(Seat::Human).map_err(js_error)
    }

    /// Builds the env for the cars added and starts on the track of `seed` (a whole number,
    /// 0 ..= 2^53 - 1).
    pub fn start(
        &mut self,
        #[wasm_bindgen(unchecked_param_type = "number")] seed: JsValue,
    ) -> Result<(), JsError> {
        let seed = seed_arg(&seed)?;
        self.start_seed(seed)
    }

    /// One tick for every car; `human` is steer, gas, brake for keyboard cars (an array or
    /// Float32Array of 3 numbers, each taken at f32 precision). Returns whether the race has
    /// ended (`termination` says why).
    pub fn step(
        &mut self,
        #[wasm_bindgen(unchecked_param_type = "Float32Array | number[]")] human: JsValue,
    ) -> Result<bool, JsError> {
        let keys = numbers_arg(&human, "step's [steer, gas, brake]", 3)?;
        let [steer, gas, brake] = [0, 1, 2].map(|i| f64::from(keys[i] as f32));
        self.step_action([steer, gas, brake])
    }

    /// Cars in the race.
    #[wasm_bindgen(getter, js_name = numCars)]
    pub fn num_cars(&self) -> usize {
        self.race.num_cars()
    }

    /// Whether car `car` (a whole number below `maxRaceCars`) is an agent; false for the
    /// keyboard's cars and for indices past the race's cars.
    #[wasm_bindgen(js_name = isAgent)]
    pub fn is_agent(
        &self,
        #[wasm_bindgen(unchecked_param_type = "number")] car: JsValue,
    ) -> Result<bool, JsError> {
        Ok(self.race.is_agent(car_arg(&car, MAX_RACE_CARS)?))
    }

    /// Ticks since start.
    #[wasm_bindgen(getter)]
    pub fn steps(&self) -> u32 {
        self.race.steps()
    }

    /// Why the race ended ("Lap", "Grass", "TimeLimit", "OutOfBounds": car 0's ending when it
    /// raced alone, else "AllDone" or the env's limit), or "Running".
    #[wasm_bindgen(getter)]
    pub fn termination(&self) -> String {
        self.race.termination().into()
    }

    /// Every car's result, ranked (JSON: `[{car, ending, ticks, tiles, tileCount, gymScore,
    /// place}]`); while the race goes on, running cars show where they stand.
    #[wasm_bindgen(js_name = resultsJson)]
    pub fn results_json(&self) -> Result<String, JsError> {
        to_json(&self.race.results().map_err(js_error)?)
    }

    /// Gym return of `car` so far.
    #[wasm_bindgen(js_name = totalReward)]
    pub fn total_reward(
        &self,
        #[wasm_bindgen(unchecked_param_type = "number")] car: JsValue,
    ) -> Result<f64, JsError> {
        let car = car_arg(&car, MAX_RACE_CARS)?;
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
        let (env, seats) = self.race.env_and_seats().map_err(js_error)?;
        for (i, seat) in seats.iter_mut().enumerate() {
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
    pub fn scene_ptr(
        &mut self,
        #[wasm_bindgen(unchecked_param_type = "number")] car: JsValue,
    ) -> Result<*const u8, JsError> {
        let car = car_arg(&car, MAX_RACE_CARS)?;
        let env = self.race.env().map_err(js_error)?;
        env.check_car(car).map_err(js_error)?;
        self.view.write_scene(env, car).map_err(js_error)?;
        Ok(self.view.scene.as_ptr())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Method, TrainConfig};

    #[test]
    fn a_race_reports_its_results_as_the_page_reads_them() {
        let mut cfg = TrainConfig::preset(Method::Sensor);
        cfg.policy.net.buffer_capacity = 100;
        let trainer = WasmTrainer::from_config(cfg).expect("valid");
        let mut race = WasmRace::new(false, 20.0).expect("race");
        assert_eq!(race.add_trainer_agent(&trainer).expect("seat"), 0);
        assert_eq!(race.add_human().expect("seat"), 1);
        race.start_seed(3).expect("start");
        while !race.step_action([0.0, 1.0, 0.0]).expect("steps") {}
        assert_eq!(race.termination(), "TimeLimit");
        let results: serde_json::Value =
            serde_json::from_str(&race.results_json().expect("results")).expect("JSON");
        let mut keys: Vec<&str> = results[1]
            .as_object()
            .expect("an object per car")
            .keys()
            .map(String::as_str)
            .collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "car",
                "ending",
                "gymScore",
                "place",
                "ticks",
                "tileCount",
                "tiles"
            ]
        );
        assert_eq!(results[1]["ending"], "TimeLimit");
        assert_eq!(results[1]["ticks"], 20);
        race.view_ptr().expect("view");
        assert_eq!(race.view_len(), 2 * crate::web::CAR_VIEW_LEN);
    }
}
