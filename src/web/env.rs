//! The environment for the page: reset, step with one flat action array for all cars, and the
//! cars' state in a small buffer that JavaScript reads through a typed-array view of wasm memory
//! (`new Float64Array(memory.buffer, env.statePtr(), env.stateLen())`), as in the Game of Life.

use wasm_bindgen::prelude::*;

use super::{seed_from_js, BadInput};
use crate::env::{Action, Env, EnvConfig};

/// Numbers per car in an action array: steer (-1..1, +1 = right), gas (0..1), brake (0..1).
pub const ACTION_LEN: usize = 3;

/// Names of the per-car state entries, in buffer order, with units.
pub const CAR_STATE_FIELDS: [&str; 13] = [
    "x_m",
    "y_m",
    "angle_rad",
    "speed_m_per_s",
    "steer_angle_rad",
    "wheel_omega_fl_rad_per_s",
    "wheel_omega_fr_rad_per_s",
    "wheel_omega_rl_rad_per_s",
    "wheel_omega_rr_rad_per_s",
    "wheel_on_grass_fl",
    "wheel_on_grass_fr",
    "wheel_on_grass_rl",
    "wheel_on_grass_rr",
];

/// Numbers per car in the state buffer.
pub const CAR_STATE_LEN: usize = CAR_STATE_FIELDS.len();

/// An [`Env`] with the buffers the page reads: the state of every car, refreshed after each
/// reset and step, and the last step's rewards.
#[wasm_bindgen]
pub struct WasmEnv {
    env: Env,
    actions: Vec<Action>,
    state: Vec<f64>,
    rewards: Vec<f64>,
}

impl WasmEnv {
    /// The env for `cfg`, reset to seed 0.
    pub fn from_config(cfg: EnvConfig) -> Result<WasmEnv, crate::env::EnvError> {
        let env = Env::new(cfg)?;
        let n = env.num_cars();
        let mut wasm_env = WasmEnv {
            env,
            actions: vec![Action::default(); n],
            state: vec![0.0; n * CAR_STATE_LEN],
            rewards: vec![0.0; n],
        };
        wasm_env.refresh_state();
        Ok(wasm_env)
    }

    /// Reads `flat` (ACTION_LEN numbers per car) into the action buffer and steps. Rejects a
    /// wrong length here; non-finite numbers and a finished episode are the env's own errors.
    pub fn step_flat(&mut self, flat: &[f32]) -> Result<bool, Box<dyn std::error::Error>> {
        if flat.len() != ACTION_LEN * self.actions.len() {
            return Err(Box::new(BadInput(format!(
                "step needs {ACTION_LEN} numbers (steer, gas, brake) per car, {} for {} car(s); got {}",
                ACTION_LEN * self.actions.len(),
                self.actions.len(),
                flat.len()
            ))));
        }
        for (action, chunk) in self.actions.iter_mut().zip(flat.chunks_exact(ACTION_LEN)) {
            *action = Action {
                steer: f64::from(chunk[0]),
                gas: f64::from(chunk[1]),
                brake: f64::from(chunk[2]),
            };
        }
        let outcome = self.env.step(&self.actions)?;
        self.rewards.copy_from_slice(&outcome.rewards);
        self.refresh_state();
        Ok(outcome.done)
    }

    /// The state buffer, CAR_STATE_LEN numbers per car.
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    fn refresh_state(&mut self) {
        for (car, out) in self
            .env
            .cars()
            .iter()
            .zip(self.state.chunks_exact_mut(CAR_STATE_LEN))
        {
            let p = car.position();
            let [w0, w1, w2, w3] = car.wheel_omega();
            let [g0, g1, g2, g3] = car.wheel_on_grass().map(|g| f64::from(u8::from(g)));
            out.copy_from_slice(&[
                p.x,
                p.y,
                car.angle(),
                car.speed(),
                car.steer_angle(),
                w0,
                w1,
                w2,
                w3,
                g0,
                g1,
                g2,
                g3,
            ]);
        }
    }
}

