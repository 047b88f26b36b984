"""experiments/sb3_baselines.py's glue (the v1 env as the agents see it, log-spaced checkpoints on the
curve sets, the search's choice on the tuning sets, resumable seeds, the final evaluation, results.json
and RUN.md), driven by hand-written stand-ins for an SB3 model and its training: no torch, no SB3."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the gym extra; SB3 and torch are not needed

from omniq.learning.agents import ACTION_NAMES  # noqa: E402
from omniq.study.design.tuning import DEFAULT_VALIDATION_SETS  # noqa: E402
from omniq.task import evaluation  # noqa: E402 - not TestSet itself, which pytest would try to collect
from omniq.task.target_sets import shipped_generated_sets  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "sb3_baselines.py"
_spec = importlib.util.spec_from_file_location("sb3_baselines", SCRIPT)
sb3 = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sb3)

SETS = [evaluation.TestSet("Ahead", ((1.0, 0.0),)), evaluation.TestSet("Left", ((0.0, 1.0),))]
TUNING = [evaluation.TestSet("Behind", ((-1.0, 0.0),))]  # stand-ins for the tuning sets: apart from SETS
BUDGET_5000 = Path(__file__).resolve().parents[1] / "findings" / "budget-5000" / "results.json"


class Pursuit:
    """A stand-in model that turns towards the target, then drives forward; `skill` 0 only drives forward."""

    def __init__(self, skill: float = 1.0) -> None:
        self.skill = skill

    def predict(self, obs: np.ndarray, deterministic: bool = False):
        assert deterministic and obs.shape == (2,)
        angle, _distance = obs  # FlattenObservation's sorted keys: target_angle, target_distance
        turn = self.skill > 0 and abs(angle) >= np.pi / 8
        name = "FWD" if not turn else "CCW" if angle > 0 else "CW"
        return np.array(ACTION_NAMES.index(name)), None  # as SB3: an action array and a (recurrent) state

    def save(self, file) -> None:  # as SB3's: into an open binary file
        file.write(json.dumps({"skill": self.skill}).encode())


def load_pursuit(algo: str, path: Path) -> Pursuit:
    """A loader as `sb3.load`, of what `Pursuit.save` wrote."""
    return Pursuit(json.loads(path.read_bytes())["skill"])


def fake_trainer(calls: list):
    """A trainer as `sb3.train`: a stand-in model (pursuing where the config's gamma is 0.9), the
    checkpoints called at the log-spaced steps, a made-up wall time."""

    def trainer(algo, config, seed, steps, at, checkpoint):
        calls.append((algo, config, seed, steps, list(at)))
        model = Pursuit(1.0 if config.get("gamma") == 0.9 else 0.0)
        for step in at:
            checkpoint(model, step)
        return model, 10.0

    return trainer


@pytest.fixture(autouse=True)
def short_validation(monkeypatch):
    monkeypatch.setattr(sb3, "curve_sets", lambda: SETS)
    monkeypatch.setattr(sb3, "tuning_sets", lambda: TUNING)


def test_agents_see_what_the_paper_learners_see_on_one_target_episodes() -> None:
    env = sb3.make_env("dqn")
    assert env.observation_space.shape == (2,) and env.action_space == gymnasium.spaces.Discrete(6)
    assert sb3.make_env("sac").action_space == gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32)
    obs, info = env.reset(seed=5)
    assert info["targets"] == 1 and 0.5 <= obs[1] <= 1.5  # the random-target distribution
    assert env.unwrapped.spec.id == "omniq/TargetReaching-v1"


def test_the_search_is_stated_with_the_defaults_and_checkpoints_are_log_spaced() -> None:
    for algo in ("dqn", "ppo"):
        assert len(sb3.SEARCH[algo]) >= 6 and sb3.SEARCH[algo]["defaults"] == {}
    assert sb3.TUNE_SEEDS == (0, 1) and sb3.TUNE_STEPS == 30_000
    assert len(sb3.FINAL_SEEDS) == 5 and not set(sb3.FINAL_SEEDS) & set(sb3.TUNE_SEEDS)
    assert sb3.FINAL_STEPS >= 150_000
    steps = sb3.checkpoint_steps(30_000)
    assert steps == [500, 1_000, 2_000, 5_000, 10_000, 20_000, 30_000]  # 1-2-5 from 500, the budget last
    final = sb3.checkpoint_steps(150_000, tabular=True)
    assert final[0] == 500 and final[-1] == 150_000 and set(steps[:-1]) < set(final)
    assert {s for s in sb3.TABULAR_CHECKPOINTS if s >= 500} < set(final)  # the tabular curves' points
    assert sb3.checkpoint_steps(300) == [300] and sb3.checkpoint_steps(1_000, tabular=True) == [500, 1_000]


def test_the_tabular_checkpoints_are_the_budget_5000_study_s() -> None:
    curves = json.loads(BUDGET_5000.read_text())["analysis"]["curves"]["variants"]
    assert {tuple(v["control_steps"]) for v in curves.values()} == {sb3.TABULAR_CHECKPOINTS}


def test_curves_and_selection_use_the_tabular_protocol_s_sets(monkeypatch) -> None:
    monkeypatch.undo()  # the real sets
    validation = shipped_generated_sets("validation")
    tuning, curves = sb3.tuning_sets(), sb3.curve_sets()
    assert tuning == validation[:DEFAULT_VALIDATION_SETS] and len(curves) == 4
    assert not {s.name for s in tuning} & {s.name for s in curves}  # curves never score what selects
    assert [s.name for s in curves] == [s.name for s in validation[4:8]]  # the tabular curves' 5-8


def test_a_validation_point_is_the_tabular_protocol() -> None:
    good, bad = (sb3.validation_point(Pursuit(s), "dqn", 500, SETS) for s in (1.0, 0.0))
    assert good["control_steps"] == 500 and good["success"] == 1.0 and 0 < good["score"] <= 1
    assert bad["success"] == 0.5 and bad["score"] < good["score"]  # forward only misses "Left"
    assert bad["sets"]["Left"] == 0 and bad["score"] == pytest.approx(bad["sets"]["Ahead"] / 2, abs=1e-6)
    assert sb3.late_score([{"score": s} for s in (0.0, 0.0, 0.0, 0.4, 0.8, 0.6, 0.9, 1.0)]) == 0.95


def test_tuning_resumes_and_selects_on_the_tuning_sets_not_the_curves(tmp_path: Path) -> None:
    calls: list = []
    out, log = tmp_path / "deep", lambda line: None
    out.mkdir()
    configs = ["defaults", "study"]
    sb3.tune(out, "dqn", configs, (0, 1), 1_000, fake_trainer(calls), log)
    assert len(calls) == 4 and {c[3] for c in calls} == {1_000} and calls[0][4] == [500, 1_000]
    sb3.tune(out, "dqn", configs, (0, 1), 1_000, fake_trainer(calls), log)  # a rerun: every seed done
    assert len(calls) == 4
    path = out / "tune" / "dqn" / "defaults" / "seed-1.json"
    report = json.loads(path.read_text())
    assert [p["control_steps"] for p in report["curve"]] == [500, 1_000]
    assert report["env_steps_per_s"] == 100.0 and report["curve_sets"] == ["Ahead", "Left"]
    assert set(report["curve"][-1]["sets"]) == {"Ahead", "Left"} and set(report["selection"]["sets"]) == {
        "Behind"
    }
    assert report["selection"]["control_steps"] == 1_000 and report["selection"]["score"] == 0  # forward only
    table = sb3.tuning_table(out / "tune" / "dqn", sb3.SEARCH["dqn"])
    assert table["study"]["mean"] > 0 and table["defaults"]["mean"] == 0
    assert sb3.best_config(out, "dqn") == "study"  # the pursuing stand-in (gamma 0.9)
    for seed in (0, 1):  # the same curves, a higher selection score: the choice follows the selection
        path = out / "tune" / "dqn" / "defaults" / f"seed-{seed}.json"
        report = json.loads(path.read_text())
        path.write_text(json.dumps({**report, "selection": {**report["selection"], "score": 1.0}}))
    assert sb3.best_config(out, "dqn") == "defaults"
    assert (
        sb3.tuning_table(out / "tune" / "dqn", sb3.SEARCH["dqn"])["defaults"]["late_scores"]
        == table["defaults"]["late_scores"]
    )


def test_final_evaluates_each_fresh_seed_and_resumes_from_its_saved_model(
    tmp_path: Path, monkeypatch
) -> None:
    calls: list = []
    out, log = tmp_path / "deep", lambda line: None
    out.mkdir()
    evaluation = {"test_sets": SETS, "generated_sets": SETS[:1], "log_dir": tmp_path / "logs"}
    real = sb3.omniq.evaluate_policy

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # the run killed in the seed's evaluation

    monkeypatch.setattr(sb3.omniq, "evaluate_policy", killed)
    with pytest.raises(KeyboardInterrupt):
        sb3.final(out, "dqn", "study", (100,), 5_000, fake_trainer(calls), log, evaluation, load_pursuit)
    folder = out / "final" / "dqn"
    assert sorted(p.name for p in folder.iterdir()) == ["model-seed-100.zip", "trained-seed-100.json"]
    assert (
        calls[0][4]
        == sb3.checkpoint_steps(5_000, tabular=True)
        == [500, 1_000, 1_500, 2_000, 3_000, 4_000, 5_000]
    )
    monkeypatch.setattr(sb3.omniq, "evaluate_policy", real)
    sb3.final(out, "dqn", "study", (100,), 5_000, fake_trainer(calls), log, evaluation, load_pursuit)
    assert len(calls) == 1  # evaluated from the saved model, not trained again
    assert sorted(p.name for p in folder.iterdir()) == ["model-seed-100.zip", "seed-100.json"]
    seed = json.loads((folder / "seed-100.json").read_text())
    assert seed["config"] == "study" and seed["sct"][0] > 0 and seed["evaluation"]["generated"]["sets"] == 1
    assert [p["control_steps"] for p in seed["curve"]] == calls[0][4]
    assert len(list((tmp_path / "logs").rglob("*.mcap"))) == 2  # the seed's test sets, logged
    sb3.final(out, "dqn", "study", (100,), 5_000, fake_trainer(calls), log, evaluation, load_pursuit)
    assert len(calls) == 1  # done already
    results = sb3.pool(out)
    final = results["algorithms"]["dqn"]["final"]
    assert final["seeds"] == [100] and final["scores"]["targets_reached"]["point"] == 1.0
    md = (out / "RUN.md").read_text()
    assert "| dqn | study | 1 | 5,000 |" in md and "sb3_baselines.py final --algo dqn" in md


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert sb3.main(["tune", "--out", str(foreign)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert sb3.main(["final", "--out", str(tmp_path / "none")]) == 2
    assert "holds no tuning of dqn" in capsys.readouterr().err
    assert sb3.main(["tune", "--configs", "nope", "--out", str(tmp_path / "none")]) == 2
    assert "no configuration" in capsys.readouterr().err
    assert sb3.main(["pool", "--out", str(tmp_path / "none")]) == 2
    assert not (tmp_path / "none").exists()


def test_the_glue_needs_no_torch() -> None:
    assert "torch" not in sys.modules and "stable_baselines3" not in sys.modules
