"""Curriculum training: reproducibility, the curriculum's stop rule, policy files, a policy that works."""

from dataclasses import replace

import numpy as np
import pytest

from omniq.errors import OmniqError
from omniq.learning.fuzzy import FuzzyPartition, crisp_grid
from omniq.task.curriculum import curriculum_targets
from omniq.task.evaluation import evaluate, shipped_test_sets
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig, load_policy, save_policy

TINY = TrainingConfig(method="fuzzy", seed=3, max_episodes=6, continuation_episodes=2)


def test_same_seed_gives_the_identical_q_table() -> None:
    first, second = train(TINY), train(TINY)
    np.testing.assert_array_equal(first.q, second.q)
    assert np.any(first.q != 0)
    other = train(replace(TINY, seed=4))
    assert np.any(other.q != first.q)


def test_curriculum_visits_states_in_order_and_repeats_until_reached() -> None:
    result = train(replace(TINY, max_episodes=30, continuation_episodes=0))
    curriculum = [h for h in result.history if h.phase == "curriculum"]
    states = [h.state for h in curriculum]
    assert states[0] == 1
    for before, after, record in zip(states, states[1:], curriculum):
        if record.reached:  # reached: the target moves to the next state (S16 wraps to S2)
            assert after == before % 15 + 1
        else:  # missed: the same state again
            assert after == before
    partition = FuzzyPartition()
    sweep = curriculum_targets(partition)
    assert [state for state, _ in sweep] == list(range(1, 16))
    for state, (x, y) in sweep:
        assert partition.dominant_state(np.hypot(x, y), np.arctan2(y, x)) == state


def test_a_finer_grid_sweeps_its_own_cells_outside_the_goal() -> None:
    grid, goal = crisp_grid(4, 16), FuzzyPartition()
    sweep = curriculum_targets(grid)
    assert 50 < len(sweep) < grid.n_states
    for state, (x, y) in sweep:
        distance, angle = np.hypot(x, y), np.arctan2(y, x)
        assert grid.dominant_state(distance, angle) == state
        assert goal.dominant_state(distance, angle) != 0


@pytest.fixture(scope="module")
def trained_fuzzy():
    """A full default training of the paper's method (about 15-25 s on 2 cores)."""
    return train(TrainingConfig(method="fuzzy", seed=1))


@pytest.mark.slow
def test_full_training_completes_the_curriculum(trained_fuzzy) -> None:
    assert trained_fuzzy.converged
    assert trained_fuzzy.sweeps >= 1
    last_sweep = [h for h in trained_fuzzy.history if h.phase == "curriculum"][-15:]
    assert all(h.reached for h in last_sweep) and [h.state for h in last_sweep] == list(range(1, 16))
    assert sum(h.phase == "continuation" for h in trained_fuzzy.history) == 100


@pytest.mark.slow
def test_trained_fuzzy_policy_completes_a_test_set_in_physics(trained_fuzzy, tmp_path) -> None:
    policy = load_policy(save_policy(trained_fuzzy, tmp_path / "policy"))
    np.testing.assert_array_equal(policy.q, trained_fuzzy.q)
    result = evaluate(policy.agent(), shipped_test_sets()[0])
    assert result.reached == result.targets == 7
    assert result.elapsed_s < 7 * 20.0


def test_policy_files_are_checked(tmp_path) -> None:
    with pytest.raises(OmniqError, match="not found"):
        load_policy(tmp_path / "missing")
    folder = save_policy(train(replace(TINY, max_episodes=2, continuation_episodes=0)), tmp_path / "p")
    np.savez(folder / "q_table.npz", q=np.zeros((3, 6)))
    with pytest.raises(OmniqError, match="shape"):
        load_policy(folder)
    (folder / "q_table.npz").write_bytes(b"not an npz file")
    with pytest.raises(OmniqError, match="cannot read"):
        load_policy(folder)


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(OmniqError, match="unknown method"):
        train(replace(TINY, method="sarsa"))
    with pytest.raises(OmniqError, match="blend"):
        train(replace(TINY, blend="average"))


def test_the_end_of_the_curriculum_is_training_without_continuation() -> None:
    """What the study evaluates as the paper's protocol is exactly what continuation_episodes=0 trains."""
    config = TrainingConfig(method="fuzzy", seed=4, max_episodes=4, continuation_episodes=2)
    result = train(config)
    first = result.curriculum_only()
    alone = train(replace(config, continuation_episodes=0))
    assert np.array_equal(first.q, alone.q) and not np.array_equal(first.q, result.q)
    assert first.config == alone.config and len(first.history) == alone.episodes == 4


def _reach_distance(goal_radius: float) -> tuple[float, float]:
    """The oracle drives to one target 1.2 m ahead: (its distance when the target counts as reached,
    the time it took), measured at the physics frame of the goal check."""
    from omniq.learning.oracle import Oracle
    from omniq.task.env import TaskConfig, make_env
    from omniq.task.episodes import run_episode

    env = make_env(targets=((1.2, 0.0),), task=TaskConfig(goal_radius=goal_radius))
    seen: list[float] = []

    def at_reach(physics) -> None:
        if not seen and env.task.outcomes and env.task.outcomes[-1].reached:
            seen.append(physics.target_polar()[0])

    env.reset()
    env.physics.frame_observers.append(at_reach)  # after the task's own goal check
    result = run_episode(env, Oracle())
    assert result.reached == 1 and seen
    return seen[0], result.outcomes[0].duration_s


def test_the_goal_radius_is_where_a_target_counts_as_reached() -> None:
    """In the simulator: the target counts as reached within a frame's travel inside `goal_radius`,
    and a smaller radius takes the oracle measurably longer."""
    paper, paper_time = _reach_distance(0.6)
    tight, tight_time = _reach_distance(0.3)
    assert 0.56 < paper < 0.6 and 0.26 < tight < 0.3
    assert tight_time > paper_time + 0.3


def test_distance_breakpoints_set_the_learners_membership_functions() -> None:
    config = replace(TINY, distance_breakpoints=[3, 8])
    assert config.partition().distance_breakpoints == (3.0, 8.0)
    assert replace(TINY, distance_breakpoints=(2, 6)).distance_breakpoints is None  # the paper's sets
    with pytest.raises(OmniqError, match="distance_breakpoints must be 2 numbers"):
        replace(TINY, distance_breakpoints=(3,))
    with pytest.raises(OmniqError, match="increase strictly"):
        replace(TINY, distance_breakpoints=(5, 4))
    result = train(config)
    assert not np.array_equal(result.q, train(TINY).q)  # other memberships, another learning
    assert TrainingConfig.from_dict(config.to_dict()) == config
