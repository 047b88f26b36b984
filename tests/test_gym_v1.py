"""omniq/TargetReaching-v1 (one target per episode), omniq/TargetSequence-v1 (a set, honest rewards),
v0's deprecation warning, and the keywords refused where the env is made."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the gym extra
from gymnasium.utils.env_checker import check_env  # noqa: E402

import omniq.gym  # noqa: E402 - registers the ids
from omniq.errors import ConfigError, OmniqError  # noqa: E402
from omniq.learning.oracle import Oracle  # noqa: E402
from omniq.task.curriculum import random_target  # noqa: E402
from omniq.task.env import TaskConfig  # noqa: E402

V1, SEQUENCE, V0 = omniq.gym.REACHING_ID, omniq.gym.SEQUENCE_ID, omniq.gym.ENV_ID
EXPECTED_WARNINGS = (
    "minimum value is -infinity",
    "maximum value is infinity",
    "different from the unwrapped",
)


def oracle_run(env, obs) -> list[tuple[float, bool, bool, dict]]:
    """The oracle's law until the episode ends: (reward, terminated, truncated, info) per step."""
    oracle, steps = Oracle(), []
    while True:
        command = oracle.greedy(obs["target_distance"][0], obs["target_angle"][0]).command
        obs, reward, terminated, truncated, info = env.step(command)
        steps.append((reward, terminated, truncated, info))
        if terminated or truncated:
            return steps


def test_v1_passes_check_env_as_made() -> None:
    env = gymnasium.make(V1, render_mode="rgb_array", width=64, height=48)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=False)
    assert [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS)] == []
    assert env.observation_space == omniq.gym.TargetReachingEnv().observation_space  # v0's spaces and keys
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_v1_oracle_terminates_on_the_reaching_step_without_a_reward_drop(seed) -> None:
    env = gymnasium.make(V1)
    obs, info = env.reset(seed=seed)
    assert info["targets"] == 1 and not info["target_reached"]
    steps = oracle_run(env, obs)
    rewards = [s[0] for s in steps]
    (reward, terminated, truncated, info) = steps[-1]
    assert terminated and not truncated and info["target_reached"] and info["targets_reached"] == 1
    assert len(steps) >= 2 and rewards[-1] >= rewards[-2]
    assert not any(s[3]["target_reached"] for s in steps[:-1])


def test_v1_draws_the_study_random_target_from_np_random() -> None:
    env = gymnasium.make(V1)
    task = env.unwrapped.task
    for seed in (3, 4):
        obs, _ = env.reset(seed=seed)
        expected = random_target(np.random.default_rng(seed), task.partition, task.config)
        np.testing.assert_array_equal(obs["target_position"], expected)  # the training's draw, to the bit
        assert 0.5 <= obs["target_distance"][0] <= 1.5 and obs["base_pose"].tolist() == [0.0, 0.0, 0.0]
    second = env.reset()[0]["target_position"]  # the stream goes on: another target
    assert not np.array_equal(second, obs["target_position"])


def test_v1_reset_options_hold_for_that_reset_only() -> None:
    env = gymnasium.make(V1, start_pose=(0.5, -0.5, np.pi / 2))
    obs, _ = env.reset(seed=0, options={"target": (1.0, 1.0), "start_pose": (-1.0, 0.0, 0.0)})
    assert obs["target_position"].tolist() == [1.0, 1.0] and obs["base_pose"][:2] == pytest.approx(
        [-1.0, 0.0]
    )
    obs, _ = env.reset()
    assert obs["base_pose"] == pytest.approx([0.5, -0.5, np.pi / 2])  # the constructor's pose again
    offset = obs["target_position"] - obs["base_pose"][:2]
    assert 0.5 <= np.hypot(*offset) <= 1.5  # drawn around the pose
    with pytest.raises(ConfigError, match="unknown reset option.*targets"):
        env.reset(options={"targets": [(1.0, 0.0)]})
    with pytest.raises(ConfigError, match=r"reset's target must be 2 finite numbers"):
        env.reset(options={"target": "abc"})
    with pytest.raises(OmniqError, match="outside"):
        env.reset(options={"target": (5.0, 0.0)})


