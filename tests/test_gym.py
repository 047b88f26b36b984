"""The Gymnasium environment: check_env, semantics of terminated/truncated, options, rendering,
the fuzzy observation wrapper, and the example that reproduces `omniq train`'s Q table."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the gym extra (the README's test command installs it)
from gymnasium.utils.env_checker import check_env  # noqa: E402

import omniq.gym  # noqa: E402 - registers the id
from omniq.errors import OmniqError  # noqa: E402
from omniq.learning.fuzzy import FuzzyPartition  # noqa: E402
from omniq.task.env import TaskConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_registered_and_passes_check_env() -> None:
    env = gymnasium.make(omniq.gym.ENV_ID, targets=[(0.8, 0.3)], render_mode="rgb_array", width=64, height=48)
    check_env(env.unwrapped, skip_render_check=False)
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float64)
    obs, info = env.reset(seed=1)
    assert set(obs) >= {"target_distance", "target_angle"} and obs["target_distance"].dtype == np.float64
    assert obs["target_distance"][0] == pytest.approx(np.hypot(0.8, 0.3))
    assert info == {
        "targets_reached": 0,
        "targets_missed": 0,
        "targets": 1,
        "target_index": 1,
        "sim_time": 0.0,
    }
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


def test_fuzzy_wrapper_passes_check_env() -> None:
    env = omniq.gym.FuzzyObservation(gymnasium.make(omniq.gym.ENV_ID, targets=[(1.0, 0.0)]).unwrapped)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs["memberships"].shape == (16,) and obs["memberships"].sum() == pytest.approx(1.0)
    assert obs["dominant_state"] == FuzzyPartition().dominant_state(1.0, 0.0) == 8  # S9: far, ahead


def _pursue(env, obs):
    """Drive straight at the target until the episode ends; returns the last step's outputs."""
    while True:
        angle = obs["target_angle"][0]
        obs, reward, terminated, truncated, info = env.step(np.array([np.cos(angle), np.sin(angle), 0.0]))
        if terminated or truncated:
            return obs, reward, terminated, truncated, info


def test_terminated_on_reached_goal_truncated_on_missed_target() -> None:
    env = gymnasium.make(omniq.gym.ENV_ID, targets=[(0.6, 0.0)], task=TaskConfig(target_time_limit=6.0))
    obs, _ = env.reset(seed=0)
    _, reward, terminated, truncated, info = _pursue(env, obs)
    assert terminated and not truncated and info["targets_reached"] == 1 and reward < 0
    # the same env, another target through reset's options: behind the robot, too far for 6 s of standing still
    env.reset(options={"targets": [(-1.5, 1.5)]})
    for _ in range(100):
        _, _, terminated, truncated, info = env.step(np.zeros(3))
        if terminated or truncated:
            break
    assert (
        truncated
        and not terminated
        and info["targets_missed"] == 1
        and info["sim_time"] == pytest.approx(6.0, abs=0.5)
    )
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.unwrapped.step(np.zeros(3))


def test_reset_is_reproducible_and_checks_its_options() -> None:
    env = gymnasium.make(omniq.gym.ENV_ID, targets=[(1.0, 1.0), (-0.5, 0.5)])
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=3, options={"targets": [(1.0, -0.5), (0.3, 0.9)]})
        actions = np.random.default_rng(7).uniform(-1, 1, (6, 3))
        runs.append([obs["base_pose"]] + [env.step(a)[0]["base_pose"] for a in actions])
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))
    assert env.unwrapped.task.targets.tolist() == [[1.0, -0.5], [0.3, 0.9]]
    with pytest.raises(OmniqError, match="outside"):
        env.reset(options={"targets": [(5.0, 0.0)]})
    with pytest.raises(OmniqError, match="unknown reset option"):
        env.reset(options={"target": [(1.0, 0.0)]})
    with pytest.raises(OmniqError, match="unknown environment option"):
        gymnasium.make(omniq.gym.ENV_ID, faults=True)


def test_example_reproduces_omniq_train_q_table(tmp_path: Path) -> None:
    """experiments/gym_fuzzy_agent.py through Gymnasium == `omniq train`, bit for bit."""
    from omniq.cli import main

    spec = importlib.util.spec_from_file_location(
        "gym_fuzzy_agent", ROOT / "experiments" / "gym_fuzzy_agent.py"
    )
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    args = ["--method", "fuzzy", "--seed", "4", "--episodes", "10", "--continuation", "3"]
    assert main(["train", *args, "--out", str(tmp_path / "cli"), "--no-log", "--quiet"]) == 0
    assert example.main([*args, "--out", str(tmp_path / "gym")]) == 0
    with np.load(tmp_path / "cli" / "q_table.npz") as a, np.load(tmp_path / "gym" / "q_table.npz") as b:
        assert np.any(a["q"] != 0)
        np.testing.assert_array_equal(a["q"], b["q"])
