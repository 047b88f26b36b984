"""`omniq tune`: the grid sampler's trials, specs refused naming the key, the same trial keys from the
same spec, a tuning that resumes computing nothing, the tpe sampler's ask and tell (on a stand-in study
that records them, and on Optuna where it is installed), each method's defaults always a trial, and its
best the highest re-score of its top 3 trials on fresh seeds.

Most tests stand a fake engine in for `run_specs` (synthetic records whose SCT is a known function of
the trial's values, or of the values and the seed); the resume test and the slow command-line test run real jobs, the smallest that
exercise the engine: one curriculum episode, no continuation, one validation set, 1 s per target."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import asdict, replace
from pathlib import Path

import pytest

from omniq.cli import main
from omniq.errors import ConfigError
from omniq.learning.config import QLearningConfig
from omniq.study.analysis.tuning import (
    SeedResult,
    TrialResult,
    TuningResult,
    best_trials,
    paired_configurations,
)
from omniq.study.base.records import (
    EpisodeHistory,
    FailedJob,
    JobRecord,
    RunSummary,
    SetRecord,
    TrainingRecord,
)
from omniq.study.design.rescoring import rescore_trial, tuning_trials
from omniq.study.design.tuning import load_tune, parse_tune
from omniq.study.report.tuning import write_tuning
from omniq.study.run.engine import EngineOptions
from omniq.study.run.store import JobStore
from omniq.study.run.tuning import OPTUNA_MISSING, check_optuna
from omniq.study.tuning import first_round, load_best, planned_jobs, run_tuning
from omniq.task.target_sets import shipped_generated_sets

SRC = str(Path(__file__).resolve().parents[2] / "src")
SPECS = Path(__file__).resolve().parents[2] / "experiments" / "tune"
TINY = {"max_episodes": 1, "continuation_episodes": 0}
FAST_TASK = {"target_time_limit": 1.0}


def grid(**changes) -> dict:
    spec = {
        "name": "g",
        "methods": ["conventional", "fuzzy"],
        "seeds": 3,
        "space": {"learning_rate": [0.1, 0.3], "discount": [0.8, 0.9, 0.95]},
        "validation_sets": 2,
        "training": dict(TINY),
    }
    return {**spec, **changes}


def tpe(**changes) -> dict:
    spec = {
        "name": "t",
        "methods": ["conventional", "fuzzy"],
        "seeds": 3,
        "sampler": "tpe",
        "trials": 5,
        "batch": 2,
        "space": {"learning_rate": {"low": 0.01, "high": 0.5, "log": True}, "discount": [0.5, 0.99]},
        "validation_sets": 2,
        "training": dict(TINY),
    }
    return {**spec, **changes}


# -- a fake engine: SCT a known function of the values -------------------------------------------
def truth(spec) -> float:
    """The synthetic SCT of a job: best at learning_rate 0.3, discount 0.9; a little noise by seed."""
    q = spec.training.q
    return max(0.0, 0.9 - abs(q.learning_rate - 0.3) - abs(q.discount - 0.9)) + 0.01 * spec.seed


class FakeEngine:
    """Stands in for `run_specs`: records every call's jobs, returns synthetic records whose SCT is
    `sct(job)`; `fail`: keys of jobs that fail."""

    def __init__(self, fail: set[str] = frozenset(), sct=truth) -> None:
        self.calls: list[list] = []
        self.fail, self.sct = fail, sct

    def __call__(self, specs, store, options):
        self.calls.append(list(specs))
        progress = options.progress
        summary = RunSummary(options.engine, options.workers, jobs=len(specs))
        records = {}
        for n, spec in enumerate(specs):
            if spec.key in self.fail:
                summary.failed.append(FailedJob(spec.name, "physics unstable"))
                continue
            sct = self.sct(spec)
            sets = [
                SetRecord(
                    s.name,
                    10.0,
                    7,
                    7,
                    (1.0,) * 7,
                    (),
                    (0.0,) * 7,
                    "",
                    None,
                    (sct,) * 7,
                    (sct,) * 7,
                    (1.0,) * 7,
                )
                for s in spec.test_sets
            ]
            training = TrainingRecord("", 3, 3, 1, True, 0.1, EpisodeHistory([5, 6, 7], [], []), [])
            records[spec.key] = JobRecord(spec.label, spec.seed, sets, training, 0.1, sets, 100)
            summary.computed += 1
            if progress:
                progress(n + 1, len(specs), spec.name)
        return records, summary


def as_json(result: TuningResult) -> dict:
    """trials.json's and tune.json's content in one dict."""
    return {**result.trials_json(), **result.tune_json()}


class FakeTrial:
    def __init__(self, number: int, asks: list, fixed: dict) -> None:
        self.number, self.asks, self.fixed = number, asks, fixed

    def suggest_float(self, name, low, high, *, log=False):
        value = low + (high - low) * ((self.number * 0.37 + len(name) * 0.11) % 1.0)
        value = self.fixed.get(name, value)  # an enqueued trial's values, as Optuna gives them
        self.asks.append((self.number, name, low, high, log, value))
        return value


class FakeStudy:
    """Records what the glue asks and tells, like an Optuna study's ask/tell interface."""

    def __init__(self) -> None:
        self.asks: list = []
        self.tells: list = []
        self.trials: list[FakeTrial] = []
        self.queue: list[dict] = []

    def enqueue_trial(self, params, skip_if_exists=False):
        self.queue.append(dict(params))

    def ask(self) -> FakeTrial:
        trial = FakeTrial(len(self.trials), self.asks, self.queue.pop(0) if self.queue else {})
        self.trials.append(trial)
        return trial

    def tell(self, trial, value=None, *, state=None):
        self.tells.append((trial.number, value, state))


