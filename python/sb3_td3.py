"""Stable-Baselines3's TD3 on EnsembleRacer-v0, against ensemble-racer's own TD3.

Trains SB3's TD3 with RL-Baselines3-Zoo's published TD3 hyper-parameters for
LunarLanderContinuous-v3 (ZOO below; our nets' sizes instead of the zoo's [400, 300]) on the task
`racer train --method laps --progress-lap 0` trains ours on (the laps recipe's wrapper around the
env, gym's own reward; docs/results.md, "Stable-Baselines3's TD3 against ours") for a budget of
env ticks, then evaluates it as `racer eval --test-set --no-grass-termination` does: no noise, no
grass termination, the 1000-tick limit, the test set's tracks, the same metrics. `--agent FILE`
runs that evaluation on an agent file of `racer train` instead, which checks this evaluation
against `racer eval`'s numbers.

    python python/sb3_td3.py --same-budget-as ours.log.jsonl --seed 0 --out docs/bench/sb3/seed0 --json
    python python/sb3_td3.py --agent ours.agent.json --json

Needs the pinned extra (python/requirements-sb3.txt; `make sb3-compare` installs it). What the
two setups still differ in is listed in docs/results.md.
"""

import argparse
import copy
import inspect
import json
import os
import pathlib
import platform
import sys
import time

import gymnasium
import numpy as np
import stable_baselines3
import torch
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv

import ensemble_racer
from ensemble_racer import env_action

# What the laps recipe does around the env and its nets, read from the Rust preset
# (`TrainConfig::preset(Method::Laps)`, src/config/preset.rs): action repeat, stall limit and
# penalty, reward scale, the lap end as a truncation, the observation and the layer widths.
LAPS = ensemble_racer.preset("laps")
# The test set (`racer eval --test-set`): first track seed, tracks.
TEST_SEED, TEST_TRACKS = ensemble_racer.TEST_SET

# RL-Baselines3-Zoo, hyperparams/td3.yml, "LunarLanderContinuous-v3" (commit 22e3ff2450fd of
# github.com/DLR-RM/rl-baselines3-zoo), every entry but `n_timesteps` (the budget is ours) and
# `policy_kwargs: dict(net_arch=[400, 300])` (NET_ARCH instead). `learning_starts` counts
# decisions (SB3's env steps): random actions, no updates. What the zoo does not set is SB3's
# own default (read from TD3's signature into the run's config).
ZOO = {
    "policy": "MlpPolicy",
    "gamma": 0.98,
    "buffer_size": 200_000,
    "learning_starts": 10_000,
    "noise_type": "normal",
    "noise_std": 0.1,
    "gradient_steps": 1,
    "train_freq": 1,
    "learning_rate": 1e-3,
}
ZOO_NET_ARCH = [400, 300]
# Our nets (Tables III and IV): the actor's hidden layers; the critic's state layers, then its
# layers with the action. SB3 concatenates the action at the critic's input, so its critic has
# all of them after the concatenation.
NET_ARCH = {"pi": list(LAPS["actor_hidden"]),
            "qf": list(LAPS["critic_state_hidden"]) + list(LAPS["critic_joint_hidden"])}


class FixedScaling(gymnasium.ObservationWrapper):
    """Our learners' fixed per-feature scaling (`features::Normalisation::for_features`, from the
    binding): the net sees (obs − offset) · scale, the same numbers ours sees."""

    def __init__(self, env, observation):
        super().__init__(env)
        offset, scale = ensemble_racer.observation_normalisation(observation)
        self.offset, self.scale = np.array(offset, np.float32), np.array(scale, np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=self.offset.shape, dtype=np.float32)

    def observation(self, observation):
        return ((observation - self.offset) * self.scale).astype(np.float32)


