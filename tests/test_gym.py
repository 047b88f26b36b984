"""The Gymnasium environment, v0 (deprecated, kept as it was; v1 and the sequence: test_gym_v1.py):
check_env, semantics of terminated/truncated, options, rendering, the fuzzy observation wrapper, and
the example that reproduces `omniq train`'s Q table."""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the gym extra (the README's test command installs it)
from gymnasium.utils.env_checker import check_env  # noqa: E402

import omniq.gym  # noqa: E402 - registers the id
from omniq.errors import OmniqError  # noqa: E402
from omniq.learning.agents import ACTION_NAMES, ACTIONS  # noqa: E402
from omniq.learning.fuzzy import FuzzyPartition  # noqa: E402
from omniq.task.env import TaskConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


EXPECTED_WARNINGS = (
    "minimum value is -infinity",  # unbounded distances and twists, as Gymnasium's MuJoCo envs have
    "maximum value is infinity",
    "is different from the unwrapped version",  # checking a wrapper, which is the point
    "TargetReaching-v0 is deprecated",  # check_env makes the id again from its spec: v0 (tests/test_gym_v1.py)
    "TargetReaching-v0 is out of date",
)


def checked(env, **options) -> None:
    """check_env passes, warning of nothing but unbounded observations and (for a wrapper) wrapping."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, **options)
    unexpected = [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS)]
    assert unexpected == []


def test_registered_and_passes_check_env() -> None:
    env = gymnasium.make(omniq.gym.ENV_ID, targets=[(0.8, 0.3)], render_mode="rgb_array", width=64, height=48)
    checked(env.unwrapped, skip_render_check=False)
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32)
    assert all(space.dtype == np.float64 for space in env.observation_space.spaces.values())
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
    checked(env, skip_render_check=True)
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
    with pytest.raises(TypeError, match=r"unknown option\(s\) 'faults'"):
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


def test_float32_and_float64_actions_drive_alike() -> None:
    """float32 is the space's dtype; float64 input is accepted; both command the same twist."""
    poses = []
    for dtype in (np.float32, np.float64):
        env = gymnasium.make(omniq.gym.ENV_ID, targets=[(1.5, 1.0)])
        env.reset(seed=0)
        for _ in range(2):
            obs, *_ = env.step(np.array([0.75, -0.5, 0.25], dtype=dtype))
        poses.append(obs["base_pose"])
        assert obs["base_pose"].dtype == np.float64
    assert poses[0][0] > 0.1  # it drove forward
    np.testing.assert_allclose(poses[0], poses[1], atol=1e-6)  # 0.75, -0.5, 0.25 are exact in float32


def test_discrete_actions_are_table_iv() -> None:
    env = omniq.gym.DiscreteActions(gymnasium.make(omniq.gym.ENV_ID, targets=[(1.5, 1.0)]).unwrapped)
    checked(env, skip_render_check=True)
    assert env.action_space == gymnasium.spaces.Discrete(6)
    for index, twist in enumerate(ACTIONS):
        assert env.action(index).dtype == np.float32
        np.testing.assert_array_equal(env.action(np.int64(index)), twist)
        np.testing.assert_array_equal(env.action(np.array(index)), twist)  # as SB3's predict gives it
    moved = {}
    for name in ("FWD", "LEFT", "CCW"):
        env.reset(seed=0)
        obs, *_ = env.step(ACTION_NAMES.index(name))
        moved[name] = obs["base_pose"]
    assert moved["FWD"][0] > 0.05 and abs(moved["FWD"][1]) < 0.01  # forward: +x of the start pose
    assert moved["LEFT"][1] > 0.05 and abs(moved["LEFT"][0]) < 0.01
    assert moved["CCW"][2] > 0.2 and np.hypot(*moved["CCW"][:2]) < 0.01
    with pytest.raises(OmniqError, match="one of 0..5"):
        env.step(6)


def test_stacked_wrappers_pass_check_env() -> None:
    base = gymnasium.make(omniq.gym.ENV_ID, targets=[(1.0, 0.5)]).unwrapped
    env = omniq.gym.DiscreteActions(omniq.gym.FuzzyObservation(base))
    checked(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert set(obs) >= {"memberships", "dominant_state"} and env.action_space.n == 6


@pytest.mark.parametrize("context", [None, "spawn"])  # spawn: the workers import omniq.gym by themselves
def test_async_vector_env(context) -> None:
    envs = gymnasium.make_vec(
        omniq.gym.ENV_ID,
        num_envs=2,
        vectorization_mode="async",
        vector_kwargs={"context": context},
        targets=[(1.0, 0.5)],
    )
    try:
        assert isinstance(envs, gymnasium.vector.AsyncVectorEnv)
        assert envs.single_action_space == gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32)
        obs, info = envs.reset(seed=0)
        assert obs["target_distance"].shape == (2, 1) and obs["target_distance"].dtype == np.float64
        forward_and_still = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], dtype=np.float32)
        obs, reward, terminated, truncated, info = envs.step(forward_and_still)
        assert obs["base_pose"][0, 0] > 0.05 and abs(obs["base_pose"][1, 0]) < 1e-3  # each env its own robot
        assert reward.shape == (2,) and reward[0] > reward[1]  # the one driving at the target gained
        assert list(info["sim_time"]) == pytest.approx([0.5, 0.5])
    finally:
        envs.close()