def test_v1_truncates_a_miss_and_takes_a_target_distribution() -> None:
    def behind(rng, pose):  # a constant target behind the robot
        return (pose[0] - 1.5, pose[1])

    env = gymnasium.make(V1, task=TaskConfig(target_time_limit=3.0), target_distribution=behind)
    obs, _ = env.reset(seed=0)
    assert obs["target_position"].tolist() == [-1.5, 0.0]
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(np.zeros(3))
        if terminated or truncated:
            break
    assert truncated and not terminated and info["targets_missed"] == 1
    assert 3.0 <= info["sim_time"] <= 3.5 + 1e-9  # missed at 3 s, within the step that ends at 3.5
    with pytest.raises(TypeError, match="target_distribution must be a callable"):
        gymnasium.make(V1, target_distribution=(1.0, 0.0))


def test_v1_refuses_targets_and_names_the_sequence_env() -> None:
    with pytest.raises(TypeError, match="'targets'.*omniq/TargetSequence-v1"):
        gymnasium.make(V1, targets=[(1.0, 0.0)])


def test_sequence_scores_each_step_on_the_target_it_chased() -> None:
    targets = [(1.0, 0.5), (0.0, 1.2), (-1.0, -0.5)]
    env = gymnasium.make(SEQUENCE, targets=targets)
    obs, info = env.reset(seed=0)
    assert info["target_reached"] is False and info["targets"] == 3
    steps = oracle_run(env, obs)
    reached = [i for i, s in enumerate(steps) if s[3]["target_reached"]]
    assert len(reached) == 3 and reached[-1] == len(steps) - 1 and steps[-1][1]  # terminated on the last
    for i in reached:
        assert steps[i][0] >= steps[i - 1][0]  # no drop where a target is reached
    # v0, the same run: the step that reaches an intermediate target is scored on the next one
    with pytest.warns(FutureWarning):
        old = gymnasium.make(V0, targets=targets)
    obs, _ = old.reset(seed=0)
    rewards = [s[0] for s in oracle_run(old, obs)]
    assert rewards[reached[0]] < rewards[reached[0] - 1] - 1.0
    assert len(rewards) == len(steps)  # the same run: only the intermediate reaching steps differ
    assert [r for i, r in enumerate(rewards) if i not in reached[:-1]] == [
        s[0] for i, s in enumerate(steps) if i not in reached[:-1]
    ]


def test_sequence_reset_options_hold_for_that_reset_only() -> None:
    env = gymnasium.make(SEQUENCE, targets=[(1.0, 0.0)])
    _, info = env.reset(options={"targets": [(0.5, 0.5), (1.0, 1.0)]})
    assert info["targets"] == 2
    obs, info = env.reset()
    assert info["targets"] == 1 and obs["target_position"].tolist() == [1.0, 0.0]


