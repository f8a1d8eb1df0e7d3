"""Tests for the gymnasium environment vpf/PathFollowing-v0 (tiny camera, CPU, ~15 s)."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from vpf_data.flight import FlightConfig, default_step_budget, expert_walk, true_yaw
from vpf_data.metrics import cross_track_distances
from vpf_data.paths import PathError, get_path
from vpf_policy.env import ENV_ID, REGISTERED_MAX_EPISODE_STEPS, VPFPathEnv, register_env

PATH1 = get_path("path1")


def _oracle(env: VPFPathEnv) -> np.ndarray:
    """The expert's command from the env's own pose and target (true yaw)."""
    d = env.drone
    return np.array([true_yaw(d.pos, d.yaw, env.path.waypoints[env.tracker.index])], dtype=np.float32)


def _run(env: VPFPathEnv, policy, seed: int = 0, max_steps: int = 10_000):
    obs, info = env.reset(seed=seed)
    rewards, infos, poses = [], [info], [obs["agent_pos"]]
    for _ in range(max_steps):
        obs, reward, terminated, truncated, info = env.step(policy(env))
        rewards.append(reward)
        infos.append(info)
        poses.append(obs["agent_pos"])
        if terminated or truncated:
            return np.array(rewards), infos, np.array(poses), terminated, truncated
    raise AssertionError("episode did not end")


@pytest.fixture(scope="module")
def env():
    e = VPFPathEnv(path="path1", camera="tiny")
    yield e
    e.close()


def test_check_env_passes():
    env = gym.make(ENV_ID, camera="tiny").unwrapped  # made through the registry, so it has a spec
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gymnasium's advice on the [-pi, pi] action range
        check_env(env)


def test_registration():
    register_env()  # a second registration is a no-op, not an error
    env = gym.make(ENV_ID, camera="tiny")
    assert env.spec.max_episode_steps == REGISTERED_MAX_EPISODE_STEPS
    assert isinstance(env.unwrapped, VPFPathEnv)
    assert env.unwrapped.budget < REGISTERED_MAX_EPISODE_STEPS
    env.close()


def test_spaces_and_render(env):
    obs, info = env.reset(seed=0)
    frame = obs["pixels"]["front"]
    assert frame.shape == (36, 64, 3) and frame.dtype == np.uint8
    assert obs["agent_pos"].shape == (4,) and obs["agent_pos"].dtype == np.float32
    assert env.observation_space.contains(obs)
    assert env.action_space.shape == (1,) and env.action_space.dtype == np.float32
    assert np.allclose([env.action_space.low[0], env.action_space.high[0]], [-math.pi, math.pi])
    r = env.render()
    assert r.shape == (36, 64, 3) and r.dtype == np.uint8
    assert np.array_equal(r, frame)
    assert frame.std() > 0  # a real picture, not a blank buffer
    obs, *_ = env.step(np.array([0.3], dtype=np.float32))
    assert np.array_equal(env.render(), obs["pixels"]["front"])
    # start pose: the path's first waypoint, its start heading, its altitude
    obs, _ = env.reset(seed=1)
    assert np.allclose(obs["agent_pos"], [*PATH1.waypoints[0], PATH1.altitude, PATH1.heading0], atol=1e-5)


def test_oracle_completes_path1(env):
    rewards, infos, poses, terminated, truncated = _run(env, _oracle)
    assert terminated and not truncated
    assert infos[-1]["is_success"] is True
    assert infos[-1]["end_reason"] == "completed"
    assert infos[-1]["next_waypoint"] == len(PATH1.waypoints)
    assert not any(i["is_success"] for i in infos[:-1])
    assert "end_reason" not in infos[-2]
    # the same flight as the flight model's expert walk
    walk = expert_walk(PATH1)
    assert len(rewards) == len(walk.states)
    assert np.allclose(poses[:-1], walk.states, atol=1e-4)
    assert np.allclose(poses[-1], walk.final_state, atol=1e-4)
    assert -rewards.mean() < 0.5  # the expert stays near the path (it cuts corners within the capture radius)


def test_zero_action_gets_lost(env):
    rewards, infos, poses, terminated, truncated = _run(env, lambda e: np.zeros(1, dtype=np.float32))
    assert truncated and not terminated
    assert infos[-1]["is_success"] is False
    assert infos[-1]["end_reason"] == "lost"
    assert infos[-1]["cross_track_m"] > env.lost_distance
    assert all(i["cross_track_m"] <= env.lost_distance for i in infos[:-1])
    assert len(rewards) < env.budget


def test_reward_is_minus_cross_track(env):
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-0.3, 0.3, size=1).astype(np.float32))
        expected = cross_track_distances(env.drone.pos[None], PATH1.waypoints)[0]
        assert reward == pytest.approx(-expected, abs=1e-12)
        assert reward == -info["cross_track_m"]
        assert reward == pytest.approx(-cross_track_distances(obs["agent_pos"][None, :2], PATH1.waypoints)[0], abs=1e-4)
        if terminated or truncated:
            break


def test_budget_truncation():
    env = VPFPathEnv(camera="tiny", budget_factor=0.05)
    expected = default_step_budget(PATH1, FlightConfig(), 0.05)
    assert env.budget == expected
    rewards, infos, _, terminated, truncated = _run(env, _oracle)
    assert truncated and not terminated
    assert len(rewards) == expected
    assert infos[-1]["end_reason"] == "budget" and infos[-1]["is_success"] is False


def test_start_jitter_is_seeded_and_bounded():
    env = VPFPathEnv(camera="tiny", start_jitter=(1.0, 0.1))
    starts = [env.reset(seed=s)[0]["agent_pos"] for s in (3, 3, 4)]
    assert np.array_equal(starts[0], starts[1])
    assert not np.array_equal(starts[0], starts[2])
    h = PATH1.heading0
    for s in range(20):
        x, y, z, yaw = env.reset(seed=s)[0]["agent_pos"]
        d = np.array([x, y]) - PATH1.waypoints[0]
        along = d @ [math.cos(h), math.sin(h)]
        lateral = d @ [-math.sin(h), math.cos(h)]
        assert abs(along) < 1e-4 and abs(lateral) <= 1.0 + 1e-5
        assert abs(math.remainder(float(yaw) - h, 2 * math.pi)) <= 0.1 + 1e-5


def test_step_before_reset_and_bad_action():
    env = VPFPathEnv(camera="tiny")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1, dtype=np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))


def test_unknown_path_is_a_clear_error():
    with pytest.raises(PathError, match="unknown path 'nope'"):
        VPFPathEnv(path="nope", camera="tiny")


def test_custom_path_file(tmp_path):
    f = tmp_path / "wp.csv"
    f.write_text("x,y\n" + "".join(f"{x},{y}\n" for x, y in PATH1.waypoints))
    env = VPFPathEnv(path_file=str(f), scene="blocks", camera="tiny")
    assert env.path.scene == "blocks"
    assert np.allclose(env.path.waypoints, PATH1.waypoints)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
