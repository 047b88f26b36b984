"""The native vector env (`omniq.gym.vector`): every sub-env steps as the same env alone does (against
Gymnasium's own SyncVectorEnv of single envs, to the bit), next-step autoreset, seeds s + i, spaces,
its sub-envs pass check_env, and a bad num_envs is refused."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the gym extra
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402

import omniq.gym  # noqa: E402 - registers the ids
from omniq.errors import ConfigError, PhysicsFailure  # noqa: E402
from omniq.learning.oracle import Oracle  # noqa: E402
from omniq.sim.faults import Faults  # noqa: E402
from omniq.task.env import TaskConfig  # noqa: E402

V1, SEQUENCE, V0 = omniq.gym.REACHING_ID, omniq.gym.SEQUENCE_ID, omniq.gym.ENV_ID
NOISY = TaskConfig(target_time_limit=3.0, faults=Faults(sensor_noise_m=0.01, sensor_noise_deg=1.0))
OPTIONS = {
    V1: {"task": NOISY},
    SEQUENCE: {"task": NOISY, "targets": [(0.8, 0.3), (1.2, -0.4)]},
}


def make_vec(env_id: str, num_envs: int, mode: str = "vector_entry_point", **options):
    return gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode, **options)


def actions(obs: dict, rng: np.random.Generator) -> np.ndarray:
    """The oracle's command for every sub-env but the last, which drives at random."""
    oracle = Oracle()
    rows = [
        oracle.greedy(d, a).command for d, a in zip(obs["target_distance"][:, 0], obs["target_angle"][:, 0])
    ]
    rows[-1] = rng.uniform(-1.0, 1.0, 3)
    return np.array(rows, dtype=np.float32)


def assert_same(ours, theirs) -> None:
    """Two vector steps (or resets) equal to the bit: observations, arrays and infos."""
    for a, b in zip(ours, theirs):
        if isinstance(a, dict):
            assert a.keys() == b.keys()
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("env_id", "threads"), [(V1, 1), (V1, 2), (SEQUENCE, 2)])
def test_sub_envs_step_as_single_envs_alone_to_the_bit(env_id, threads) -> None:
    """Against SyncVectorEnv (N single envs made with `gymnasium.make`, seeded s + i), with sensor
    noise on, through targets reached and missed and the autoresets after them, on 1 or 2 threads."""
    ours = make_vec(env_id, 3, threads=threads, **OPTIONS[env_id])
    theirs = make_vec(env_id, 3, "sync", **OPTIONS[env_id])
    first = ours.reset(seed=11)
    assert_same(first, theirs.reset(seed=11))
    obs, rng, ended = first[0], np.random.default_rng(0), np.zeros((2, 3), dtype=bool)
    for _ in range(16):
        batch = actions(obs, rng)
        step = ours.step(batch)
        assert_same(step, theirs.step(batch))
        obs = step[0]
        ended |= np.array([step[2], step[3]])
    assert ended[0].any() and ended[1].any()  # both ways an episode ends, and the autoresets after them


def test_next_step_autoreset_ignores_the_action_and_restarts_the_sub_env() -> None:
    envs = make_vec(V1, 2, **OPTIONS[V1])
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=3)
    rng, done = np.random.default_rng(1), np.zeros(2, dtype=bool)
    while not done.any():
        obs, _, terminated, truncated, _ = envs.step(actions(obs, rng))
        done = terminated | truncated
    i = int(np.flatnonzero(done)[0])
    batch = actions(obs, rng)
    batch[i] = np.nan  # ignored: the sub-env is reset instead of stepped
    obs, rewards, terminated, truncated, info = envs.step(batch)
    assert rewards[i] == 0.0 and not terminated[i] and not truncated[i]
    assert info["sim_time"][i] == 0.0 and info["target_index"][i] == 1 and not info["target_reached"][i]
    assert obs["base_pose"][i].tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="finite"):
        envs.step(np.full((2, 3), np.nan))  # a stepping sub-env's action is checked


def test_reset_seeds_sub_env_i_with_s_plus_i() -> None:
    envs = make_vec(V1, 3)
    obs, _ = envs.reset(seed=7)
    assert envs.np_random_seed == (7, 8, 9)
    for i in range(3):
        alone, _ = gymnasium.make(V1).reset(seed=7 + i)
        np.testing.assert_array_equal(obs["target_position"][i], alone["target_position"])
    assert len({tuple(p) for p in obs["target_position"]}) == 3
    obs, _ = envs.reset(seed=[9, None, 7])
    assert envs.np_random_seed[0] == 9 and envs.np_random_seed[2] == 7
    kept = obs["target_position"].copy()
    obs, _ = envs.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(obs["target_position"][[0, 2]], kept[[0, 2]])
    with pytest.raises(ValueError, match="one per env"):
        envs.reset(seed=[1, 2])


@pytest.mark.parametrize("env_id", [V1, SEQUENCE, V0])
def test_every_id_makes_the_native_vector_env_with_batched_spaces(env_id) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # v0's deprecation (tests/test_gym_v1.py)
        envs = gymnasium.make_vec(env_id, num_envs=4)  # the vector entry point by default
        single = gymnasium.make(env_id)
    assert isinstance(envs, omniq.gym.OmniqVectorEnv) and envs.num_envs == 4
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == batch_space(single.observation_space, 4)
    assert envs.action_space == batch_space(single.action_space, 4)
    obs, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)
    envs.close()


def test_v0_vector_env_warns_as_v0() -> None:
    with pytest.warns(FutureWarning, match="TargetReaching-v0 is deprecated"):
        make_vec(V0, 2)


def test_sub_envs_pass_check_env_and_step_before_reset_is_refused() -> None:
    envs = make_vec(V1, 2, render_mode="rgb_array", width=64, height=48)
    with pytest.raises(gymnasium.error.ResetNeeded):
        envs.step(np.zeros((2, 3), dtype=np.float32))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(envs.envs[1], skip_render_check=False)
    expected = ("infinity",)
    assert [str(w.message) for w in caught if not any(e in str(w.message) for e in expected)] == []
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == (48, 64, 3)


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "4"])
def test_bad_num_envs_or_threads_is_refused_in_one_line(bad) -> None:
    with pytest.raises(ConfigError, match="num_envs must be a whole number of envs, at least 1") as caught:
        make_vec(V1, bad)
    assert "\n" not in str(caught.value)
    with pytest.raises(ConfigError, match="threads must be a whole number of threads, at least 1"):
        make_vec(V1, 2, threads=bad)


def test_a_physics_failure_is_raised_and_every_sub_env_asks_for_a_reset() -> None:
    envs = make_vec(V1, 2, threads=1)
    envs.reset(seed=0)
    envs.envs[1].physics.data.qpos[3:7] = (np.cos(0.5), np.sin(0.5), 0.0, 0.0)  # 57 degrees of roll
    with pytest.raises(PhysicsFailure, match="tilted"):
        envs.step(np.zeros((2, 3), dtype=np.float32))
    with pytest.raises(gymnasium.error.ResetNeeded):
        envs.step(np.zeros((2, 3), dtype=np.float32))
    envs.reset(seed=0)
    _, rewards, _, _, _ = envs.step(np.zeros((2, 3), dtype=np.float32))
    assert np.isfinite(rewards).all()