class LapsTraining(gymnasium.Wrapper):
    """What our trainer does around the env in the laps recipe (src/train/trainer.rs): two actor
    outputs, each decision held for `action_repeat` ticks with the ticks' rewards summed, a stall
    ended as a crash, a finished lap that is not a terminal state for the critic (the episode
    still ends, as a truncation), and the reward scaled. A tick visited a new tile exactly when
    gym's reward is positive (1000/N − 0.1 > 0), which is how the stall limit is counted."""

    def __init__(self, env):
        super().__init__(env)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.total_ticks = 0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._ticks, self._last_new_tile, self._gym_score = 0, 0, 0.0
        return obs, info

    def step(self, outputs):
        action, reward = env_action(outputs), 0.0
        for _ in range(LAPS["action_repeat"]):
            obs, r, terminated, truncated, info = self.env.step(action)
            self._ticks += 1
            self.total_ticks += 1
            self._gym_score += r
            ending = info["termination"]
            if r > 0:
                self._last_new_tile = self._ticks
            elif (not (terminated or truncated) and LAPS["stall_ticks"] is not None
                  and self._ticks - self._last_new_tile >= LAPS["stall_ticks"]):
                r, terminated, ending = -LAPS["stall_penalty"], True, "Stalled"
            reward += r
            if terminated or truncated:
                break
        if ending == "AllTilesVisited" and not LAPS["lap_is_terminal"]:
            terminated, truncated = False, True
        info = {"ticks": self.total_ticks}
        if terminated or truncated:
            info["racer_episode"] = {"gym_score": self._gym_score, "length": self._ticks, "termination": ending}
        return obs, reward * LAPS["reward_scale"], terminated, truncated, info


class TickBudget(BaseCallback):
    """Stops training after `ticks` env ticks (our runs count env steps in ticks), writes one JSON
    line per episode to `log` (and one per validation), with a progress line on stderr every 50
    episodes, and keeps the best agent as `racer train --keep-best` does for the laps recipe
    (src/train/checkpoint.rs): every `keep_best_every` episodes and when training ends, the actor
    as it is drives the validation tracks without noise and the highest mean gym score so far is
    kept (ties keep the earlier)."""

    def __init__(self, ticks, log):
        super().__init__()
        self.ticks, self.log, self.episodes, self.start = ticks, log, 0, time.perf_counter()
        self.best, self.best_actor, self.validations = None, None, []

    def validate(self):
        if self.validations and self.validations[-1]["episodes"] == self.episodes:
            return
        v = evaluate(policy_act(self.model), LAPS["validation_tracks"], LAPS["validation_seed"])
        point = {"episodes": self.episodes, "ticks": self.ticks_done, "gym_score": v["avg_gym_score"],
                 "laps_completed": v["laps_completed"]}
        self.validations.append(point)
        self.log.write(json.dumps({"validation": point}) + "\n")
        if self.best is None or point["gym_score"] > self.best["gym_score"]:
            self.best, self.best_actor = point, copy.deepcopy(self.model.policy.actor.state_dict())

    def _on_step(self):
        info = self.locals["infos"][0]
        self.ticks_done = info["ticks"]
        if "racer_episode" in info:
            self.episodes += 1
            self.log.write(json.dumps({"episode": self.episodes, "ticks": info["ticks"], **info["racer_episode"]}) + "\n")
            if self.episodes % 50 == 0:
                rate = info["ticks"] / (time.perf_counter() - self.start)
                print(f"episode {self.episodes}: {info['ticks']} ticks, gym score "
                      f"{info['racer_episode']['gym_score']:.1f}, {rate:.0f} ticks/s", file=sys.stderr)
            if LAPS["keep_best_every"] and self.episodes % LAPS["keep_best_every"] == 0:
                self.validate()
        if info["ticks"] >= self.ticks:
            if LAPS["keep_best_every"]:
                self.validate()
            return False
        return True


