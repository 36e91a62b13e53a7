"""The Gymnasium environment: gymnasium's own checker, the spaces, terminated vs truncated,
the tracks `racer track` describes, several cars, the vectorised step, and agent files (numpy
and Rust)."""

import json
import os
import pathlib
import subprocess

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ensemble_racer
from ensemble_racer import Envs, RacerEnv, RacerVecEnv, env_action, load_agent

ROOT = pathlib.Path(__file__).resolve().parents[2]


def racer(*args):
    """The native CLI (the build `cargo test` or `cargo build` made)."""
    for build in ("debug", "release"):
        binary = ROOT / "target" / build / "racer"
        if binary.exists():
            return subprocess.run([binary, *args], check=True, capture_output=True, text=True).stdout
    pytest.skip("no racer binary: cargo build --bin racer")


@pytest.mark.parametrize("env_id", ["EnsembleRacer-v0", "EnsembleRacerPixels-v0"])
def test_gymnasiums_checker_passes(env_id):
    check_env(gymnasium.make(env_id).unwrapped, skip_render_check=True)


def test_spaces_are_what_gymnasium_declares_for_each_observation():
    for observation, shape, dtype in [("paper", (7,), np.float32), ("lookahead", (15,), np.float32),
                                      ("track", (34,), np.float32), ("pixels", (96, 96, 3), np.uint8)]:
        env = RacerEnv(observation=observation)
        assert env.observation_space.shape == shape and env.observation_space.dtype == dtype
        obs, _ = env.reset(seed=1)
        assert obs.shape == shape and obs.dtype == dtype
        assert env.observation_space.contains(obs)
    assert RacerEnv().action_space.shape == (3,)
    np.testing.assert_array_equal(RacerEnv().action_space.low, [-1, 0, 0])


def test_reset_with_a_seed_drives_the_track_racer_track_describes():
    for seed in (0, 3, 41):
        _, info = RacerEnv().reset(seed=seed)
        track = json.loads(racer("track", "--seed", str(seed)))
        assert info["tiles"] == track["tiles"]
        assert info["length"] == track["length"]


def test_the_same_seed_and_actions_give_the_same_episode():
    def run():
        env = RacerEnv()
        obs, _ = env.reset(seed=5)
        out = [obs]
        for k in range(200):
            obs, *_ = env.step([np.sin(k / 9), 0.6, 0.0])
            out.append(obs)
        return np.array(out)
    np.testing.assert_array_equal(run(), run())


def test_the_time_limit_truncates_and_the_grass_terminates():
    env = RacerEnv(max_steps=5)
    env.reset(seed=2)
    for _ in range(4):
        assert env.step([0, 0.5, 0])[2:4] == (False, False)
    _, _, terminated, truncated, info = env.step([0, 0.5, 0])
    assert (terminated, truncated, info["termination"]) == (False, True, "TimeLimit")
    env = RacerEnv(grass_terminates=True)
    env.reset(seed=2)
    for _ in range(1000):
        _, reward, terminated, truncated, info = env.step([1.0, 1.0, 0.0])
        if terminated or truncated:
            break
    assert (terminated, truncated, info["termination"]) == (True, False, "Grass")
    assert reward == -100


def test_the_paper_rewards_and_the_speed_cap_are_options():
    def drive(**options):
        env = RacerEnv(**options)
        env.reset(seed=4)
        speeds, rewards = [], []
        for _ in range(80):
            obs, reward, *_ = env.step([0, 1, 0])
            speeds.append(float(obs[6]))
            rewards.append(reward)
        return max(speeds), rewards
    free, gym = drive()
    capped, _ = drive(speed_cap=10.0)
    # The gas is cut above the cap (the car still coasts past it a little).
    assert capped < 20.0 < free, (capped, free)
    _, f1 = drive(reward="f1")
    _, f2 = drive(reward="f2")
    assert f1 != gym and f2 != gym and f1 != f2


def test_several_cars_share_a_track_with_a_car_axis():
    env = RacerEnv(num_cars=3)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (3, 7)
    obs, rewards, *_ = env.step(np.tile([0, 0.5, 0], (3, 1)))
    assert obs.shape == (3, 7) and rewards.shape == (3,)


