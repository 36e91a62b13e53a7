"""ensemble-racer's CarRacing environment for Python, written in Rust.

``gymnasium.make("EnsembleRacer-v0")`` is CarRacing with the paper's 7 sensors as the
observation (``observation="lookahead"`` or ``"track"`` adds the centre line ahead);
``"EnsembleRacerPixels-v0"`` gives 96 × 96 × 3 pictures. ``reset(seed=S)`` drives the track
``racer track --seed S`` describes. ``RacerVecEnv`` steps N environments in one call, and
``load_agent`` drives a car with an agent file trained by ``racer train`` or the playground,
through the Rust policy ``racer eval`` drives with (every kind of agent, the CNN included, with
the file's action repeat and speed cap).
"""

import os

import gymnasium
import numpy as np
from gymnasium import spaces

from ._ensemble_racer import FRAME_SHAPE, MAX_SEED, TEST_SET, Driver, Envs, observation_normalisation, preset
from ._ensemble_racer import env_action as _env_action

__all__ = ["Envs", "RacerEnv", "RacerVecEnv", "Agent", "load_agent", "env_action", "observation_normalisation",
           "preset", "MAX_SEED", "TEST_SET"]

_ACTIONS = spaces.Box(
    low=np.array([-1.0, 0.0, 0.0]), high=np.array([1.0, 1.0, 1.0]), dtype=np.float64
)


def _observation_space(envs, num_cars):
    if envs.obs_len == int(np.prod(FRAME_SHAPE)):
        shape = tuple(FRAME_SHAPE)
        one = spaces.Box(0, 255, shape=shape, dtype=np.uint8)
    else:
        shape = (envs.obs_len,)
        one = spaces.Box(-np.inf, np.inf, shape=shape, dtype=np.float32)
    if num_cars == 1:
        return one
    return spaces.Box(
        np.broadcast_to(one.low, (num_cars,) + shape),
        np.broadcast_to(one.high, (num_cars,) + shape),
        dtype=one.dtype,
    )


def _action_space(num_cars):
    if num_cars == 1:
        return _ACTIONS
    return spaces.Box(
        np.tile(_ACTIONS.low, (num_cars, 1)), np.tile(_ACTIONS.high, (num_cars, 1)), dtype=np.float64
    )


class RacerEnv(gymnasium.Env):
    """One CarRacing environment.

    Options: ``observation`` ("paper", "lookahead", "track" or "pixels"), ``reward`` ("gym",
    or the paper's stage rewards "f1" and "f2"), ``speed_cap`` (m/s: the gas is cut above it),
    ``num_cars`` (1–8 on one track; observations, actions and rewards then carry a car axis),
    ``grass_terminates`` (the paper's rule) and ``max_steps`` (the time limit, 1000).
    An episode is *terminated* when a car finished the lap, left the playfield or (with
    ``grass_terminates``) touched the grass, and *truncated* at ``max_steps``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, observation="paper", reward="gym", speed_cap=None, num_cars=1,
                 grass_terminates=False, max_steps=1000, render_mode=None):
        self._envs = Envs(1, num_cars, grass_terminates, max_steps, observation, reward, speed_cap)
        self._num_cars = num_cars
        self.render_mode = render_mode
        self.observation_space = _observation_space(self._envs, num_cars)
        self.action_space = _action_space(num_cars)
        self._last = None

    def _one(self, obs):
        return obs[0] if self._num_cars == 1 else obs

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        track = seed if seed is not None else int(self.np_random.integers(0, MAX_SEED + 1))
        obs = self._one(self._envs.reset(0, track))
        self._last = obs
        return obs, {"track_seed": track, **self._envs.track(0)}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(1, self._num_cars, 3)
        obs, rewards, terminated, truncated = self._envs.step(a)
        obs = self._one(obs[0])
        reward = float(rewards[0, 0]) if self._num_cars == 1 else rewards[0]
        self._last = obs
        return obs, reward, bool(terminated[0]), bool(truncated[0]), {
            "termination": self._envs.termination(0)
        }

    def render(self):
        if self.render_mode == "rgb_array" and self._last is not None and self._last.dtype == np.uint8:
            return self._last if self._num_cars == 1 else self._last[0]
        return None


class RacerVecEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` environments stepped by one call into Rust, resetting each as its episode
    ends (the next ``step`` after the end starts a new track, as gymnasium's next-step autoreset
    does). Single car; the options are RacerEnv's."""

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs, observation="paper", reward="gym", speed_cap=None,
                 grass_terminates=False, max_steps=1000):
        self._envs = Envs(num_envs, 1, grass_terminates, max_steps, observation, reward, speed_cap)
        self.num_envs = num_envs
        self.single_observation_space = _observation_space(self._envs, 1)
        self.single_action_space = _ACTIONS
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(_ACTIONS, num_envs)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._rng = np.random.default_rng()

    def reset(self, *, seed=None, options=None):
        self._rng = np.random.default_rng(seed)
        seeds = [seed + i for i in range(self.num_envs)] if seed is not None else \
            [int(s) for s in self._rng.integers(0, MAX_SEED + 1, self.num_envs)]
        obs = np.stack([self._envs.reset(i, s)[0] for i, s in enumerate(seeds)])
        self._ended[:] = False
        return obs, {"track_seed": np.array(seeds)}

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 1, 3)
        restart = self._ended.copy()
        for i in np.flatnonzero(restart):
            self._envs.reset(int(i), int(self._rng.integers(0, MAX_SEED + 1)))
        obs, rewards, terminated, truncated = self._envs.step(a, restart.tolist())
        obs, rewards = obs[:, 0], rewards[:, 0]
        self._ended = terminated | truncated
        return obs, rewards, terminated, truncated, {}


class Agent:
    """An agent file's policy as ``racer eval`` runs it, in Rust: any kind of agent, with its
    action repeat and speed cap. It reads the state of the env it drives (a ``RacerEnv`` or a
    wrapper of one), so a CNN agent sees its own rendered view whatever the env observes."""

    def __init__(self, path):
        # Read and checked in Rust, by the library's reader: anything wrong is a ValueError.
        self._driver = Driver(os.fspath(path))
        self.features = self._driver.features
        self.method = self._driver.method

    def act(self, env, car=0):
        """The action ``[steer, gas, brake]`` for car ``car`` of ``env`` in its current state."""
        action, _ = self._driver.act(env.unwrapped._envs, 0, car)
        return np.array(action)

    def outputs(self, env, car=0):
        """The actor's two raw outputs in [−1, 1] for car ``car`` of ``env``."""
        return np.array(self._driver.act(env.unwrapped._envs, 0, car)[1], np.float32)


def env_action(outputs):
    """An actor's two outputs (steer, and one gas > 0 / brake < 0 axis), clipped to [−1, 1], as
    the env action ``[steer, gas, brake]``: how every agent of ours drives (mapped in Rust)."""
    steer, axis = (float(v) for v in outputs)
    return np.array(_env_action([steer, axis]))


def load_agent(path):
    """Reads an agent file (``racer train --out``, ``www/agents/*.json``) as an :class:`Agent`."""
    return Agent(path)


gymnasium.register(id="EnsembleRacer-v0", entry_point="ensemble_racer:RacerEnv", max_episode_steps=None)
gymnasium.register(
    id="EnsembleRacerPixels-v0", entry_point="ensemble_racer:RacerEnv", kwargs={"observation": "pixels"}
)
