"""The tile-coded linear Q baseline (omniq.learning.tiles): the coding, the update, the goal, and
`omniq train --method tiles` / `omniq evaluate` end to end, with what its logs' /state holds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from omniq.cli import main
from omniq.learning.agents import GOAL_STATE, NO_ACTION, QLearningConfig, make_agent
from omniq.learning.fuzzy import FuzzyPartition
from omniq.learning.tiles import TileCodedQ, TileCoding

CODING = TileCoding()
PARTITION = FuzzyPartition()
TILE = CODING.max_distance / CODING.distance_tiles  # one tile's width along distance, m


def test_a_point_lies_in_one_tile_of_each_tiling() -> None:
    active = CODING.active(0.7, 1.0)
    assert len(active) == CODING.n_tilings == 8 and CODING.n_features == 8 * 5 * 8
    np.testing.assert_array_equal(active // CODING.tiles_per_tiling, np.arange(CODING.n_tilings))
    assert np.all((0 <= active) & (active < CODING.n_features))
    features = CODING.features(0.7, 1.0)
    assert features.sum() == CODING.n_tilings and set(np.flatnonzero(features)) == set(active)


def test_nearby_points_share_tiles_and_far_ones_none() -> None:
    def shared(a: tuple[float, float], b: tuple[float, float]) -> int:
        return len(set(CODING.active(*a)) & set(CODING.active(*b)))

    here = (0.7, 1.0)
    assert shared(here, (0.71, 1.0)) >= 6  # a centimetre away: most tilings agree
    assert shared(here, (0.7 + TILE / 2, 1.0)) < shared(here, (0.71, 1.0))
    assert shared(here, (0.7 + TILE, 1.0)) == 0  # a whole tile away along distance: every tiling moved
    assert shared(here, (0.7, 1.0 + 2 * np.pi / CODING.angle_tiles)) == 0
    for seam in (0.0, np.pi):  # the angle wraps: only a tiling with a boundary right there tells them apart
        assert shared((0.7, seam - 1e-9), (0.7, seam + 1e-9 - (2 * np.pi if seam else 0.0))) >= 7
    assert shared((0.7, 0.3), (0.7, 0.3 + 2 * np.pi)) == 8
    assert shared((CODING.max_distance, 0.0), (5.0, 0.0)) == 8  # beyond D_max is D_max


def test_an_update_moves_q_by_alpha_times_the_td_error() -> None:
    agent = make_agent("tiles", config=QLearningConfig(learning_rate=0.2, discount=0.5))
    assert isinstance(agent, TileCodedQ) and agent.q.shape == (CODING.n_features, 6)
    rng = np.random.default_rng(0)
    decision = agent.act(0.9, 1.0, 1.0, rng)
    action = decision.dominant_action
    assert decision.dominant_state == PARTITION.dominant_state(0.9, 1.0) != GOAL_STATE
    np.testing.assert_array_equal(decision.command, agent.actions.twists[action])
    td = agent.update(decision, -1.0, 0.9, 1.0, terminal=True)
    assert td == -1.0 and agent.values(0.9, 1.0)[action] == pytest.approx(-0.2)
    assert np.count_nonzero(agent.q) == CODING.n_tilings  # only the active tiles of that action
    # Bootstrapped: target = r + gamma max_b Q(s', b); the next state's best action is worth 0.
    td = agent.update(decision, -1.0, 0.9, 1.0, terminal=False)
    assert td == pytest.approx(-1.0 + 0.5 * 0.0 - (-0.2))
    greedy = agent.greedy(0.9, 1.0)
    assert greedy.dominant_action != action  # a worse action than the untried ones now


def test_the_goal_cell_sends_no_command_and_learns_nothing() -> None:
    agent = make_agent("tiles")
    decision = agent.act(0.1, 0.0, 1.0, np.random.default_rng(1))
    assert decision.dominant_state == GOAL_STATE and decision.dominant_action == NO_ACTION
    assert not decision.command.any()
    assert agent.update(decision, -1.0, 0.1, 0.0, terminal=False) == 0.0 and not agent.q.any()
    away = agent.act(0.9, 1.0, 0.0, np.random.default_rng(1))
    agent.update(away, -1.0, 0.1, 0.0, terminal=False)  # into the goal: worth 0, not Q there
    assert agent.values(0.9, 1.0)[away.dominant_action] == pytest.approx(-0.1)


def test_train_and_evaluate_with_tiles_and_its_logs(tmp_path, capsys) -> None:
    from omniq.logs.reader import read_episode

    out, logs = tmp_path / "tiles", tmp_path / "logs"
    args = ["train", "--method", "tiles", "--seed", "2", "--episodes", "3", "--continuation", "0"]
    assert main([*args, "--out", str(out), "--quiet", "--no-log"]) == 0
    assert sorted(p.name for p in out.glob("[!.]*")) == ["policy.json", "tile_weights.npz"]
    with np.load(out / "tile_weights.npz") as archive:
        weights = archive["weights"]
    assert weights.shape == (CODING.n_features, 6) and weights.any()
    meta = json.loads((out / "policy.json").read_text())
    assert meta["method"] == "tiles" and meta["format_version"] == 2 and meta["state_vector"] == "tiles"
    capsys.readouterr()
    evaluate = ["evaluate", str(out), "--test-set", "1", "--target-time-limit", "3", "--logdir", str(logs)]
    assert main([*evaluate, "--json", "--quiet"]) == 0
    (test1,) = json.loads(capsys.readouterr().out)["sets"]
    assert test1["targets"] == 7 and 0.0 <= test1["sct"] <= 1.0
    (log_file,) = logs.glob("evaluate-tiles-seed2-*/Test1.mcap")
    log = read_episode(log_file)
    assert log.metadata["state_vector"] == "tiles" and len(log.metadata["state_names"]) == 16
    for step in log.steps[:20]:
        tiles = CODING.active(step.distance, step.angle)
        np.testing.assert_array_equal(np.flatnonzero(step.memberships), tiles)
        np.testing.assert_allclose(step.weights, step.memberships / CODING.n_tilings)
        assert step.dominant_state == PARTITION.dominant_state(step.distance, step.angle)
    assert main(["policy-table", str(out)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert "tiles s2" in table[0] and len(table) == 2 + 16 and table[2] == "| S1 | FIN |"
