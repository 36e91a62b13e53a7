"""Stable-Baselines3's TD3 on EnsembleRacer-v0, against ensemble-racer's own TD3.

Trains SB3's TD3 the way `racer train --method laps --progress-lap 0` trains ours (the laps recipe
on gym's own reward; docs/results.md, "Stable-Baselines3's TD3 on the same budget") for a budget
of env ticks, then evaluates it as `racer eval --no-grass-termination` does: no noise, no
grass termination, the 1000-tick limit, tracks 0–99, the same metrics. `--agent FILE` runs that
evaluation on an agent file of `racer train` instead, which checks this evaluation against
`racer eval`'s numbers.

    python python/sb3_td3.py --same-budget-as ours.agent.json --seed 0 --out target/sb3/seed0 --json
    python python/sb3_td3.py --agent ours.agent.json --json

Needs the pinned extra (python/requirements-sb3.txt; `make sb3-compare` installs it). What the
two setups still differ in is listed in docs/results.md.
"""

import argparse
import json
import pathlib
import sys
import time

import gymnasium
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import ensemble_racer
from ensemble_racer import env_action

# The laps preset's numbers (TrainConfig::preset(Method::Laps), src/config/preset.rs;
# docs/methods.md).
ACTION_REPEAT = 2  # ticks each decision is held for
STALL_TICKS = 100  # a training episode without a new tile for this long ends as a crash
CRASH_PENALTY = 100.0  # what a stall pays, as gym's crash does
REWARD_SCALE = 0.1  # the reward the critic sees is this × the env's
WARMUP_TICKS = 5000  # env ticks before the first update
# The paper's Table III / IV nets: actor 64; critic 64, 64 on the state, then 64, 32 with the
# action (SB3 concatenates the action at the input, so its critic is 64, 64, 64, 32 on both).
NET_ARCH = {"pi": [64], "qf": [64, 64, 64, 32]}


