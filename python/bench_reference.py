"""The learner and the env against their references, in one run, on one thread.

Ours: `racer bench learn --json` (DDPG and the 5-member ensemble, batch 64, batches sampled from a
replay buffer of 10,000 random transitions) and `racer bench env --json` (random actions, resets
included). The references, measured between them in the same rounds:

- PyTorch on the same nets: the layer sizes, learning rates, γ, τ and batch are read from the
  committed agent files of those methods (docs/runs/sensor-seed0.agent.json and
  docs/runs/ensemble-seed0.agent.json), so the two sides train the same shapes. An update is
  what ours does: sample a batch, one critic step, one actor step, the soft target updates; the
  ensemble updates its members one after another on one batch, each critic seeing every
  member's action (MADDPG-style, docs/methods.md).
- gymnasium's CarRacing-v3 (Box2D) physics only (its `_render` replaced by a no-op, so a step is
  the car, the world and the reward), against our sensor env; and as it ships, rendering its
  96×96 state on every step, against our pixel env.

Prints one JSON object with every round, the medians, the ratios and the machine; with an output
file writes it there too (`make bench-reference` keeps it in docs/bench/).

    python python/bench_reference.py [seconds] [rounds] [output file]
"""

import json
import os
import subprocess
import sys
import time

import gymnasium
import numpy as np
import torch
from torch import nn

from machine import machine

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RACER = os.path.join(ROOT, "target", "release", "racer")
REPLAY = 10_000  # transitions in the replay buffer (src/bench/learn.rs's REPLAY_FILL)
WARMUP = 20  # untimed updates first


def layers(spec):
    """(in, out, activation) of each layer of a weights object of an agent file."""
    return [(l["in_dim"], l["out_dim"], l["activation"]) for l in spec["layers"]]


def mlp(shape):
    act = {"Relu": nn.ReLU, "Tanh": nn.Tanh, "Identity": nn.Identity}
    mods = []
    for fan_in, fan_out, a in shape:
        mods += [nn.Linear(fan_in, fan_out), act[a]()]
    return nn.Sequential(*mods)


class Critic(nn.Module):
    """Table IV: state layers, then the action joined to their output, then the joint layers."""

    def __init__(self, shape):
        super().__init__()
        join = next(i for i in range(1, len(shape)) if shape[i][0] != shape[i - 1][1])
        self.state, self.joint = mlp(shape[:join]), mlp(shape[join:])

    def forward(self, s, a):
        return self.joint(torch.cat([self.state(s), a], dim=1))


class Learner:
    """One actor-critic pair with targets and Adam, as the agent file's config sets them."""

    def __init__(self, actor_shape, critic_shape, net):
        self.actor, self.critic = mlp(actor_shape), Critic(critic_shape)
        self.actor_t, self.critic_t = mlp(actor_shape), Critic(critic_shape)
        self.actor_t.load_state_dict(self.actor.state_dict())
        self.critic_t.load_state_dict(self.critic.state_dict())
        self.opt_a = torch.optim.Adam(self.actor.parameters(), lr=net["actor_lr"])
        self.opt_c = torch.optim.Adam(self.critic.parameters(), lr=net["critic_lr"])
        self.pairs = [(list(t.parameters()), list(n.parameters()))
                      for t, n in ((self.actor_t, self.actor), (self.critic_t, self.critic))]

    def step(self, opt, loss):
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    def soft_update(self, tau):
        with torch.no_grad():
            for target, net in self.pairs:
                torch._foreach_lerp_(target, net, tau)


def replay(state_dim, action_dim, gen):
    u = lambda *shape: torch.rand(*shape, generator=gen) * 2 - 1
    return u(REPLAY, state_dim), u(REPLAY, action_dim), u(REPLAY, 1), u(REPLAY, state_dim), torch.zeros(REPLAY, 1)


def ddpg(agent):
    """A DDPG update of the agent file's nets, as a closure."""
    w, net = agent["weights"], agent["config"]["policy"]["net"]
    learner = Learner(layers(w["actor"]["net"]), layers(w["critic"]["net"]), net)
    gen = torch.Generator().manual_seed(0)
    s, a, r, s2, d = replay(w["actor"]["net"]["layers"][0]["in_dim"], 2, gen)
    gamma, tau, batch = net["gamma"], net["tau"], net["batch_size"]

    def update():
        i = torch.randint(0, REPLAY, (batch,), generator=gen)
        bs, ba, br, bs2, bd = s[i], a[i], r[i], s2[i], d[i]
        with torch.no_grad():
            y = br + gamma * (1 - bd) * learner.critic_t(bs2, learner.actor_t(bs2))
        learner.step(learner.opt_c, ((learner.critic(bs, ba) - y) ** 2).mean())
        learner.step(learner.opt_a, -learner.critic(bs, learner.actor(bs)).mean())
        learner.soft_update(tau)

    return update


