"""experiments/sb3_baselines.py's glue (the env, a model as the study's controller, its scores, the
pooling, the output folder), driven by hand-written stand-ins for an SB3 model: no torch, no SB3."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the gym extra; SB3 and torch are not needed

from omniq.learning.agents import ACTION_NAMES  # noqa: E402
from omniq.logs.reader import read_episode  # noqa: E402
from omniq.study.external import oracle_runs  # noqa: E402
from omniq.task import evaluation  # noqa: E402 - not TestSet itself, which pytest would try to collect

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "sb3_baselines.py"
_spec = importlib.util.spec_from_file_location("sb3_baselines", SCRIPT)
sb3 = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb3)

SETS = [evaluation.TestSet("Ahead", ((1.0, 0.0),)), evaluation.TestSet("Left", ((0.0, 1.0),))]


class Fixed:
    """A stand-in model that always chooses one of Table IV's actions."""

    def __init__(self, name: str) -> None:
        self.index = ACTION_NAMES.index(name)

    def predict(self, obs: np.ndarray, deterministic: bool = False):
        assert deterministic and obs.shape == (2,)
        return np.array(self.index), None  # as SB3: an action array and a (recurrent) state


class Pursuit:
    """A stand-in model that turns towards the target, then drives forward."""

    def predict(self, obs: np.ndarray, deterministic: bool = False):
        angle, _distance = obs  # FlattenObservation's sorted keys: target_angle, target_distance
        name = "FWD" if abs(angle) < np.pi / 8 else "CCW" if angle > 0 else "CW"
        return np.array(ACTION_NAMES.index(name)), None


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The oracle, a forward-only stand-in and a pursuing one through the two short sets, logged."""
    logs = tmp_path_factory.mktemp("logs")
    oracle = oracle_runs(test_sets=SETS, log_dir=logs)
    forward = sb3.evaluate_model(Fixed("FWD"), label="fwd", oracle=oracle, test_sets=SETS, log_dir=logs)
    pursuit = sb3.evaluate_model(Pursuit(), label="pursuit", oracle=oracle, test_sets=SETS, log_dir=logs)
    return oracle, forward, pursuit


def test_the_agent_sees_what_the_paper_learners_see_and_acts_with_table_iv() -> None:
    env = sb3.make_env()
    assert env.observation_space.shape == (2,) and env.action_space == gymnasium.spaces.Discrete(6)
    obs, _ = env.reset()
    np.testing.assert_allclose(obs, [0.0, 1.0], atol=1e-6)  # the default target: 1 m straight ahead


def test_training_episodes_are_fresh_seven_target_sets_with_a_whole_set_time_limit() -> None:
    env = sb3.make_env(training_seed=3)
    firsts = []
    for episode in range(2):
        obs, info = env.reset()
        target = sb3.training_targets(3, episode).targets[0]
        assert info["targets"] == 7 and obs[1] == pytest.approx(np.hypot(*target), abs=1e-3)
        firsts.append(target)
    assert firsts[0] != firsts[1] and sb3.training_targets(3, 0) == sb3.training_targets(3, 0)
    assert sb3.training_targets(3, 0) != sb3.training_targets(4, 0)  # each run seed its own targets
    env.reset()
    for _ in range(84):  # turning on the spot: targets are missed every 20 s, the episode goes on
        *_, terminated, truncated, info = env.step(ACTION_NAMES.index("CW"))
        assert not (terminated or truncated)
    assert info["targets_missed"] >= 2


def test_a_record_and_a_log_per_set_scored_against_the_oracle(runs) -> None:
    oracle, (record, report), _ = runs
    assert [s.name for s in record.sets] == ["Ahead", "Left"] and [s.reached for s in record.sets] == [1, 0]
    for run in record.sets:
        actions = read_episode(run.log).step_field("dominant_action").astype(int)
        assert set(actions) == {ACTION_NAMES.index("FWD")}  # the model's index, logged as the learners'
    ahead, left = report["sets"]
    assert ahead["success"] == 1.0 and 0.0 < ahead["sct"] <= 1.0 and 0.0 < ahead["spl"] <= 1.0
    assert ahead["normalised"] == pytest.approx(1.0, abs=0.1)  # driving ahead is what the oracle does
    assert left["success"] == 0.0 and left["sct"] == 0.0 and left["elapsed_s"] == pytest.approx(20.0, abs=0.1)
    assert (
        report["scores"]["targets_reached"]["point"] == 0.5
        and report["scores"]["complete_runs"]["point"] == 0.5
    )
    assert "command_changes_per_step" in report["smoothness"]


def test_the_pursuer_scores_better_than_driving_forward(runs) -> None:
    _, (_, forward), (record, pursuit) = runs
    assert [s.reached for s in record.sets] == [1, 1]
    assert pursuit["scores"]["targets_reached"]["point"] == 1.0
    assert pursuit["scores"]["normalised_iqm"]["point"] < forward["scores"]["normalised_iqm"]["point"]
    assert pursuit["sets"][1]["sct"] > 0.0


def test_seeds_pool_into_the_study_scores_and_a_per_seed_mean(runs) -> None:
    oracle, (forward_record, forward), (pursuit_record, pursuit) = runs
    reports = [
        {"seed": 0, **forward, "record": forward_record.to_dict()},
        {"seed": 1, **pursuit, "record": pursuit_record.to_dict()},
    ]
    summary = json.loads(json.dumps(sb3.pooled(reports, oracle)))
    assert summary["seeds"] == [0, 1] and summary["mean"]["targets_reached"] == 0.75
    assert summary["mean"]["success"] == 0.75
    assert (
        summary["per_seed"]["1"]["command_changes_per_step"]
        == pursuit["smoothness"]["command_changes_per_step"]["point"]
    )
    assert (
        summary["scores"]["targets_reached"] == {"point": 0.75} and not summary["intervals"]
    )  # 2 seeds: no interval
    assert set(summary["smoothness"]["corners_per_m"]) == {"point"}


def test_the_out_folder_must_be_empty_or_its_own(tmp_path, capsys) -> None:
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert sb3.main(["--seeds", "0", "--out", str(foreign)]) == 2
    message = capsys.readouterr().err
    assert message.count("\n") == 1 and "not an sb3_baselines folder" in message
    other = tmp_path / "other"
    other.mkdir()
    (other / sb3.SETTINGS_FILE).write_text(json.dumps({"script": "sb3_baselines", "steps": 5}))
    assert sb3.main(["--seeds", "0", "--out", str(other)]) == 2
    assert "other settings" in capsys.readouterr().err
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert sb3.main(["--pool-only", "--seeds", "0", "--out", str(tmp_path / "none")]) == 2  # nothing to pool
    assert "holds no seed(s) [0] to pool" in capsys.readouterr().err
    assert sb3.main(["--evaluate-only", "--seeds", "0", "1", "--out", str(tmp_path / "none")]) == 2
    assert "holds no saved model and seed JSON of seed(s) [0, 1]" in capsys.readouterr().err


def test_the_glue_needs_no_torch() -> None:
    assert "torch" not in sys.modules and "stable_baselines3" not in sys.modules