class LapsTraining(gymnasium.Wrapper):
    """What our trainer does around the env in the laps recipe (src/train/trainer.rs): two actor
    outputs, each decision held for ACTION_REPEAT ticks with the ticks' rewards summed, a stall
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
        for _ in range(ACTION_REPEAT):
            obs, r, terminated, truncated, info = self.env.step(action)
            self._ticks += 1
            self.total_ticks += 1
            self._gym_score += r
            ending = info["termination"]
            if r > 0:
                self._last_new_tile = self._ticks
            elif not (terminated or truncated) and self._ticks - self._last_new_tile >= STALL_TICKS:
                r, terminated, ending = -CRASH_PENALTY, True, "Stalled"
            reward += r
            if terminated or truncated:
                break
        if ending == "AllTilesVisited":
            terminated, truncated = False, True
        info = {"ticks": self.total_ticks}
        if terminated or truncated:
            info["racer_episode"] = {"gym_score": self._gym_score, "length": self._ticks, "termination": ending}
        return obs, reward * REWARD_SCALE, terminated, truncated, info


class TickBudget(BaseCallback):
    """Stops training after `ticks` env ticks (our runs count env steps in ticks) and writes one
    JSON line per episode to `log`, with a progress line on stderr every 50 episodes."""

    def __init__(self, ticks, log):
        super().__init__()
        self.ticks, self.log, self.episodes, self.start = ticks, log, 0, time.perf_counter()

    def _on_step(self):
        info = self.locals["infos"][0]
        if "racer_episode" in info:
            self.episodes += 1
            self.log.write(json.dumps({"episode": self.episodes, "ticks": info["ticks"], **info["racer_episode"]}) + "\n")
            if self.episodes % 50 == 0:
                rate = info["ticks"] / (time.perf_counter() - self.start)
                print(f"episode {self.episodes}: {info['ticks']} ticks, gym score "
                      f"{info['racer_episode']['gym_score']:.1f}, {rate:.0f} ticks/s", file=sys.stderr)
        return info["ticks"] < self.ticks


def train(ticks, seed, out):
    """SB3's TD3 with the laps preset's hyper-parameters where SB3 has them; returns the model,
    the observation normaliser and a summary of the run."""
    venv = DummyVecEnv([lambda: LapsTraining(gymnasium.make(
        "EnsembleRacer-v0", observation="track", reward="gym", grass_terminates=True))])
    # Ours scales each feature by fixed factors (features::Normalisation); SB3's tool is running
    # statistics. Rewards are left alone: LapsTraining scales them as ours does.
    venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
    model = TD3(
        "MlpPolicy", venv, seed=seed, device="cpu",
        learning_rate=3e-4, batch_size=128, tau=0.005, gamma=0.99, buffer_size=1_000_000,
        learning_starts=WARMUP_TICKS // ACTION_REPEAT, train_freq=1, gradient_steps=1,
        policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5,
        action_noise=OrnsteinUhlenbeckActionNoise(np.zeros(2), 0.1 * np.ones(2), theta=0.15, dt=1.0),
        policy_kwargs={"net_arch": NET_ARCH},
    )
    start, cpu_start = time.perf_counter(), time.process_time()
    with open(out / "train.log.jsonl", "w") as log:
        budget = TickBudget(ticks, log)
        model.learn(total_timesteps=ticks, callback=budget)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    model.save(out / "td3.zip")
    venv.save(out / "vecnormalize.pkl")
    venv.training = False
    ticks_done = venv.get_attr("total_ticks")[0]
    summary = {"env_steps": ticks_done, "decisions": model.num_timesteps, "updates": model._n_updates,
               "training_episodes": budget.episodes, "wall_time_s": wall, "cpu_time_s": cpu}
    return model, venv, summary


def evaluate(act, episodes, first_seed):
    """`racer eval --no-grass-termination`'s episodes and metrics (src/agent/eval.rs): `act(obs,
    env, tick)` gives the env action of every tick."""
    env = gymnasium.make("EnsembleRacer-v0", observation="track", grass_terminates=False)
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
            "laps_completed": mean("lap_completed"), "episodes": episodes, "terminations": terminations}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ticks", type=int, help="training budget, env ticks (racer's env steps)")
    p.add_argument("--same-budget-as", metavar="AGENT",
                   help="train for the env steps this agent file of racer train was trained for")
    p.add_argument("--seed", type=int, default=0, help="seeds SB3 (nets, noise, sampling) and the training tracks")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("target/sb3/seed0"),
                   help="where td3.zip, vecnormalize.pkl, train.log.jsonl and eval.json go")
    p.add_argument("--agent", help="evaluate this agent file of racer train instead of training")
    p.add_argument("--episodes", type=int, default=100, help="evaluation tracks")
    p.add_argument("--eval-seed", type=int, default=0, help="seed of the first evaluation track")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    args = p.parse_args()
    # One core per run: the machine's other core belongs to the other side of the comparison.
    torch.set_num_threads(1)

    if args.agent:
        # Our agent drives as `racer eval` drives it: its action repeat and cap are the Rust policy's.
        agent = ensemble_racer.load_agent(args.agent)
        result = {"agent": args.agent, **evaluate(lambda _obs, env, _tick: agent.act(env), args.episodes, args.eval_seed)}
    else:
        if args.same_budget_as:
            with open(args.same_budget_as) as f:
                args.ticks = json.load(f)["summary"]["steps"]
        if not args.ticks:
            p.error("give the budget: --ticks N or --same-budget-as AGENT")
        args.out.mkdir(parents=True, exist_ok=True)
        model, venv, summary = train(args.ticks, args.seed, args.out)
        decide = lambda obs: model.predict(venv.normalize_obs(obs), deterministic=True)[0]
        held = {}

        def act(obs, _env, tick):
            # SB3's decision, held for ACTION_REPEAT ticks as in its training.
            if tick % ACTION_REPEAT == 0:
                held["action"] = env_action(decide(obs))
            return held["action"]

        result = {"seed": args.seed, **summary, **evaluate(act, args.episodes, args.eval_seed)}
        (args.out / "eval.json").write_text(json.dumps(result, indent=1) + "\n")

    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")


if __name__ == "__main__":
    main()