# -- any Gymnasium policy through the study's protocol (omniq.evaluate_policy) -------------------
def pursuit(obs) -> np.ndarray:
    """The oracle's law written as a Gymnasium policy: full speed at the target, turning towards it."""
    angle = float(obs["target_angle"][0])
    return np.array([np.cos(angle), np.sin(angle), np.clip(2.0 * angle, -1.0, 1.0)])


def test_pursuit_policy_scores_as_the_oracle(tmp_path: Path) -> None:
    """The oracle's own law as a callable goes through the same episodes as the oracle: with float64
    actions the very same runs (bit for bit: same arithmetic on the same observations); with float32
    actions (what an SB3 Box policy returns) each command is rounded by up to 6e-8 of itself, which
    moves when a target is first seen reached by at most a few of the 32 ms goal checks."""
    from omniq.logs.reader import read_episode
    from omniq.task.evaluation import shipped_test_sets

    test1 = shipped_test_sets()[:1]
    exact = omniq.evaluate_policy(
        pursuit, label="pursuit", test_sets=test1, generated_sets=(), log_dir=tmp_path
    )
    (run,), (oracle,) = exact.record.sets, exact.oracle.sets
    assert run.elapsed_s == oracle.elapsed_s and run.reached == run.targets == 7
    assert run.paths == oracle.paths and run.paths.control_steps > 30
    assert exact.normalised == [1.0] and exact.scores["normalised_iqm"]["point"] == 1.0
    assert set(exact.smoothness) >= {
        "command_changes_per_step",
        "midleg_corners_per_m",
        "command_variation_per_m",
    }
    log = read_episode(run.log)
    assert Path(run.log).parent.parent == tmp_path and log.metadata["method"] == "pursuit"
    assert log.metadata["config"]["task"]["max_speed"] == 0.5 and log.metadata["test_set"] == "Test1"
    assert len(log.steps) == run.paths.control_steps and set(log.step_field("dominant_action")) == {-1}

    rounded = omniq.evaluate_policy(
        lambda obs: pursuit(obs).astype(np.float32),
        test_sets=test1,
        generated_sets=(),
        log_dir=None,
        oracle=exact.oracle,
    )
    (run32,) = rounded.record.sets
    assert run32.reached == 7 and abs(run32.elapsed_s - oracle.elapsed_s) <= 4 * 0.032
    assert rounded.smoothness == {}  # no logs, no path measures
    assert rounded.scores["normalised_iqm"]["point"] == pytest.approx(1.0, abs=4 * 0.032 / oracle.elapsed_s)