def factory(studies: list):
    def make(seed: int):
        study = FakeStudy()
        studies.append((seed, study))
        return study, "FAILED"

    return make


# -- the grid sampler -------------------------------------------------------------------------
def test_the_grid_gives_every_combination_per_method_on_the_validation_sets() -> None:
    spec = parse_tune(grid(), "spec.json")
    trials = spec.grid_trials()
    assert len(trials) == 12 and spec.trials_per_method == 6
    assert [t.label for t in trials[:3]] == [
        "conventional learning_rate=0.1, discount=0.8",
        "conventional learning_rate=0.1, discount=0.9",
        "conventional learning_rate=0.1, discount=0.95",
    ]
    assert {t.method for t in trials[6:]} == {"fuzzy"}
    validation = shipped_generated_sets("validation")[:2]
    test = {s.name for s in shipped_generated_sets("test")}
    for trial in trials:
        assert [j.seed for j in trial.jobs] == [0, 1, 2]
        for job in trial.jobs:
            assert job.kind == "policy" and not job.log
            assert list(job.test_sets) == validation and not {s.name for s in job.test_sets} & test
            assert job.training.max_episodes == 1 and job.training.continuation_episodes == 0
            assert job.training.q.learning_rate == dict(trial.values)["learning_rate"]
            assert job.training.q.discount == dict(trial.values)["discount"]
            assert job.training.q.epsilon_floor == 0.05  # not searched: the default
            assert job.training.method.value == trial.method
    assert [t.key for t in tuning_trials(spec)] == [t.key for t in trials]  # the defaults are in the grid
    other = parse_tune(grid(space={"learning_rate": [0.2, 0.3]}), "spec.json")
    added = tuning_trials(other)  # lr 0.1 is the default: its trial first, per method
    assert [t.label for t in added[:3]] == [
        "conventional learning_rate=0.1",
        "conventional learning_rate=0.2",
        "conventional learning_rate=0.3",
    ] and len(added) == 6
    assert added[0].jobs[0].training.q == QLearningConfig() and added[3].method == "fuzzy"
    assert [j.seed for j in rescore_trial(other, "fuzzy", {"learning_rate": 0.2}).jobs] == [3, 4, 5, 6, 7]


@pytest.mark.parametrize("path", sorted(SPECS.glob("*.json")), ids=lambda p: p.name)
def test_the_shipped_specs_are_valid(path) -> None:
    spec = load_tune(path)
    assert spec.seeds >= 3 and spec.trials_per_method >= 2
    if spec.sampler == "grid":
        assert len(spec.grid_trials()) == len(spec.methods) * spec.trials_per_method


def test_the_same_spec_gives_the_same_trial_keys() -> None:
    keys = [t.key for t in parse_tune(grid(), "a.json").grid_trials()]
    assert keys == [t.key for t in parse_tune(grid(), "b.json").grid_trials()]
    assert len(set(keys)) == len(keys)
    changed = parse_tune(grid(training={"max_episodes": 2, "continuation_episodes": 0}), "c.json")
    assert not set(keys) & {t.key for t in changed.grid_trials()}  # another budget: other jobs