def test_v0_warns_where_it_is_made_and_omniq_own_envs_do_not(tmp_path) -> None:
    from omniq.task.evaluation import TestSet

    with pytest.warns(FutureWarning, match=r"TargetReaching-v0 is deprecated.*reaching is punished.*-v1"):
        gymnasium.make(V0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gymnasium.make(V1).reset(seed=0)
        gymnasium.make(SEQUENCE).reset(seed=0)
        omniq.gym.TargetReachingEnv()  # the class itself, as omniq's code makes it
        result = omniq.evaluate_policy(
            lambda obs: np.array([1.0, 0.0, 0.0]),
            test_sets=[TestSet("Ahead", ((1.0, 0.0),))],
            generated_sets=(),
            log_dir=None,
        )
    assert result.record.sets[0].reached == 1


@pytest.mark.parametrize(
    "options, error, message",
    [
        (
            {"width": "wide"},
            TypeError,
            r"width must be an integer number of pixels \(1 to 8192\), got 'wide'",
        ),
        ({"height": 2.5}, TypeError, "height must be an integer number of pixels"),
        ({"width": True}, TypeError, "width must be an integer"),
        ({"width": 0}, ConfigError, "width must be 1 to 8192 pixels, got 0"),
        ({"height": 100_000}, ConfigError, "height must be 1 to 8192 pixels"),
        ({"camera": 3}, TypeError, "camera must be a camera's name"),
        ({"camera": "nope"}, ConfigError, "camera: unknown camera 'nope'; the model's cameras: .*track"),
        ({"render_mode": "depth"}, ConfigError, "render_mode must be None or 'rgb_array', got 'depth'"),
        ({"faults": True}, TypeError, r"unknown option\(s\) 'faults'; it takes render_mode, camera"),
    ],
)
@pytest.mark.parametrize("env_id", [V1, SEQUENCE])
def test_bad_keywords_are_refused_at_make_time(env_id, options, error, message) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium's own about an unknown render mode
        with pytest.raises(error, match=message):
            gymnasium.make(env_id, **options)


def test_evaluate_policy_takes_a_v1_policy_and_runs_generated_sets_and_the_longer_limit() -> None:
    """A policy of the v1 env as it is: the test sets beside the oracle, the generated sets (unlogged),
    and the set with a miss again at 60 s per target, where the slow policy gets there."""
    from omniq.task.evaluation import TestSet
    from omniq.task.target_sets import shipped_generated_sets

    def creeping(obs) -> np.ndarray:  # the oracle's direction at an eighth of its speed: 0.06 m/s
        angle = float(obs["target_angle"][0])
        return np.array([0.12 * np.cos(angle), 0.12 * np.sin(angle), np.clip(2.0 * angle, -1.0, 1.0)])

    generated = [TestSet("G-short", ((0.0, -0.9), (0.5, -0.9)))]  # any sets; the default is the shipped 16
    sets = [TestSet("Near", ((0.8, 0.0),)), TestSet("Far", ((-1.5, 1.5),))]  # 0.2 m, then 1.5 m to go
    env = gymnasium.make(V1)
    result = omniq.evaluate_policy(creeping, env, test_sets=sets, generated_sets=generated, log_dir=None)
    near, far = result.record.sets
    assert near.reached == 1 and far.missed == (1,)  # 0.06 m/s: 25 s for 1.5 m
    (again,) = result.record.long_sets
    assert again.name == "Far" and again.reached == 1 and 20.0 < again.elapsed_s < 60.0
    assert result.long_limit == {"limit_s": 60.0, "runs": 1, "misses": 1, "recovered": 1, "new_misses": 0}
    (g,) = result.record.generated_sets
    assert g.name == "G-short" and g.targets == 2 and g.log == ""  # unlogged
    assert result.generated["sets"] == 1 and result.generated["success"]["point"] == pytest.approx(
        g.success, abs=1e-4
    )
    assert len(shipped_generated_sets()) == 16  # the default


def test_v1_vectorised_each_env_draws_its_own_targets_and_resets_itself() -> None:
    envs = gymnasium.make_vec(V1, num_envs=2, vectorization_mode="sync")
    try:
        obs, _ = envs.reset(seed=0)  # seeds 0 and 1
        assert not np.array_equal(obs["target_position"][0], obs["target_position"][1])
        task = envs.envs[0].unwrapped.task
        expected = random_target(np.random.default_rng(1), task.partition, task.config)
        np.testing.assert_array_equal(obs["target_position"][1], expected)
        oracle, reached = Oracle(), np.zeros(2, int)
        for _ in range(30):  # the oracle reaches each target, and the next episode has a new one
            polar = zip(obs["target_distance"][:, 0], obs["target_angle"][:, 0])
            commands = np.array([oracle.greedy(d, a).command for d, a in polar], dtype=np.float32)
            obs, _, terminated, truncated, _ = envs.step(commands)
            reached += terminated
            assert not truncated.any()
        assert reached.min() >= 2  # 15 s of driving: several targets each
    finally:
        envs.close()