#[wasm_bindgen]
impl WasmEnv {
    /// A new env. `options` is `undefined` for gym's defaults or an object with any of
    /// `num_cars` (1..=8), `grass_terminates` (bool) and `max_steps` (> 0).
    #[wasm_bindgen(constructor)]
    pub fn new(options: JsValue) -> Result<WasmEnv, JsError> {
        let cfg = if options.is_undefined() || options.is_null() {
            EnvConfig::default()
        } else {
            serde_wasm_bindgen::from_value(options)
                .map_err(|e| JsError::new(&format!("bad env options: {e}")))?
        };
        Ok(WasmEnv::from_config(cfg)?)
    }

    /// Starts a new episode on the track of `seed` (a whole number, 0 ..= 2^53 - 1).
    pub fn reset(&mut self, seed: f64) -> Result<(), JsError> {
        self.env.reset(seed_from_js(seed)?);
        self.rewards.fill(0.0);
        self.refresh_state();
        Ok(())
    }

    /// Advances 0.02 s. `actions` holds steer, gas, brake for each car in turn. Returns whether
    /// the episode has ended; then `termination` says why and `reset` must come next.
    pub fn step(&mut self, actions: &[f32]) -> Result<bool, JsError> {
        self.step_flat(actions)
            .map_err(|e| JsError::new(&e.to_string()))
    }

    /// Cars in the env.
    #[wasm_bindgen(getter, js_name = numCars)]
    pub fn num_cars(&self) -> usize {
        self.env.num_cars()
    }

    /// Names of the per-car state entries, in buffer order.
    #[wasm_bindgen(js_name = carStateFields)]
    pub fn car_state_fields() -> Vec<String> {
        CAR_STATE_FIELDS.iter().map(|s| s.to_string()).collect()
    }

    /// Address of the state buffer in wasm memory (`f64`s, CAR_STATE_LEN per car). It stays
    /// put for the env's life; re-create the view when `memory.buffer` has grown.
    #[wasm_bindgen(js_name = statePtr)]
    pub fn state_ptr(&self) -> *const f64 {
        self.state.as_ptr()
    }

    /// Number of `f64`s in the state buffer.
    #[wasm_bindgen(js_name = stateLen)]
    pub fn state_len(&self) -> usize {
        self.state.len()
    }

    /// The last step's reward of each car (zeros after a reset).
    pub fn rewards(&self) -> Vec<f64> {
        self.rewards.clone()
    }

    /// Episode return of `car` so far.
    #[wasm_bindgen(js_name = totalReward)]
    pub fn total_reward(&self, car: usize) -> Result<f64, JsError> {
        self.env.check_car(car)?;
        Ok(self.env.total_reward(car))
    }

    /// Steps since the last reset.
    #[wasm_bindgen(getter)]
    pub fn steps(&self) -> u32 {
        self.env.steps()
    }

    /// Why the episode ended, or "Running".
    #[wasm_bindgen(getter)]
    pub fn termination(&self) -> String {
        format!("{:?}", self.env.termination())
    }

    /// The current track, laid out for drawing.
    pub fn geometry(&self) -> super::TrackGeometry {
        super::TrackGeometry::from_track(self.env.track())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_car() -> WasmEnv {
        WasmEnv::from_config(EnvConfig::default()).expect("default config is valid")
    }

    #[test]
    fn state_starts_at_the_track_start() {
        let env = one_car();
        assert_eq!(env.state().len(), CAR_STATE_LEN);
        let (start, _) = env.env.track().start();
        assert!((env.state()[0] - start.x).abs() < 1.0 && (env.state()[1] - start.y).abs() < 1.0);
    }

    #[test]
    fn gas_moves_the_car() {
        let mut env = one_car();
        let before = env.state().to_vec();
        for _ in 0..50 {
            env.step_flat(&[0.0, 1.0, 0.0]).expect("valid action");
        }
        let moved = (env.state()[0] - before[0]).hypot(env.state()[1] - before[1]);
        assert!(moved > 1.0, "moved only {moved} m in 1 s of full gas");
        assert!(env.state()[3] > 1.0);
    }

    #[test]
    fn bad_actions_are_errors() {
        let mut env = one_car();
        let short = env.step_flat(&[0.0, 1.0]).unwrap_err().to_string();
        assert!(
            short.contains("3 numbers (steer, gas, brake) per car"),
            "{short}"
        );
        let nan = env
            .step_flat(&[f32::NAN, 1.0, 0.0])
            .unwrap_err()
            .to_string();
        assert!(nan.contains("steer is NaN"), "{nan}");
    }
}