def test_discrete_policy_on_fuzzy_observations_is_logged_like_a_learner(tmp_path: Path) -> None:
    """A DQN-style policy: Discrete(6) through DiscreteActions, deciding from FuzzyObservation's keys."""
    from omniq.logs.reader import read_episode
    from omniq.task.evaluation import TestSet

    def turn_then_go(obs) -> int:  # Table IV's actions: FWD when ahead, else turn towards the target
        angle = float(obs["target_angle"][0])
        ahead = obs["dominant_state"] % 8 == 0  # B1, the target within 22.5 deg of ahead
        return ACTION_NAMES.index("FWD" if ahead else "CCW" if angle > 0 else "CW")

    env = omniq.gym.DiscreteActions(omniq.gym.FuzzyObservation(gymnasium.make(omniq.gym.ENV_ID)))
    sets = [TestSet("Short", ((1.0, 0.5), (0.0, 1.0)))]
    result = omniq.evaluate_policy(
        turn_then_go, env, label="turner", test_sets=sets, generated_sets=(), log_dir=tmp_path
    )
    (run,) = result.record.sets
    assert run.reached == 2 and result.normalised[0] > 1.0  # slower than the oracle: it stops to turn
    log = read_episode(run.log)
    actions = log.step_field("dominant_action").astype(int)
    assert set(actions) == {ACTION_NAMES.index(a) for a in ("FWD", "CCW")}  # both targets are to the left
    scale = np.array([0.5, 0.5, np.pi / 4])  # the task's top speeds
    np.testing.assert_allclose(log.step_field("twist_command"), ACTIONS[actions] * scale, atol=1e-6)
    assert result.smoothness["command_changes_per_step"]["point"] > 0


def test_policy_controller_follows_observation_wrappers_and_refuses_others() -> None:
    from gymnasium.wrappers import FlattenObservation, FrameStackObservation

    from omniq.task.evaluation import TestSet, evaluate

    flat = FlattenObservation(gymnasium.make(omniq.gym.ENV_ID))
    seen = []

    def flat_pursuit(obs: np.ndarray) -> np.ndarray:
        seen.append(obs)
        return pursuit({"target_angle": obs[6:7]})  # sorted keys: base_pose, base_twist, target_angle, ...

    controller = omniq.gym.policy_controller(flat_pursuit, flat)
    result = evaluate(controller, TestSet("One", ((1.0, 0.5),)))
    assert result.reached == 1 and seen[0].shape == flat.observation_space.shape
    assert seen[0][6] == pytest.approx(np.arctan2(0.5, 1.0)) and seen[0][7] == pytest.approx(
        np.hypot(1.0, 0.5)
    )
    with pytest.raises(OmniqError, match="FrameStackObservation changes a space"):
        omniq.gym.policy_controller(pursuit, FrameStackObservation(gymnasium.make(omniq.gym.ENV_ID), 2))


def test_the_task_comes_from_the_env() -> None:
    from omniq.task.evaluation import TestSet

    env = gymnasium.make(omniq.gym.ENV_ID, task=TaskConfig(target_time_limit=3.0))
    sets = [TestSet("Far", ((-1.5, 1.5), (1.5, -1.5)))]
    result = omniq.evaluate_policy(
        lambda obs: np.zeros(3, np.float32), env, test_sets=sets, generated_sets=(), log_dir=None
    )
    (run,) = result.record.sets
    assert run.reached == 0 and run.missed == (1, 2)
    assert run.elapsed_s == pytest.approx(6.0, abs=0.04)  # two 3 s limits, not the default 20 s
    (again,) = result.record.long_sets  # the run with a miss, again at 60 s per target: still missed
    assert again.missed == (1, 2) and again.elapsed_s == pytest.approx(120.0, abs=0.04)
    assert result.long_limit == {"limit_s": 60.0, "runs": 1, "misses": 2, "recovered": 0, "new_misses": 0}