def policy_act(model):
    """`act` for `evaluate`: SB3's deterministic decision on the scaled observation, held for
    action_repeat ticks as in training."""
    offset, scale = (np.array(v, np.float32) for v in ensemble_racer.observation_normalisation(LAPS["features"]))
    held = {}

    def act(obs, _env, tick):
        if tick % LAPS["action_repeat"] == 0:
            scaled = ((obs - offset) * scale).astype(np.float32)
            held["action"] = env_action(model.predict(scaled, deterministic=True)[0])
        return held["action"]

    return act


def sb3_settings():
    """Every TD3 argument the run uses: the zoo's, our nets, and SB3's defaults for the rest."""
    defaults = {name: p.default for name, p in inspect.signature(TD3.__init__).parameters.items()
                if name in ("batch_size", "tau", "policy_delay", "target_policy_noise", "target_noise_clip")}
    zoo = {k: v for k, v in ZOO.items() if k not in ("policy", "noise_type", "noise_std")}
    return {**defaults, **zoo}


def machine():
    """The CPU the run was timed on: model, logical cores, whether it has AVX-512 (its flags)."""
    model, flags = platform.processor(), []
    try:
        with open("/proc/cpuinfo") as f:
            info = dict(line.split(":", 1) for line in f.read().split("\n\n")[0].splitlines() if ":" in line)
        info = {k.strip(): v.strip() for k, v in info.items()}
        model, flags = info.get("model name", model), info.get("flags", "").split()
    except OSError:
        pass
    avx512 = sorted(f for f in flags if f.startswith("avx512"))
    return {"cpu": model, "logical_cores": os.cpu_count(), "avx2": "avx2" in flags, "avx512": bool(avx512),
            "avx512_flags": avx512, "torch_threads": torch.get_num_threads()}


def train(ticks, seed, out, model_path):
    """SB3's TD3 with the zoo's hyper-parameters and our nets; returns the model and a summary of
    the run, with every setting it used."""
    venv = DummyVecEnv([lambda: LapsTraining(FixedScaling(gymnasium.make(
        "EnsembleRacer-v0", observation=LAPS["features"], reward="gym",
        grass_terminates=LAPS["grass_terminates"], max_steps=LAPS["max_steps"]), LAPS["features"]))])
    settings = sb3_settings()
    noise = NormalActionNoise(np.zeros(2), ZOO["noise_std"] * np.ones(2))
    model = TD3(ZOO["policy"], venv, seed=seed, device="cpu", action_noise=noise,
                policy_kwargs={"net_arch": NET_ARCH}, **settings)
    start, cpu_start = time.perf_counter(), time.process_time()
    with open(out / "train.log.jsonl", "w") as log:
        budget = TickBudget(ticks, log)
        model.learn(total_timesteps=ticks, callback=budget)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    if budget.best_actor is not None:
        model.policy.actor.load_state_dict(budget.best_actor)
    if model_path:
        model.save(model_path)
    config = {
        "source": "rl-baselines3-zoo hyperparams/td3.yml, LunarLanderContinuous-v3 (commit 22e3ff2450fd)",
        "zoo": {**ZOO, "policy_kwargs": {"net_arch": ZOO_NET_ARCH}},
        "td3": {**settings, "action_noise": f"normal, std {ZOO['noise_std']}", "policy_kwargs": {"net_arch": NET_ARCH}},
        "wrapper": {k: LAPS[k] for k in ("action_repeat", "stall_ticks", "stall_penalty", "reward_scale",
                                          "lap_is_terminal", "grass_terminates", "max_steps", "features")},
        "keep_best": {k: LAPS[k] for k in ("keep_best_every", "validation_tracks", "validation_seed")},
        "observation_scaling": "features::Normalisation::for_features (fixed offset and scale)",
        "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
                     "gymnasium": gymnasium.__version__, "numpy": np.__version__, "python": platform.python_version()},
    }
    ticks_done = venv.get_attr("total_ticks")[0]
    summary = {"budget_ticks": ticks, "env_steps": ticks_done, "decisions": model.num_timesteps,
               "updates": model._n_updates, "training_episodes": budget.episodes, "wall_time_s": wall,
               "cpu_time_s": cpu, "kept": budget.best, "validations": len(budget.validations),
               "machine": machine(), "config": config}
    return model, summary