def ensemble(agent):
    """An update of the agent file's K-member ensemble, as a closure."""
    w, net = agent["weights"], agent["config"]["policy"]["net"]
    members = [Learner(layers(m["actor"]["net"]), layers(m["critics"][0]["net"]), net) for m in w["members"]]
    k = len(members)
    gen = torch.Generator().manual_seed(0)
    s, a, r, s2, d = replay(w["state_dim"], 2 * k, gen)
    gamma, tau, batch = net["gamma"], net["tau"], net["batch_size"]

    def update():
        i = torch.randint(0, REPLAY, (batch,), generator=gen)
        bs, ba, br, bs2, bd = s[i], a[i], r[i], s2[i], d[i]
        with torch.no_grad():
            a2 = torch.cat([m.actor_t(bs2) for m in members], dim=1)
        for j, m in enumerate(members):
            with torch.no_grad():
                y = br + gamma * (1 - bd) * m.critic_t(bs2, a2)
            m.step(m.opt_c, ((m.critic(bs, ba) - y) ** 2).mean())
            own = torch.cat([ba[:, : 2 * j], m.actor(bs), ba[:, 2 * j + 2:]], dim=1)
            m.step(m.opt_a, -m.critic(bs, own).mean())
            m.soft_update(tau)

    return update


def updates_per_s(update, seconds):
    for _ in range(WARMUP):
        update()
    n, start = 0, time.perf_counter()
    while True:
        for _ in range(16):
            update()
        n += 16
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return n / elapsed


def gym_steps_per_s(seconds, physics_only):
    env = gymnasium.make("CarRacing-v3", disable_env_checker=True)
    if physics_only:
        env.unwrapped._render = lambda mode: None
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    env.reset(seed=0)
    steps, episode, start = 0, 1, time.perf_counter()
    while True:
        for _ in range(100):
            _, _, terminated, truncated, _ = env.step(rng.uniform(low, high))
            steps += 1
            if terminated or truncated:
                env.reset(seed=episode)
                episode += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed


def racer(what, seconds):
    out = subprocess.run([RACER, "bench", what, "--json", "--seconds", str(seconds)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main(seconds=3.0, rounds=3, output=None):
    torch.set_num_threads(1)
    read = lambda name: json.load(open(os.path.join(ROOT, "docs", "runs", name)))
    ddpg_update, ensemble_update = ddpg(read("sensor-seed0.agent.json")), ensemble(read("ensemble-seed0.agent.json"))
    keys = ["ours_ddpg", "torch_ddpg", "ours_ensemble5", "torch_ensemble5",
            "ours_env_sensor", "gym_physics_only", "ours_env_pixels", "gym_rendering"]
    runs = {key: [] for key in keys}
    for _ in range(rounds):
        learn, env = racer("learn", seconds), racer("env", seconds)
        runs["ours_ddpg"].append(learn["ddpg_updates_per_s"])
        runs["ours_ensemble5"].append(learn["ensemble5_updates_per_s"])
        runs["ours_env_sensor"].append(env["env_sensor_steps_per_s"])
        runs["ours_env_pixels"].append(env["env_pixel_steps_per_s"])
        runs["torch_ddpg"].append(updates_per_s(ddpg_update, seconds))
        runs["torch_ensemble5"].append(updates_per_s(ensemble_update, seconds))
        runs["gym_physics_only"].append(gym_steps_per_s(seconds, physics_only=True))
        runs["gym_rendering"].append(gym_steps_per_s(seconds, physics_only=False))
    medians = {key: float(np.median(values)) for key, values in runs.items()}
    ratios = {
        "ddpg": medians["ours_ddpg"] / medians["torch_ddpg"],
        "ensemble5": medians["ours_ensemble5"] / medians["torch_ensemble5"],
        "env_sensor_vs_physics_only": medians["ours_env_sensor"] / medians["gym_physics_only"],
        "env_pixels_vs_rendering": medians["ours_env_pixels"] / medians["gym_rendering"],
    }
    result = {"seconds": seconds, "rounds": rounds, "runs": runs, "medians": medians, "ratios": ratios,
              "machine": {**machine(), "torch": torch.__version__, "torch_threads": torch.get_num_threads()},
              "native_kernels": learn.get("kernels")}
    line = json.dumps(result)
    print(line)
    if output:
        with open(output, "w") as f:
            f.write(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(float(args[0]) if args else 3.0, int(args[1]) if len(args) > 1 else 3, args[2] if len(args) > 2 else None)