@pytest.mark.parametrize(
    "change, message",
    [
        ({"colour": "red"}, "unknown key 'colour'"),
        ({"methods": ["bogus"]}, "methods must be a non-empty list"),
        ({"methods": ["fuzzy", "fuzzy"]}, "methods names 'fuzzy' twice"),
        ({"seeds": 2}, r"seeds must lie in \[3, 100\], got 2"),
        ({"seeds": True}, r"seeds must be a whole number in \[3, 100\]"),
        ({"space": {"alpha": [0.1]}}, "unknown key 'space.alpha'; known: learning_rate"),
        ({"space": {"learning_rate": []}}, "space.learning_rate must be a non-empty list"),
        ({"space": {"learning_rate": [0.1, 0.1]}}, "lists a value twice"),
        ({"space": {"discount": [1.5]}}, r"space.discount must lie in \[0, 1\]"),
        ({"space": {"discount": ["0.9"]}}, r"space.discount must be a number in \[0, 1\], got '0.9'"),
        ({"space": {}}, "space must be a non-empty object"),
        ({"sampler": "random"}, "sampler must be one of grid, tpe"),
        ({"trials": 4}, "trials is for the tpe sampler"),
        ({"validation_sets": 17}, r"validation_sets must lie in \[1, 16\]"),
        ({"training": {"max_episodes": 0}}, "max_episodes must be a whole number"),
        ({"training": {"max_episodes": "many"}}, "training.max_episodes must be a whole number, got 'many'"),
        ({"training": {"q": {}}}, "unknown key 'training.q'"),
        ({"training": {"warp": 1}}, "unknown key 'training.warp'; known: distance_breakpoints, max_episodes"),
        ({"task": {"target_time_limit": -1}}, "target_time_limit must be positive"),
        ({"log": "yes"}, "log must be true or false"),
    ],
)
def test_bad_grid_specs_are_refused_naming_the_key(change, message) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_tune(grid(**change), "spec.json")


@pytest.mark.parametrize(
    "change, message",
    [
        ({"trials": None}, r"trials must be a whole number in \[1, 1000\], got None"),
        ({"batch": 0}, r"batch must lie in \[1, 1000\]"),
        ({"space": {"learning_rate": [0.1, 0.2, 0.3]}}, "space.learning_rate must be a range"),
        ({"space": {"learning_rate": [0.3, 0.1]}}, "low must be below high"),
        ({"space": {"learning_rate": {"low": 0, "high": 0.5, "log": True}}}, "a log range needs low > 0"),
        ({"space": {"learning_rate": {"low": 0.1, "hi": 0.5}}}, "unknown key 'space.learning_rate.hi'"),
        ({"startup_trials": 5}, r"startup_trials \(5\) must be below trials \(5\)"),
        ({"startup_trials": -1}, r"startup_trials must lie in \[0, 1000\]"),
    ],
)
def test_bad_tpe_specs_are_refused_naming_the_key(change, message) -> None:
    data = tpe(**change)
    if change.get("trials", 1) is None:
        del data["trials"]
        message = "trials is missing"
    with pytest.raises(ConfigError, match=message):
        parse_tune(data, "spec.json")


def test_tpe_starts_after_its_start_up_trials_capped_below_the_trials() -> None:
    assert parse_tune(tpe(), "spec.json").startup_trials == 4  # Optuna's 10, capped at trials - 1 = 4
    spec = parse_tune(tpe(trials=24, startup_trials=4), "spec.json")
    assert spec.startup_trials == 4 and spec.identity()["startup_trials"] == 4
    assert parse_tune(tpe(trials=24), "spec.json").startup_trials == 10
    with pytest.raises(ConfigError, match="startup_trials is for the tpe sampler"):
        parse_tune(grid(startup_trials=2), "spec.json")
    pytest.importorskip("optuna")
    from omniq.study.run.tuning import optuna_study

    study, _ = optuna_study(0, startup_trials=3)
    assert study.sampler._n_startup_trials == 3  # what Optuna's TPE is told


