//! The Python binding: `Envs`, N independent CarRacing environments (each with 1–8 cars)
//! stepped together from one call, observations and rewards as numpy arrays. The Gymnasium
//! classes (`ensemble_racer.RacerEnv`, `gymnasium.make("EnsembleRacer-v0")`) are thin Python
//! on top of it (python/ensemble_racer/__init__.py).

use ensemble_racer::env::reward::{f1, f2, F1Weights, F2Weights};
use ensemble_racer::env::consts::{STATE_H, STATE_W};
use ensemble_racer::env::{Action, Env, EnvConfig, Termination};
use ensemble_racer::config::features::{observe, speed_capped, to_env_action};
use ensemble_racer::config::features::{FeatureSet, Normalisation};
use ensemble_racer::config::{Method, TrainConfig};
use ensemble_racer::config::json::MAX_JSON_BYTES;
use ensemble_racer::config::schema::{FIELDS, LIMITS, MAX_SEED};
use ensemble_racer::config::stages::StageReward;
use ensemble_racer::text::excerpt;
use ensemble_racer::agent::{AgentFile, TEST_SET};
use ensemble_racer::train::checkpoint::DEFAULT_VALIDATION_SEED;
use pyo3::types::PyDict;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Bytes of one car's picture (the env's 96 × 96 × 3 state frame).
const PIXELS: usize = STATE_H * STATE_W * 3;

/// What a step pays each car: CarRacing's own reward (`None`, "gym") or one of the library's
/// stage rewards, by the name of its weights (`StageReward::weights_key`: "f1", "f2", …), with
/// default weights.
type Reward = Option<StageReward>;

/// Whether this env can pay `reward` every tick: from the car's sensors alone, yes; the
/// progress reward pays the distance gained since the last tick, which needs the episode's
/// history this env does not keep.
fn pays_per_tick(reward: StageReward) -> bool {
    match reward {
        StageReward::F1 | StageReward::F2 => true,
        StageReward::Progress => false,
    }
}

/// The stage reward of car `car` after a tick (0 for one [`pays_per_tick`] refuses).
fn per_tick(reward: StageReward, env: &Env, car: usize) -> f64 {
    match reward {
        StageReward::F1 => f1(env.sensors(car), &F1Weights::default()).total,
        StageReward::F2 => f2(env.sensors(car), &F2Weights::default()).total,
        StageReward::Progress => 0.0,
    }
}

/// The reward named `name`: "gym" or a stage reward this env pays per tick.
fn reward_named(name: &str) -> PyResult<Reward> {
    if name == "gym" {
        return Ok(None);
    }
    let offered = StageReward::ALL.into_iter().filter(|r| pays_per_tick(*r));
    let names = std::iter::once("gym")
        .chain(offered.clone().map(StageReward::weights_key))
        .collect::<Vec<_>>()
        .join(", ");
    offered
        .into_iter()
        .find(|r| r.weights_key() == name)
        .map(Some)
        .ok_or_else(|| value_error(format!("unknown reward '{}' (one of {names})", excerpt(name))))
}

/// The range `config::schema` declares for the configuration number at `path`, checked for
/// `x` (named `name` in the message): the binding's arguments share the library's ranges.
fn check_range(path: &[&str], x: f64, name: &str) -> PyResult<()> {
    let spec = FIELDS
        .iter()
        .chain(LIMITS)
        .find(|f| f.path == path)
        .ok_or_else(|| value_error(format!("the configuration schema has no {}", path.join("."))))?;
    spec.check_value(x, name, "None").map_err(value_error)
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
        let reward = reward_named(reward)?;
        if let Some(cap) = speed_cap {
            check_range(&["stages", "speed_cap"], cap, "speed_cap")?;
        }
        check_range(&["max_steps"], f64::from(max_steps), "max_steps")?;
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
        if seed > MAX_SEED {
            return Err(value_error(format!(
                "seed must be a whole number from 0 to {MAX_SEED}, got {seed}"
            )));
        }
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
                    None => outcome.rewards[car],
                    Some(r) => per_tick(r, env, car),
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
    features: String,
    method: String,
}

