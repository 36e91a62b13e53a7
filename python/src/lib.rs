//! The Python binding: `Envs`, N independent CarRacing environments (each with 1–8 cars)
//! stepped together from one call, observations and rewards as numpy arrays. The Gymnasium
//! classes (`ensemble_racer.RacerEnv`, `gymnasium.make("EnsembleRacer-v0")`) are thin Python
//! on top of it (python/ensemble_racer/__init__.py).

use ensemble_racer::env::reward::{f1, f2, F1Weights, F2Weights};
use ensemble_racer::env::{Action, Env, EnvConfig, Termination};
use ensemble_racer::config::features::{observe, speed_capped, to_env_action};
use ensemble_racer::config::features::FeatureSet;
use ensemble_racer::config::schema::FIELDS;
use ensemble_racer::agent::AgentFile;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Bytes of one car's 96 × 96 × 3 picture.
const PIXELS: usize = 96 * 96 * 3;

/// What a step pays each car.
#[derive(Clone, Copy)]
enum Reward {
    /// CarRacing's own reward.
    Gym,
    /// The paper's f1 (stage 1), default weights.
    F1,
    /// The paper's f2 (stage 2), default weights.
    F2,
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// N CarRacing environments stepped together.
#[pyclass(module = "ensemble_racer._ensemble_racer")]
struct Envs {
    envs: Vec<Env>,
    /// `None`: pixels.
    features: Option<FeatureSet>,
    reward: Reward,
    speed_cap: Option<f64>,
    num_cars: usize,
}

impl Envs {
    /// Values per car of one observation.
    fn per_car(&self) -> usize {
        self.features.map_or(PIXELS, FeatureSet::dim)
    }

    fn observe_into(
        &self,
        env: &Env,
        out_f32: &mut Vec<f32>,
        out_u8: &mut Vec<u8>,
    ) -> PyResult<()> {
        for car in 0..self.num_cars {
            match self.features {
                Some(set) => {
                    let start = out_f32.len();
                    out_f32.resize(start + set.dim(), 0.0);
                    observe(env, car, set, &mut out_f32[start..]);
                }
                None => {
                    let start = out_u8.len();
                    out_u8.resize(start + PIXELS, 0);
                    env.observation(car, &mut out_u8[start..])
                        .map_err(value_error)?;
                }
            }
        }
        Ok(())
    }

    /// The observations of `envs` as one array of shape `[len(envs), num_cars, …]`.
    fn observations<'py>(&self, py: Python<'py>, envs: &[&Env]) -> PyResult<PyObject> {
        let mut f = Vec::new();
        let mut u = Vec::new();
        for env in envs {
            self.observe_into(env, &mut f, &mut u)?;
        }
        let n = envs.len();
        Ok(match self.features {
            Some(set) => PyArray1::from_vec(py, f)
                .reshape([n, self.num_cars, set.dim()])?
                .into_any()
                .unbind(),
            None => PyArray1::from_vec(py, u)
                .reshape([n, self.num_cars, 96, 96, 3])?
                .into_any()
                .unbind(),
        })
    }
}