def test_the_vectorised_step_is_the_single_envs_step_and_resets_ended_envs():
    vec = RacerVecEnv(4, max_steps=30)
    obs, info = vec.reset(seed=10)
    assert obs.shape == (4, 7)
    singles = [RacerEnv(max_steps=30) for _ in range(4)]
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=10 + i)[0], obs[i])
    for k in range(30):
        actions = np.array([[np.cos(k + i), 0.5, 0.0] for i in range(4)])
        obs, rewards, terminated, truncated, _ = vec.step(actions)
        for i, env in enumerate(singles):
            o, r, te, tr, _ = env.step(actions[i])
            np.testing.assert_array_equal(o, obs[i])
            assert r == rewards[i] and te == terminated[i] and tr == truncated[i]
    assert truncated.all()
    obs, rewards, terminated, truncated, _ = vec.step(np.zeros((4, 3)))
    assert not truncated.any() and (rewards == 0).all(), "each ended env starts a new track"


def test_bad_input_is_a_value_error_with_a_message():
    env = RacerEnv()
    env.reset(seed=0)
    for action in ([2.0, 0, 0], [0, np.nan, 0], [0, 0, -1]):
        with pytest.raises(ValueError, match="must be in"):
            env.step(action)
    with pytest.raises(ValueError, match="shape"):
        Envs(2).step(np.zeros((1, 1, 3)))
    for kwargs, match in [({"observation": "radar"}, "feature set"), ({"reward": "fast"}, "reward"),
                          ({"speed_cap": -5.0}, "speed_cap"), ({"num_cars": 0}, "car")]:
        with pytest.raises(ValueError, match=match):
            RacerEnv(**kwargs)


def test_every_argument_has_the_librarys_range():
    for kwargs, match in [({"max_steps": 0}, "max_steps must be a whole number from 1 to 100000"),
                          ({"max_steps": 10**6}, "max_steps"), ({"num_cars": 99}, "car"),
                          ({"reward": "progress"}, r"one of gym, f1, f2")]:
        with pytest.raises(ValueError, match=match):
            RacerEnv(**kwargs)
    env = RacerEnv()
    with pytest.raises(ValueError, match="seed must be a whole number from 0 to 9007199254740991"):
        env.reset(seed=2**53)
    env.reset(seed=2**53 - 1)


def _agent_text(**change):
    agent = json.loads((ROOT / "www" / "agents" / "sensor.json").read_text())
    for path, value in change.items():
        *parents, last = path.split("__")
        at = agent
        for key in parents:
            at = at[int(key)] if isinstance(at, list) else at[key]
        at[last] = value
    return json.dumps(agent)


def test_a_hostile_agent_file_is_a_value_error_naming_what(tmp_path):
    layer = "weights__actor__net__layers__0"
    cases = [
        (_agent_text(version=2), "version 2 is not supported"),
        (_agent_text(**{f"{layer}__bias": [1e300] * 64}), "NaN or infinite"),
        (_agent_text(**{"weights__state_dim": -1}), "invalid value: integer `-1`"),
        (_agent_text(comment="x"), "unknown key 'comment'"),
        (_agent_text().replace('"version": 1', '"version": 1, "version": 1', 1), "duplicate field"),
        ("{\"a\":" * 100000 + "1" + "}" * 100000, "not an ensemble-racer agent"),
        ('{"format": "ensemble-racer-agent", "version": 1}', "missing field"),
        ("", "not an ensemble-racer agent"),
        ("x" * (64 * 2**20 + 1), "longer than"),
    ]
    for i, (text, match) in enumerate(cases):
        path = tmp_path / f"agent{i}.json"
        path.write_text(text)
        with pytest.raises(ValueError, match=match):
            load_agent(path)
    (tmp_path / "bad.json").write_bytes(b"\xff\xfe")
    with pytest.raises(ValueError, match="not UTF-8"):
        load_agent(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="longer than"):
        load_agent("/dev/zero")
    with pytest.raises(ValueError, match="No such file"):
        load_agent(tmp_path / "missing.json")


def _drive(env, act, seed):
    obs, _ = env.reset(seed=seed)
    ticks, score = 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        ticks, score = ticks + 1, score + reward
        if terminated or truncated:
            return ticks, score, info["termination"]


def test_an_agent_file_drives_a_lap_in_python():
    agent = load_agent(ROOT / "www" / "agents" / "laps.json")
    env = RacerEnv(observation=agent.features)
    _, score, termination = _drive(env, lambda _obs: agent.act(env), 0)
    assert termination == "AllTilesVisited"
    assert score > 900, score