#[pymethods]
impl Driver {
    /// Reads the agent file at `path` (`racer train --out`, `www/agents/*.json`) with the
    /// library's reader: at most its size limit is read (a FIFO or `/dev/zero` is refused, not
    /// waited on), and anything wrong in it is a ValueError naming what.
    #[new]
    fn new(path: std::path::PathBuf) -> PyResult<Driver> {
        use std::io::Read;
        let name = path.display().to_string();
        let fail = |e: String| value_error(format!("{}: {e}", excerpt(&name)));
        let file = std::fs::File::open(&path).map_err(|e| fail(e.to_string()))?;
        let mut bytes = Vec::new();
        file.take(MAX_JSON_BYTES as u64 + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| fail(e.to_string()))?;
        if bytes.len() > MAX_JSON_BYTES {
            return Err(fail(format!("longer than the {MAX_JSON_BYTES} bytes an agent file may be")));
        }
        let text = String::from_utf8(bytes).map_err(|_| fail("not UTF-8 text".into()))?;
        let (file, policy) = AgentFile::from_json(&text).map_err(|e| fail(e.to_string()))?;
        let features = file.config.features.name().to_string();
        let method = file.config.method.name().to_string();
        Ok(Driver {
            driver: ensemble_racer::agent::Driver::from_file(&file, policy),
            features,
            method,
        })
    }

    /// The feature set the agent's nets see ("paper", "track", …).
    #[getter]
    fn features(&self) -> String {
        self.features.clone()
    }

    /// The method that trained it ("laps", "ensemble", …).
    #[getter]
    fn method(&self) -> String {
        self.method.clone()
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

/// The fixed per-feature scaling our learners apply to observation `observation` ("paper",
/// "lookahead" or "track") before their nets see it (`features::Normalisation::for_features`):
/// `(offset, scale)`, each one value per feature; the net sees `(obs − offset) · scale`.
#[pyfunction]
fn observation_normalisation(observation: &str) -> PyResult<(Vec<f32>, Vec<f32>)> {
    let set = observation.parse::<FeatureSet>().map_err(value_error)?;
    let n = Normalisation::for_features(set);
    Ok((n.offset, n.scale))
}

/// The settings of `racer train --method METHOD` (`TrainConfig::preset`) that shape what a
/// learner sees around the env, and its nets: a dict of action_repeat, stall_ticks (None when
/// off), stall_penalty (what a stall pays), reward_scale, warmup_steps (env ticks before the
/// first update), lap_is_terminal, grass_terminates, max_steps, features, actor_hidden,
/// critic_state_hidden and critic_joint_hidden; and how `racer train` keeps the best agent of
/// the method's recipe: keep_best_every (episodes between validations, None when the recipe keeps
/// the last agent), validation_tracks and validation_seed (its first track).
#[pyfunction]
fn preset<'py>(py: Python<'py>, method: &str) -> PyResult<Bound<'py, PyDict>> {
    let cfg = TrainConfig::preset(method.parse::<Method>().map_err(value_error)?);
    let d = PyDict::new(py);
    d.set_item("action_repeat", cfg.action_repeat)?;
    d.set_item("stall_ticks", cfg.stall_ticks)?;
    d.set_item("stall_penalty", cfg.stages.progress.crash)?;
    d.set_item("reward_scale", cfg.reward_scale)?;
    d.set_item("warmup_steps", cfg.warmup_steps)?;
    d.set_item("lap_is_terminal", cfg.lap_is_terminal)?;
    d.set_item("grass_terminates", cfg.grass_terminates)?;
    d.set_item("max_steps", cfg.max_steps)?;
    d.set_item("features", cfg.features.name())?;
    d.set_item("actor_hidden", cfg.policy.net.actor_hidden.clone())?;
    d.set_item("critic_state_hidden", cfg.policy.net.critic_state_hidden.clone())?;
    d.set_item("critic_joint_hidden", cfg.policy.net.critic_joint_hidden.clone())?;
    d.set_item("keep_best_every", cfg.method.recipe_keep_best())?;
    // `racer train --validate-episodes`'s default, a constant of the CLI binary the binding cannot
    // import; python/tests checks it against `racer train --help`.
    d.set_item("validation_tracks", 20)?;
    d.set_item("validation_seed", DEFAULT_VALIDATION_SEED)?;
    Ok(d)
}

#[pymodule]
fn _ensemble_racer(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Envs>()?;
    m.add_class::<Driver>()?;
    m.add_function(wrap_pyfunction!(env_action, m)?)?;
    m.add_function(wrap_pyfunction!(observation_normalisation, m)?)?;
    m.add_function(wrap_pyfunction!(preset, m)?)?;
    // The test set (`racer eval --test-set`), `(first track seed, tracks)`: the tracks the
    // published numbers are measured on.
    m.add("TEST_SET", (TEST_SET.seed_start, TEST_SET.episodes))?;
    // The largest seed (2^53 − 1), the library's: `reset` refuses larger ones.
    m.add("MAX_SEED", MAX_SEED)?;
    // The shape of a pixel observation, rows × columns × RGB.
    m.add("FRAME_SHAPE", (STATE_H, STATE_W, 3))?;
    Ok(())
}