#[pymethods]
impl Envs {
    /// `n_envs` environments of `num_cars` cars each. `observation`: "paper" (the 7 sensors),
    /// "lookahead", "track" or "pixels"; `reward`: "gym", "f1" or "f2"; `speed_cap` (m/s) cuts
    /// the gas while a car is faster (the paper's bootstrapping limit).
    #[new]
    #[pyo3(signature = (n_envs=1, num_cars=1, grass_terminates=false, max_steps=1000, observation="paper", reward="gym", speed_cap=None))]
    fn new(
        n_envs: usize,
        num_cars: usize,
        grass_terminates: bool,
        max_steps: u32,
        observation: &str,
        reward: &str,
        speed_cap: Option<f64>,
    ) -> PyResult<Envs> {
        if !(1..=4096).contains(&n_envs) {
            return Err(value_error(format!(
                "n_envs must be 1..=4096, got {n_envs}"
            )));
        }
        let features = match observation {
            "pixels" => None,
            other => Some(other.parse::<FeatureSet>().map_err(value_error)?),
        };
        let reward = match reward {
            "gym" => Reward::Gym,
            "f1" => Reward::F1,
            "f2" => Reward::F2,
            other => {
                return Err(value_error(format!(
                    "unknown reward '{other}' (gym, f1 or f2)"
                )))
            }
        };
        if let Some(cap) = speed_cap {
            // The range a training run's cap has (`config::schema`, the one owner of it).
            let field = FIELDS
                .iter()
                .find(|f| f.key == "speedCap")
                .ok_or_else(|| value_error("the configuration schema has no speed cap"))?;
            field
                .check_value(cap, "speed_cap", "None")
                .map_err(value_error)?;
        }
        let cfg = EnvConfig {
            num_cars,
            grass_terminates,
            max_steps,
            ..EnvConfig::default()
        };
        let envs = (0..n_envs)
            .map(|_| Env::new(cfg.clone()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(value_error)?;
        Ok(Envs {
            envs,
            features,
            reward,
            speed_cap,
            num_cars,
        })
    }

    /// Values per car of an observation (7, 15, 34, or 96·96·3 for pixels).
    #[getter]
    fn obs_len(&self) -> usize {
        self.per_car()
    }

    /// Starts environment `index` on the track of `seed` (the track `racer track --seed` shows);
    /// returns its observation, shape `[num_cars, …]`.
    fn reset(&mut self, py: Python<'_>, index: usize, seed: u64) -> PyResult<PyObject> {
        let env = self
            .envs
            .get_mut(index)
            .ok_or_else(|| value_error(format!("no environment {index}")))?;
        env.reset(seed);
        let env = &self.envs[index];
        let obs = self.observations(py, &[env])?;
        Ok(obs.bind(py).get_item(0)?.unbind())
    }

    /// Steps every environment with `actions` of shape `[n_envs, num_cars, 3]` (steer in
    /// [−1, 1], gas and brake in [0, 1]). Returns `(observations, rewards [n_envs, num_cars],
    /// terminated [n_envs], truncated [n_envs])`. An environment whose episode has ended must be
    /// reset before it is stepped again. Environments marked in `skip` (a list of n_envs
    /// booleans) are not stepped: their current observation comes back with reward 0 (a vector
    /// env's next-step autoreset).
    #[allow(clippy::type_complexity)]
    #[pyo3(signature = (actions, skip=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray3<'_, f64>,
        skip: Option<Vec<bool>>,
    ) -> PyResult<(PyObject, PyObject, PyObject, PyObject)> {
        let a = actions.as_array();
        let shape = a.shape();
        if shape != [self.envs.len(), self.num_cars, 3] {
            return Err(value_error(format!(
                "actions must have shape [{}, {}, 3], got {shape:?}",
                self.envs.len(),
                self.num_cars
            )));
        }
        let mut rewards = Vec::with_capacity(self.envs.len() * self.num_cars);
        let mut terminated = Vec::with_capacity(self.envs.len());
        let mut truncated = Vec::with_capacity(self.envs.len());
        if let Some(mask) = &skip {
            if mask.len() != self.envs.len() {
                return Err(value_error(format!(
                    "skip must have {} entries, got {}",
                    self.envs.len(),
                    mask.len()
                )));
            }
        }
        let mut step_actions = Vec::with_capacity(self.num_cars);
        for (i, env) in self.envs.iter_mut().enumerate() {
            if skip.as_ref().is_some_and(|m| m[i]) {
                rewards.extend(std::iter::repeat_n(0.0, self.num_cars));
                terminated.push(false);
                truncated.push(false);
                continue;
            }
            step_actions.clear();
            for car in 0..self.num_cars {
                let action = Action::checked([0, 1, 2].map(|k| a[[i, car, k]]))
                    .map_err(|e| value_error(format!("environment {i}, car {car}: {e}")))?;
                step_actions.push(speed_capped(action, env.car(car).speed(), self.speed_cap));
            }
            let outcome = env
                .step(&step_actions)
                .map_err(|e| value_error(format!("environment {i}: {e}")))?;
            for car in 0..self.num_cars {
                rewards.push(match self.reward {
                    Reward::Gym => outcome.rewards[car],
                    Reward::F1 => f1(env.sensors(car), &F1Weights::default()).total,
                    Reward::F2 => f2(env.sensors(car), &F2Weights::default()).total,
                });
            }
            terminated.push(outcome.done && outcome.termination != Termination::TimeLimit);
            truncated.push(outcome.termination == Termination::TimeLimit);
        }
        let envs: Vec<&Env> = self.envs.iter().collect();
        let obs = self.observations(py, &envs)?;
        let rewards = PyArray1::from_vec(py, rewards)
            .reshape([self.envs.len(), self.num_cars])?
            .into_any()
            .unbind();
        Ok((
            obs,
            rewards,
            PyArray1::from_vec(py, terminated).into_any().unbind(),
            PyArray1::from_vec(py, truncated).into_any().unbind(),
        ))
    }

    /// Environment `index`'s track: `{"tiles", "length"}` as `racer track` prints them.
    fn track(&self, py: Python<'_>, index: usize) -> PyResult<PyObject> {
        let env = self
            .envs
            .get(index)
            .ok_or_else(|| value_error(format!("no environment {index}")))?;
        let d = pyo3::types::PyDict::new(py);
        d.set_item("tiles", env.track().len())?;
        d.set_item("length", env.track().length_m())?;
        Ok(d.into_any().unbind())
    }

    /// Why environment `index`'s episode ended ("Running" while it runs).
    fn termination(&self, index: usize) -> PyResult<String> {
        let env = self
            .envs
            .get(index)
            .ok_or_else(|| value_error(format!("no environment {index}")))?;
        Ok(format!("{:?}", env.termination()))
    }
}

/// An agent file's policy driving one car, exactly as `racer eval` drives it: every kind of
/// agent (DDPG, TD3, the ensembles, the CNN on its own rendered view), with its action repeat
/// and its last stage's speed cap.
#[pyclass(module = "ensemble_racer._ensemble_racer")]
struct Driver {
    driver: ensemble_racer::agent::Driver,
}

#[pymethods]
impl Driver {
    /// Reads the text of an agent file (`racer train --out`, `www/agents/*.json`).
    #[new]
    fn new(agent_json: &str) -> PyResult<Driver> {
        let (file, policy) = AgentFile::from_json(agent_json).map_err(value_error)?;
        Ok(Driver {
            driver: ensemble_racer::agent::Driver::from_file(&file, policy),
        })
    }

