"""Action sets (omniq.learning.actions): Table IV's six by default, ten finer ones with --actions 10;
policies record theirs (policy format 2; older policies are six-action ones), and the tables and
logs name them."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from omniq.cli import main
from omniq.errors import ConfigError, OmniqError
from omniq.learning.actions import action_set
from omniq.learning.agents import ACTION_NAMES, ACTIONS, blend_actions, decision_names, make_agent
from omniq.task.env import TaskConfig, make_env
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig, load_policy, save_policy

TINY = TrainingConfig(method="conventional", seed=4, max_episodes=3, continuation_episodes=0, n_actions=10)


def test_six_actions_are_table_four_and_ten_add_the_diagonals() -> None:
    six, ten = action_set(6), action_set(10)
    assert six.names == ACTION_NAMES and np.array_equal(six.twists, ACTIONS)
    assert ten.names[:6] == six.names and np.array_equal(ten.twists[:6], six.twists)
    np.testing.assert_allclose(np.linalg.norm(ten.twists, axis=1), 1.0)  # the fixed speed, every one
    moves = ten.twists[ten.twists[:, 2] == 0]
    assert len(moves) == 8 and not moves[:, 2].any()
    headings = np.sort(np.degrees(np.arctan2(moves[:, 1], moves[:, 0])) % 360)
    np.testing.assert_allclose(headings, np.arange(0, 360, 45), atol=1e-9)
    turns = ten.twists[ten.twists[:, 2] != 0]
    assert sorted(turns[:, 2]) == [-1.0, 1.0] and not turns[:, :2].any()
    with pytest.raises(ValueError):
        ten.twists[0, 0] = 0.5  # read-only


def test_eighteen_actions_keep_the_ten_and_add_the_headings_between() -> None:
    ten, eighteen = action_set(10), action_set(18)
    assert eighteen.names[:10] == ten.names and np.array_equal(eighteen.twists[:10], ten.twists)
    np.testing.assert_allclose(np.linalg.norm(eighteen.twists, axis=1), 1.0)
    moves = eighteen.twists[eighteen.twists[:, 2] == 0]
    assert len(moves) == 16 and len(set(eighteen.names)) == 18
    headings = np.sort(np.degrees(np.arctan2(moves[:, 1], moves[:, 0])) % 360)
    np.testing.assert_allclose(headings, np.arange(0, 360, 22.5), atol=1e-9)
    assert eighteen.names[10] == "H22.5" and eighteen.twists[10, 1] > 0  # counter-clockwise from FWD


@pytest.mark.parametrize("method", ["conventional", "fuzzy", "fql", "tiles"])
def test_every_tabular_learner_takes_eighteen_actions(method: str) -> None:
    agent = make_agent(method, actions=18)
    assert agent.q.shape[1] == 18 and agent.state_table().shape == (16, 18)
    rng = np.random.default_rng(1)
    seen = {agent.act(1.0, 2.0, 1.0, rng).dominant_action for _ in range(800)}
    assert seen == set(range(18))


@pytest.mark.parametrize("count", [0, 5, 7, 8, 16, True])
def test_other_counts_are_refused(count) -> None:
    with pytest.raises(ConfigError, match="6, 10 or 18"):
        action_set(count)
    with pytest.raises(ConfigError, match="6, 10 or 18"):
        replace(TINY, n_actions=count)


@pytest.mark.parametrize("method", ["conventional", "fuzzy", "fql", "tiles"])
def test_learners_choose_among_their_set(method: str) -> None:
    agent = make_agent(method, actions=10)
    assert agent.q.shape[1] == 10 and agent.state_table().shape == (16, 10)
    rng = np.random.default_rng(0)
    seen = {agent.act(1.0, 2.0, 1.0, rng).dominant_action for _ in range(400)}
    assert seen == set(range(10))  # exploring reaches the diagonals too
    if method in ("conventional", "tiles"):
        decision = agent.act(1.0, 2.0, 1.0, rng)
        np.testing.assert_array_equal(decision.command, agent.actions.twists[decision.dominant_action])


def test_blending_uses_the_learners_twists() -> None:
    ten = action_set(10)
    weights, actions = np.array([0.0, 0.5, 0.5]), np.array([-1, 6, 1])  # FWD-LEFT and BWD
    command = blend_actions(weights, actions, "literal", ten.twists)
    np.testing.assert_allclose(command, 0.5 * ten.twists[6] + 0.5 * ten.twists[1])
    with pytest.raises(IndexError):
        blend_actions(weights, actions, "literal")  # Table IV has no action 6


def test_a_diagonal_action_drives_the_robot_diagonally_at_the_fixed_speed() -> None:
    task = TaskConfig()
    env = make_env(targets=[(1.8, 1.8)], task=task)
    env.reset()
    start = env.physics.base_pose()[:2].copy()
    for _ in range(6):  # 3 s of FWD-LEFT
        env.step(action_set(10).twists[6])
    moved = env.physics.base_pose()[:2] - start
    assert np.degrees(np.arctan2(moved[1], moved[0])) == pytest.approx(45.0, abs=5.0)
    assert 0.6 * 3 * task.max_speed < np.hypot(*moved) <= 3 * task.max_speed  # no faster than one action


def test_policies_record_their_actions_and_old_ones_load_as_six(tmp_path) -> None:
    result = train(TINY)
    assert result.q.shape == (16, 10)
    assert result.greedy_actions() == np.argmax(result.q, axis=1).tolist()  # what a study record keeps
    folder = save_policy(result, tmp_path / "ten")
    meta = json.loads((folder / "policy.json").read_text())
    assert meta["format_version"] == 2 and meta["config"]["n_actions"] == 10
    assert meta["action_names"] == list(action_set(10).names)
    policy = load_policy(folder)
    assert policy.config.n_actions == 10 and policy.agent().actions.n == 10
    assert set(policy.greedy_names()) <= {"FIN", *action_set(10).names}
    # A version 1 policy (no action set in its config) is a six-action one.
    six = save_policy(train(replace(TINY, n_actions=6)), tmp_path / "six")
    old = json.loads((six / "policy.json").read_text())
    for key in ("n_actions", "checkpoint_every", "checkpoint_sets"):
        del old["config"][key]
    old["format_version"] = 1
    (six / "policy.json").write_text(json.dumps(old))
    assert load_policy(six).config.n_actions == 6 and load_policy(six).q.shape == (16, 6)
    old["format_version"] = 3
    (six / "policy.json").write_text(json.dumps(old))
    with pytest.raises(OmniqError, match="newer"):
        load_policy(six)
    meta["config"]["n_actions"] = 6  # a ten-column table under a six-action config
    (folder / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(OmniqError, match="shape"):
        load_policy(folder)
    assert decision_names(actions=10)["action_names"][6:] == [
        "FWD-LEFT",
        "FWD-RIGHT",
        "BWD-LEFT",
        "BWD-RIGHT",
    ]


def test_train_and_evaluate_ten_actions_from_the_command_line(tmp_path, capsys) -> None:
    from omniq.logs.reader import read_episode

    out, logs = tmp_path / "ten", tmp_path / "logs"
    args = ["train", "--method", "conventional", "--actions", "10", "--episodes", "3", "--continuation", "0"]
    assert main([*args, "--out", str(out), "--quiet", "--logdir", str(logs)]) == 0
    episodes = sorted(logs.glob("train-conventional-seed0-*/episode_*.mcap"))
    assert len(episodes) == 3
    trained = read_episode(episodes[0])
    assert trained.metadata["action_names"] == list(action_set(10).names)
    assert all(-1 <= s.dominant_action < 10 for s in trained.steps)
    capsys.readouterr()
    evaluate = ["evaluate", str(out), "--test-set", "1", "--target-time-limit", "3", "--logdir", str(logs)]
    assert main([*evaluate, "--json", "--quiet"]) == 0
    (test1,) = json.loads(capsys.readouterr().out)["sets"]
    assert test1["targets"] == 7
    (log_file,) = logs.glob("evaluate-conventional-seed0-*/Test1.mcap")
    assert read_episode(log_file).metadata["action_names"] == list(action_set(10).names)
    assert main(["policy-table", str(out)]) == 0
    assert "conventional 10a s0" in capsys.readouterr().out.splitlines()[0]


@pytest.mark.parametrize("count, message", [("7", "6, 10 or 18"), ("many", "invalid int value")])
def test_a_bad_action_count_is_one_line_and_exit_2(count, message, tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        raise SystemExit(
            main(["train", "--method", "fuzzy", "--actions", count, "--out", str(tmp_path / "p")])
        )
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