def test_env_action_is_the_agents_mapping():
    # One gas/brake axis, clipped: gas or brake, never both.
    np.testing.assert_allclose(env_action([0.3, 0.5]), [0.3, 0.5, 0.0])
    np.testing.assert_allclose(env_action([-2.0, -0.25]), [-1.0, 0.0, 0.25])
    np.testing.assert_allclose(env_action(np.array([0.0, 3.0], np.float32)), [0.0, 1.0, 0.0])


def test_an_agent_acts_on_its_outputs_with_its_speed_cap():
    # The ensemble agent was trained with a 40 m/s cap: its action is its outputs' mapping, with
    # the gas cut while the car (speed: the last of the 7 sensors) is faster than the cap.
    agent = load_agent(ROOT / "docs" / "runs" / "ensemble-learned-seed0.agent.json")
    env = RacerEnv(observation=agent.features)
    obs, _ = env.reset(seed=3)
    capped = 0
    for _ in range(80):
        expected = env_action(agent.outputs(env))
        if obs[6] > 40.0:
            expected[1], capped = 0.0, capped + 1
        action = agent.act(env)
        np.testing.assert_allclose(action, expected, atol=1e-6)
        obs, _, terminated, truncated, _ = env.step(action)
        assert not (terminated or truncated)
    assert capped > 0, "the car reached the cap"


def test_an_agent_drives_as_racer_eval_does():
    # The CNN agent (its own rendered view) and the laps agent (action repeat, speed cap) on the
    # tracks `racer eval` drives: ticks and endings must be the ones the CLI reports.
    for name in ["docs/runs/cnn-seed0.agent.json", "www/agents/laps.json"]:
        lines = racer("eval", "--agent", str(ROOT / name), "--episodes", "2", "--per-episode",
                      "--no-grass-termination").splitlines()
        episodes = [json.loads(line) for line in lines if line.startswith("{")]
        assert len(episodes) == 2
        driver = load_agent(ROOT / name)
        env = RacerEnv(observation="paper")
        for episode in episodes:
            ticks, _, termination = _drive(env, lambda _obs: driver.act(env), episode["seed"])
            assert (ticks, termination) == (episode["length"], episode["termination"]), name


def test_the_exports_the_sb3_comparison_reads_are_the_librarys():
    # The fixed observation scaling is the one a laps agent file was trained with, the preset's
    # settings are that file's, and the test set and validation defaults are what the CLI says.
    agent = json.loads((ROOT / "www" / "agents" / "laps.json").read_text())
    offset, scale = ensemble_racer.observation_normalisation("track")
    np.testing.assert_allclose(offset, agent["normalisation"]["offset"], rtol=1e-6)
    np.testing.assert_allclose(scale, agent["normalisation"]["scale"], rtol=1e-6)
    assert len(ensemble_racer.observation_normalisation("paper")[0]) == 7
    with pytest.raises(ValueError):
        ensemble_racer.observation_normalisation("pixels")
    laps, cfg = ensemble_racer.preset("laps"), agent["config"]
    for key in ["action_repeat", "stall_ticks", "warmup_steps", "lap_is_terminal", "grass_terminates",
                "max_steps", "features"]:
        assert laps[key] == cfg[key], key
    assert laps["reward_scale"] == pytest.approx(cfg["reward_scale"])
    for key in ["actor_hidden", "critic_state_hidden", "critic_joint_hidden"]:
        assert laps[key] == cfg["policy"]["net"][key], key
    assert laps["stall_penalty"] == cfg["stages"]["progress"]["crash"]
    with pytest.raises(ValueError):
        ensemble_racer.preset("nope")
    train_help = " ".join(racer("train", "--help").split())
    assert "--keep-best <E> Drive the validation tracks every E episodes" in train_help
    assert f"{laps['keep_best_every']} for laps" in train_help
    assert f"--validate-episodes <N> Validation tracks [default: {laps['validation_tracks']}]" in train_help
    assert f"--validate-seed <S> Seed of the first validation track [default: {laps['validation_seed']}]" in train_help
    first, tracks = ensemble_racer.TEST_SET
    eval_help = " ".join(racer("eval", "--help").split())
    assert f"tracks {first}–{first + tracks - 1}" in eval_help