    /// The action `[steer, gas, brake]` for car `car` of environment `index` of `envs`, and the
    /// actor's raw outputs `[steer, gas − brake axis]` in [−1, 1].
    #[pyo3(signature = (envs, index=0, car=0))]
    fn act(
        &mut self,
        envs: PyRef<'_, Envs>,
        index: usize,
        car: usize,
    ) -> PyResult<([f64; 3], [f32; 2])> {
        let env = envs
            .envs
            .get(index)
            .ok_or_else(|| value_error(format!("no environment {index}")))?;
        if car >= envs.num_cars {
            return Err(value_error(format!("no car {car}")));
        }
        let (a, out) = self.driver.act(env, car).map_err(value_error)?;
        Ok(([a.steer, a.gas, a.brake], out))
    }
}

/// An actor's two outputs (steer, and one gas > 0 / brake < 0 axis), clipped to [−1, 1], as the
/// env action `[steer, gas, brake]`: how every agent of ours drives (`config::features`).
#[pyfunction]
fn env_action(outputs: [f32; 2]) -> [f64; 3] {
    let a = to_env_action(outputs, 0.0, None);
    [a.steer, a.gas, a.brake]
}

#[pymodule]
fn _ensemble_racer(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Envs>()?;
    m.add_class::<Driver>()?;
    m.add_function(wrap_pyfunction!(env_action, m)?)?;
    Ok(())
}