def test_a_tpe_spec_whose_start_up_is_not_below_its_trials_is_refused_in_one_line(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(tpe(startup_trials=5)))
    assert main(["tune", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "startup_trials" in err and not (tmp_path / "out").exists()


def test_the_command_line_refuses_a_bad_spec_and_a_foreign_folder_in_one_line(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(grid(seeds=1)))
    assert main(["tune", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "seeds must lie in [3, 100], got 1" in err
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    good = tmp_path / "good.json"
    good.write_text(json.dumps(grid()))
    assert main(["tune", str(good), "--out", str(foreign)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "notes.txt" in err and (foreign / "notes.txt").read_text() == "keep me"


def test_the_tpe_sampler_without_optuna_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "optuna", None)  # import optuna raises ImportError
    with pytest.raises(ConfigError, match="needs Optuna"):
        check_optuna()
    path = tmp_path / "tpe.json"
    path.write_text(json.dumps(tpe()))
    assert main(["tune", str(path), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"omniq: error: {OPTUNA_MISSING}\n"
    assert not (tmp_path / "out").exists()


# -- running (a fake engine) --------------------------------------------------------------------
def test_grid_scores_and_the_best_is_the_highest_score(tmp_path) -> None:
    spec = parse_tune(grid(seeds=5), "spec.json")
    engine = FakeEngine()
    result = run_tuning(spec, JobStore(tmp_path / "store"), EngineOptions(workers=2), run=engine)
    results = as_json(result)
    assert [len(c) for c in engine.calls] == [2 * 6 * 5, 2 * 3 * 5]  # the grid at once, then the re-scoring
    assert {j.seed for j in engine.calls[1]} == {5, 6, 7, 8, 9} and result.rescore_seeds == (5, 6, 7, 8, 9)
    assert planned_jobs(spec) == 90
    trials = results["trials"]
    assert len(trials) == 12 and all(t["failed"] == [] for t in trials)
    first = trials[0]  # lr 0.1, discount 0.8: 0.9 - 0.2 - 0.1 = 0.6, + 0.01 seed
    assert [s["score"] for s in first["seeds"]] == pytest.approx([0.6, 0.61, 0.62, 0.63, 0.64])
    assert first["score"] == pytest.approx(0.62) and first["success"] == 1.0
    assert (
        first["seeds"][0]["training_steps"] == 18
        and first["training_steps"] == 18
        and first["q"]["epsilon_decay"] == 0.99
    )
    for method, entry in results["methods"].items():
        own = [t for t in trials if t["method"] == method]
        best = entry["best"]
        assert best["selection"]["score"] == max(t["score"] for t in own)
        assert best["values"] == {"learning_rate": 0.3, "discount": 0.9} and not best["default"]
        again = best["rescore"]  # 0.9 + 0.01 x the mean of seeds 5..9
        assert again["score"] == pytest.approx(0.97) and again["seeds"] == [5, 6, 7, 8, 9]
        assert again["interval"]["low"] <= again["score"] <= again["interval"]["high"]
        assert [r["values"]["discount"] for r in entry["rescored"]] == [0.9, 0.95, 0.8]  # the top 3
        default = next(t for t in own if t["values"] == {"learning_rate": 0.1, "discount": 0.9})
        assert default["default"] and sum(t["default"] for t in own) == 1
        assert entry["default"] == {
            "key": default["key"], "score": default["score"], "success": 1.0, "rescore": None
        }  # fmt: skip
    written = write_tuning(result, tmp_path / "out")
    tune = json.loads((tmp_path / "out" / "tune.json").read_text())
    assert tune["methods"]["fuzzy"]["best"] == results["methods"]["fuzzy"]["best"]
    assert tune["format_version"] == 2 and tune["rescore_seeds"] == [5, 6, 7, 8, 9]
    assert json.loads((tmp_path / "out" / "trials.json").read_text())["trials"] == trials
    assert written[-1].name == "sensitivity.png" and written[-1].stat().st_size > 20_000


def test_a_study_at_each_methods_best_trains_with_its_best_settings(tmp_path, capsys) -> None:
    from omniq.learning.config import QLearningConfig
    from omniq.study.design.study import VARIANT_SETS, StudyConfig
    from omniq.study.tuning import load_best

    spec = parse_tune(grid(training={"budget_steps": 40}), "spec.json")
    write_tuning(
        run_tuning(spec, JobStore(tmp_path / "store"), EngineOptions(workers=1), run=FakeEngine()),
        tmp_path / "t",
    )
    tuned, training = load_best(tmp_path / "t" / "tune.json")
    assert set(tuned) == {"conventional", "fuzzy"} and training["budget_steps"] == 40
    assert (tuned["fuzzy"].learning_rate, tuned["fuzzy"].discount) == (0.3, 0.9)  # FakeEngine's optimum
    config = StudyConfig(variants=VARIANT_SETS["main"], seeds=5, tuned=tuned, first_seed=100, budget_steps=40)
    jobs = {(s.label, s.seed): s for s in config.specs()[:-1]}
    assert sorted(jobs) == [(m, seed) for m in ("conventional", "fql", "fuzzy") for seed in range(100, 105)]
    assert (
        jobs["fuzzy", 100].training.q == tuned["fuzzy"] and jobs["fql", 100].training.q == QLearningConfig()
    )
    with pytest.raises(ConfigError, match="tuned names 'conventional-64'"):
        StudyConfig(variants=VARIANT_SETS["main"], tuned={"conventional-64": QLearningConfig()})
    base = ["reproduce", "--out", str(tmp_path / "out"), "--dry-run", "--variants", "main"]
    tune_json = str(tmp_path / "t" / "tune.json")
    unscored = json.loads(Path(tune_json).read_text())
    unscored["methods"]["fuzzy"]["best"] = None
    (tmp_path / "unscored.json").write_text(json.dumps(unscored))
    for args, message in (
        (["--tuned", tune_json], "tuned with budget_steps=40, this study trains with None"),
        (["--tuned", str(tmp_path / "t" / "trials.json")], "not an omniq tune.json (no 'methods')"),
        (["--tuned", str(tmp_path / "unscored.json")], "method fuzzy has no scored trial"),
        (["--tuned", str(tmp_path / "none.json")], "none.json"),
    ):
        assert main([*base, *args]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err
    assert main([*base, "--tuned", tune_json, "--budget-steps", "40", "--first-seed", "100"]) == 0
    plan = capsys.readouterr().out
    assert "fuzzy-seed100-" in plan and "-seed0-" not in plan and "fuzzy-literal" not in plan, plan


def made(key, method, score, seeds=3, lr=0.2):
    """A hand-made trial result: `seeds` seeds each scoring `score` on one set (None: a failed job)."""
    seed = SeedResult(0, "job", score or 0.0, score or 0.0, {"A": score or 0.0}, 1, 1, 1)
    q = QLearningConfig(learning_rate=lr)
    return TrialResult(key, method, 0, {"learning_rate": lr}, q, score, score, 1.0, [], [seed] * seeds)


def test_best_trials_picks_the_first_of_equal_scores_and_skips_failed_trials() -> None:
    trials = [
        made("a", "fuzzy", 0.4),
        made("b", "fuzzy", None),
        made("c", "fuzzy", 0.5),
        made("d", "fuzzy", 0.5),
        made("c", "fuzzy", 0.5),  # proposed twice: one trial
    ]
    rescores = {key: made(key + "'", "fuzzy", 0.3) for key in "acd"}  # equal re-scores
    chosen = {
        m: c.to_dict()
        for m, c in best_trials(trials + [made("e", "fql", None)], ["fuzzy", "fql"], rescores, 3).items()
    }
    fuzzy = chosen["fuzzy"]
    assert fuzzy["best"]["trial"] == "c" and fuzzy["trials"] == {"scored": 4, "all": 5}
    assert [r["trial"] for r in fuzzy["rescored"]] == ["c", "d", "a"]  # by selection score, c before d
    assert (
        fuzzy["best"]["rescore"]["interval"] is None
        and "fewer than 5" in fuzzy["best"]["rescore"]["interval_note"]
    )
    assert chosen["fql"]["best"] is None and fuzzy["default"] is None  # not the defaults


def test_paired_configurations_count_wins_at_the_values_every_method_shares() -> None:
    """Known answer: 3 shared configurations, fuzzy above conventional in 2 and tied in 1 (sign test over
    the 2 untied: p = 2 x 0.5^2 = 0.5); FQL's lone configuration (lr 0.9) is shared by no other method."""
    trials = [
        made("a", "conventional", 0.4, lr=0.1),
        made("b", "conventional", 0.5, lr=0.2),
        made("c", "conventional", 0.3, lr=0.3),
        made("d", "fuzzy", 0.6, lr=0.1),
        made("e", "fuzzy", 0.5, lr=0.2),
        made("f", "fuzzy", 0.7, lr=0.3),
        made("g", "fuzzy", None, lr=0.4),  # failed: no score, not a pair
        made("h", "conventional", 0.2, lr=0.4),
    ]
    paired = paired_configurations(trials, ["conventional", "fuzzy"])
    assert paired == {
        "reference": "conventional",
        "configurations": 3,
        "versus": {"fuzzy": {"higher": 2, "ties": 1, "sign_p_value": pytest.approx(0.5)}},
    }
    fql = paired_configurations([*trials, made("i", "fql", 0.9, lr=0.9)], ["conventional", "fuzzy", "fql"])
    assert fql["configurations"] == 0 and fql["versus"]["fql"] == {
        "higher": 0,
        "ties": 0,
        "sign_p_value": None,
    }


def test_the_best_is_the_highest_re_score_not_the_highest_selection_score() -> None:
    trials = [
        made("a", "fuzzy", 0.6),
        made("d", "fuzzy", 0.5, lr=0.1),
        made("c", "fuzzy", 0.55),
        made("z", "fuzzy", 0.1),
    ]
    rescores = {
        "a": made("a2", "fuzzy", 0.40, 5),
        "c": made("c2", "fuzzy", 0.45, 5),
        "d": made("d2", "fuzzy", 0.52, 5),
    }
    choice = best_trials(trials, ["fuzzy"], rescores, 3)["fuzzy"]
    entry = choice.to_dict()
    assert [b.trial.key for b in choice.rescored] == ["a", "c", "d"]  # z is not among the top 3
    best = entry["best"]
    assert best["trial"] == "d" and best["default"] and best["q"] == asdict(QLearningConfig())
    assert best["selection"]["score"] == 0.5 and best["rescore"]["score"] == pytest.approx(0.52)
    assert best["rescore"]["key"] == "d2" and best["rescore"]["interval"]["point"] == pytest.approx(0.52)
    assert entry["default"] == {"key": "d", "score": 0.5, "success": 0.5, "rescore": pytest.approx(0.52)}
    failed = {**rescores, "d": replace(rescores["d"], score=None, failed=["seed 4: physics unstable"])}
    assert best_trials(trials, ["fuzzy"], failed, 3)["fuzzy"].best.trial.key == "c"  # a failed re-score: out


def test_a_grid_tuning_names_the_best_by_its_re_score(tmp_path) -> None:
    def sct(job):  # on the spec's seeds (0-2) discount 0.9 wins; on fresh seeds (5-9) 0.95 does
        fresh = job.seed >= 3 and job.training.q.discount == 0.95
        return truth(job) + (0.2 if fresh else 0.0)

    spec = parse_tune(
        grid(methods=["fuzzy"], space={"learning_rate": [0.3], "discount": [0.8, 0.9, 0.95, 0.99]}), "s.json"
    )
    result = run_tuning(spec, JobStore(tmp_path / "store"), EngineOptions(workers=1), run=FakeEngine(sct=sct))
    trials = result.trials_json()["trials"]
    assert [t["values"] for t in trials[:1]] == [{"learning_rate": 0.1, "discount": 0.9}] and trials[0][
        "default"
    ]
    assert len(trials) == 5 and len(result.trials_json()["rescores"]) == 3  # the defaults' trial and the grid
    fuzzy = result.tune_json()["methods"]["fuzzy"]
    assert max(trials, key=lambda t: t["score"])["values"]["discount"] == 0.9  # the selection's best
    assert fuzzy["best"]["values"] == {"learning_rate": 0.3, "discount": 0.95}  # the re-score's best
    assert fuzzy["best"]["rescore"]["score"] > fuzzy["best"]["selection"]["score"]
    assert fuzzy["default"]["key"] == trials[0]["key"] and fuzzy["default"]["rescore"] is None
    write_tuning(result, tmp_path / "t")
    tuned, _ = load_best(tmp_path / "t" / "tune.json")  # reproduce --tuned takes the re-score's best
    assert (tuned["fuzzy"].learning_rate, tuned["fuzzy"].discount) == (0.3, 0.95)


def test_a_trial_with_a_failed_job_has_no_score(tmp_path) -> None:
    spec = parse_tune(grid(), "spec.json")
    doomed = spec.grid_trials()[0].jobs[1]
    results = as_json(
        run_tuning(spec, JobStore(tmp_path / "store"), EngineOptions(workers=1), run=FakeEngine({doomed.key}))
    )
    first = results["trials"][0]
    assert first["score"] is None and first["failed"] == ["seed 1: not computed"] and len(first["seeds"]) == 2
    assert results["methods"]["conventional"]["best"]["trial"] != first["key"]


def test_tpe_asks_in_rounds_and_tells_each_trial_its_score(tmp_path) -> None:
    spec = parse_tune(tpe(seed=7), "spec.json")
    studies: list = []
    engine = FakeEngine()
    seen: list = []
    options = EngineOptions(workers=2, progress=lambda d, t, w: seen.append((d, t)))
    results = as_json(
        run_tuning(spec, JobStore(tmp_path / "store"), options, run=engine, study_factory=factory(studies))
    )
    assert [seed for seed, _ in studies] == [7, 7]  # one study per method, the spec's seed
    assert [len(call) for call in engine.calls] == [
        2 * 2 * 3,
        2 * 2 * 3,
        2 * 1 * 3,
        2 * 3 * 5,
    ]  # + re-scoring
    trials = results["trials"]
    assert [(t["method"], t["round"]) for t in trials] == [
        ("conventional", 0), ("conventional", 0), ("fuzzy", 0), ("fuzzy", 0),
        ("conventional", 1), ("conventional", 1), ("fuzzy", 1), ("fuzzy", 1),
        ("conventional", 2), ("fuzzy", 2),
    ]  # fmt: skip
    for (_, study), method in zip(studies, spec.methods):
        own = [t for t in trials if t["method"] == method]
        assert [(n, value) for n, value, _ in study.tells] == [(n, t["score"]) for n, t in enumerate(own)]
        asked = {(n, name): (low, high, log, v) for n, name, low, high, log, v in study.asks}
        assert asked[(0, "learning_rate")][:3] == (0.01, 0.5, True) and asked[(0, "discount")][:3] == (
            0.5,
            0.99,
            False,
        )
        assert own[0]["values"] == {"learning_rate": 0.1, "discount": 0.9} and own[0]["default"]  # enqueued
        assert not any(t["default"] for t in own[1:])
        for n, t in enumerate(own):
            assert t["values"] == {
                "learning_rate": asked[(n, "learning_rate")][3],
                "discount": asked[(n, "discount")][3],
            }
    # every round's asks come before its jobs run, its tells after: a told trial's score is known
    assert seen[-1] == (60, 60)  # 2 methods x 5 trials x 3 seeds, and 2 x 3 x 5 re-scoring
    fuzzy = results["methods"]["fuzzy"]
    assert fuzzy["best"]["selection"]["score"] == max(t["score"] for t in trials if t["method"] == "fuzzy")
    assert fuzzy["default"]["key"] == next(t["key"] for t in trials if t["method"] == "fuzzy")


def test_the_first_round_is_what_a_run_proposes_first(tmp_path) -> None:
    spec = parse_tune(tpe(), "spec.json")
    first = first_round(spec, factory([]))
    results = as_json(
        run_tuning(
            spec,
            JobStore(tmp_path / "store"),
            EngineOptions(workers=1),
            run=FakeEngine(),
            study_factory=factory([]),
        )
    )
    assert [t.key for t in first] == [t["key"] for t in results["trials"] if t["round"] == 0]


def test_tpe_tells_a_failed_trial_as_failed(tmp_path) -> None:
    spec = parse_tune(tpe(trials=2, batch=2, methods=["fuzzy"]), "spec.json")
    studies: list = []
    first = FakeEngine()
    run_tuning(
        spec, JobStore(tmp_path / "a"), EngineOptions(workers=1), run=first, study_factory=factory(studies)
    )
    doomed = first.calls[0][4]  # trial 1, seed 1
    studies.clear()
    run_tuning(
        spec,
        JobStore(tmp_path / "b"),
        EngineOptions(workers=1),
        run=FakeEngine({doomed.key}),
        study_factory=factory(studies),
    )
    ((_, study),) = studies
    assert study.tells[0][2] is None and study.tells[1] == (1, None, "FAILED")


def test_tpe_on_optuna_proposes_the_same_trials_again(tmp_path) -> None:
    pytest.importorskip("optuna")
    spec = parse_tune(tpe(trials=12, batch=4, methods=["fuzzy"], seed=3), "spec.json")
    one = as_json(run_tuning(spec, JobStore(tmp_path / "a"), EngineOptions(workers=1), run=FakeEngine()))
    two = as_json(run_tuning(spec, JobStore(tmp_path / "b"), EngineOptions(workers=1), run=FakeEngine()))
    assert [t["key"] for t in one["trials"]] == [t["key"] for t in two["trials"]]
    values = [tuple(t["values"].values()) for t in one["trials"]]
    assert len(set(values)) == 12 and values[0] == (0.1, 0.9)  # the defaults first, enqueued on Optuna
    for lr, discount in values:
        assert 0.01 <= lr <= 0.5 and 0.5 <= discount <= 0.99
    other = as_json(
        run_tuning(
            replace(spec, seed=4), JobStore(tmp_path / "c"), EngineOptions(workers=1), run=FakeEngine()
        )
    )
    assert [t["key"] for t in other["trials"]] != [t["key"] for t in one["trials"]]


# -- the real engine ------------------------------------------------------------------------------
def test_a_tuning_resumes_computing_nothing_the_second_time(tmp_path) -> None:
    data = grid(methods=["conventional"], space={"learning_rate": [0.1]}, validation_sets=1, task=FAST_TASK)
    spec = parse_tune(data, "spec.json")  # one trial, the defaults: 3 jobs, and 5 re-scoring them
    store = JobStore(tmp_path / "store")
    first = as_json(run_tuning(spec, store, EngineOptions(workers=1, bare_seconds=0.01)))
    assert first["engine"]["computed"] == 8 and first["engine"]["reused"] == 0
    again = as_json(
        run_tuning(parse_tune(data, "again.json"), store, EngineOptions(workers=1, bare_seconds=0.01))
    )
    assert again["engine"]["computed"] == 0 and again["engine"]["reused"] == 8
    assert again["trials"] == first["trials"]


@pytest.mark.slow
def test_the_command_line_runs_resumes_and_writes_its_outputs(tmp_path) -> None:
    data = grid(methods=["fuzzy"], space={"learning_rate": [0.1, 0.3]}, validation_sets=1, task=FAST_TASK)
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(data))
    env = {"PYTHONPATH": SRC, "PATH": "/usr/bin:/bin"}
    run = [sys.executable, "-m", "omniq", "tune", str(path), "--out", str(tmp_path / "out")]
    dry = subprocess.run([*run, "--dry-run"], capture_output=True, text=True, env=env, timeout=120)
    assert (
        dry.returncode == 0
        and "2 trials (1 method x 2, the defaults' among them), 6 jobs, 0 already" in dry.stdout
    )
    assert "re-scoring: each method's top 3 on 5 fresh seeds (3..7), 10 jobs at most" in dry.stdout
    done = subprocess.run(
        [*run, "--quiet", "--workers", "2"], capture_output=True, text=True, env=env, timeout=600
    )
    assert done.returncode == 0, done.stderr
    out = tmp_path / "out"
    assert {p.name for p in out.iterdir()} >= {"trials.json", "tune.json", "sensitivity.png", "store"}
    tune = json.loads((out / "tune.json").read_text())
    trials = json.loads((out / "trials.json").read_text())
    assert set(tune["methods"]) == {"fuzzy"} and trials["engine"]["computed"] == 6 + 10
    again = subprocess.run(
        [*run, "--quiet", "--workers", "2"], capture_output=True, text=True, env=env, timeout=300
    )
    assert again.returncode == 0, again.stderr
    assert json.loads((out / "trials.json").read_text())["engine"]["computed"] == 0
    assert json.loads((out / "tune.json").read_text())["methods"] == tune["methods"]
    dry = subprocess.run([*run, "--dry-run"], capture_output=True, text=True, env=env, timeout=120)
    assert "6 jobs, 6 already in the store" in dry.stdout


@pytest.mark.slow
def test_the_tpe_sampler_on_optuna_and_the_real_engine_resumes(tmp_path) -> None:
    optuna = pytest.importorskip("optuna")
    data = tpe(methods=["fuzzy"], trials=2, batch=1, validation_sets=1, task=FAST_TASK)
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(data))
    where = str(Path(optuna.__file__).resolve().parents[1])  # site-packages, or wherever it lies
    env = {"PYTHONPATH": f"{SRC}:{where}", "PATH": "/usr/bin:/bin"}
    run = [sys.executable, "-m", "omniq", "tune", str(path), "--out", str(tmp_path / "out")]
    dry = subprocess.run([*run, "--dry-run"], capture_output=True, text=True, env=env, timeout=120)
    assert dry.returncode == 0 and "the first of 2 round(s), 1 trials" in dry.stdout, dry.stderr
    done = subprocess.run(
        [*run, "--quiet", "--workers", "2"], capture_output=True, text=True, env=env, timeout=600
    )
    assert done.returncode == 0, done.stderr
    trials = json.loads((tmp_path / "out" / "trials.json").read_text())
    assert [t["round"] for t in trials["trials"]] == [0, 1] and trials["engine"]["computed"] == 6 + 10
    first_key = trials["trials"][0]["key"]
    assert first_key in dry.stdout
    again = subprocess.run(
        [*run, "--quiet", "--workers", "1"], capture_output=True, text=True, env=env, timeout=300
    )
    assert again.returncode == 0, again.stderr
    resumed = json.loads((tmp_path / "out" / "trials.json").read_text())
    assert resumed["engine"]["computed"] == 0 and resumed["trials"] == trials["trials"]


def test_the_help_explains_the_command(capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["tune", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert exit_.value.code == 0
    for words in ("validation sets", "trials.json", "tune.json", "sensitivity.png", "--engine", "--dry-run"):
        assert words in text


def test_the_job_cap_counts_the_defaults_trial_and_the_re_scoring() -> None:
    tens = [round(0.05 + 0.09 * k, 2) for k in range(10)]
    space = {"learning_rate": tens, "discount": tens, "epsilon_start": tens}  # 1,000 combinations
    with pytest.raises(ConfigError, match=r"100,115 jobs \(1 methods x \(1,001 trials x 100 seeds \+ 3 x 5"):
        parse_tune(grid(methods=["fuzzy"], seeds=100, space=space), "spec.json")  # 100,000 without them
    with pytest.raises(ConfigError, match="100,015 jobs"):  # tpe's defaults are one of its trials
        parse_tune(tpe(methods=["fuzzy"], seeds=100, trials=1000, batch=10), "spec.json")
    assert planned_jobs(parse_tune(tpe(), "spec.json")) == 2 * 5 * 3 + 2 * 3 * 5
    assert (
        planned_jobs(parse_tune(grid(space={"learning_rate": [0.2, 0.3]}), "s.json")) == 2 * 3 * 3 + 2 * 3 * 5
    )


def test_a_log_axis_is_labelled_in_plain_numbers_without_crowded_minor_labels() -> None:
    from matplotlib.figure import Figure

    from omniq.study.report.tuning import _plain_log_axis

    def labels(low: float, high: float) -> list[str]:
        ax = Figure().subplots()
        ax.plot([low, high], [0, 1])
        _plain_log_axis(ax, math.log10(high / low))
        ax.figure.canvas.draw()
        left, right = ax.get_xlim()
        assert not any(t.get_text() for t in ax.get_xticklabels(minor=True))
        return [t.get_text() for t in ax.get_xticklabels() if left <= t.get_position()[0] <= right]

    assert labels(0.012, 0.28) == ["0.02", "0.05", "0.1", "0.2"]
    assert labels(1e-4, 2.0) == ["0.0001", "0.001", "0.01", "0.1", "1"]  # wide: a label a decade