def evaluate(act, episodes, first_seed):
    """`racer eval --no-grass-termination`'s episodes and metrics (src/agent/eval.rs): `act(obs,
    env, tick)` gives the env action of every tick from the raw observation."""
    env = gymnasium.make("EnsembleRacer-v0", observation=LAPS["features"], grass_terminates=False)
    per_episode = []
    for seed in range(first_seed, first_seed + episodes):
        obs, _ = env.reset(seed=seed)
        ticks, score, speed, done = 0, 0.0, 0.0, False
        while not done:
            action = act(obs, env, ticks)
            obs, r, terminated, truncated, info = env.step(action)
            ticks, score, speed = ticks + 1, score + r, speed + float(obs[6])  # obs[6]: speed, m/s
            done = terminated or truncated
        per_episode.append({"seed": seed, "length": ticks, "gym_score": score, "mean_speed": speed / ticks,
                            "lap_completed": info["termination"] == "AllTilesVisited",
                            "termination": info["termination"]})
    mean = lambda key: float(np.mean([e[key] for e in per_episode]))
    terminations = {}
    for e in per_episode:
        terminations[e["termination"]] = terminations.get(e["termination"], 0) + 1
    return {"avg_length": mean("length"), "avg_speed": mean("mean_speed"), "avg_gym_score": mean("gym_score"),
            "laps_completed": mean("lap_completed"), "episodes": episodes, "seed_start": first_seed,
            "terminations": terminations}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ticks", type=int, help="training budget, env ticks (racer's env steps)")
    p.add_argument("--same-budget-as", metavar="LOG",
                   help="train for the env steps of the run that wrote this `racer train --log` file (its last "
                        "episode's total_steps; an agent file kept by --keep-best may come from earlier)")
    p.add_argument("--seed", type=int, default=0, help="seeds SB3 (nets, noise, sampling) and the training tracks")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("target/sb3/seed0"),
                   help="where train.log.jsonl and eval.json (with the run's settings) go")
    p.add_argument("--save-model", type=pathlib.Path, metavar="ZIP", help="also save SB3's model here")
    p.add_argument("--agent", help="evaluate this agent file of racer train instead of training")
    p.add_argument("--episodes", type=int, default=TEST_TRACKS, help="evaluation tracks (the test set's)")
    p.add_argument("--eval-seed", type=int, default=TEST_SEED,
                   help="seed of the first evaluation track (the test set's)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    args = p.parse_args()
    # One core per run: the machine's other core belongs to other work.
    torch.set_num_threads(1)

    if args.agent:
        # Our agent drives as `racer eval` drives it: its action repeat and cap are the Rust policy's.
        agent = ensemble_racer.load_agent(args.agent)
        result = {"agent": args.agent, **evaluate(lambda _obs, env, _tick: agent.act(env), args.episodes, args.eval_seed)}
    else:
        if args.same_budget_as:
            with open(args.same_budget_as) as f:
                episodes = [line for line in map(json.loads, f) if "episode" in line]
            args.ticks = episodes[-1]["total_steps"]
        if not args.ticks:
            p.error("give the budget: --ticks N or --same-budget-as LOG")
        args.out.mkdir(parents=True, exist_ok=True)
        model, summary = train(args.ticks, args.seed, args.out, args.save_model)
        start = time.perf_counter()
        evaluation = evaluate(policy_act(model), args.episodes, args.eval_seed)
        result = {"seed": args.seed, **summary, **evaluation, "eval_wall_time_s": time.perf_counter() - start}
        (args.out / "eval.json").write_text(json.dumps(result, indent=1) + "\n")

    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")


if __name__ == "__main__":
    main()
