"""Steps per second from Python: ensemble-racer's environments against gymnasium's own
CarRacing-v3 (Box2D, which renders its 96 × 96 × 3 state on every step), one thread, one run.
Random actions (the same stream for every env), resets included. Prints one JSON object, with
the machine it ran on; with an output file, writes it there too (`make bench-python` keeps it in
docs/bench/, where the README's Python speeds come from).

    python python/bench.py [seconds] [output file]"""

import json
import sys
import time

import gymnasium
import numpy as np

import ensemble_racer
from machine import machine


def rate(env, seconds, vector=1):
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    low, high = env.action_space.low, env.action_space.high
    steps, start = 0, time.perf_counter()
    episode = 1
    while True:
        for _ in range(100):
            action = rng.uniform(low, high)
            _, _, terminated, truncated, _ = env.step(action)
            steps += vector
            if vector == 1 and (terminated or truncated):
                env.reset(seed=episode)
                episode += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed


def main(seconds=5.0, output=None):
    gym = gymnasium.make("CarRacing-v3").unwrapped
    result = {
        "gymnasium_car_racing_v3_steps_per_s": rate(gym, seconds),
        "sensors_steps_per_s": rate(ensemble_racer.RacerEnv(), seconds),
        "pixels_steps_per_s": rate(ensemble_racer.RacerEnv(observation="pixels"), seconds),
        "sensors_vector_64_steps_per_s": rate(ensemble_racer.RacerVecEnv(64), seconds, vector=64),
    }
    ref = result["gymnasium_car_racing_v3_steps_per_s"]
    for key in ("sensors", "pixels", "sensors_vector_64"):
        result[f"{key}_ratio"] = result[f"{key}_steps_per_s"] / ref
    result.update(seconds=seconds, machine={**machine(), "gymnasium": gymnasium.__version__, "numpy": np.__version__})
    line = json.dumps(result)
    print(line)
    if output:
        with open(output, "w") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 5.0, sys.argv[2] if len(sys.argv) > 2 else None)
