"""A re-analysis (a rerun of a study whose every job is in the store) keeps the computing run's
costs in results.json and in the report, and says so; without that run's results.json it says
what the job records hold."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from omniq.files import strict_json
from omniq.study.base.records import RunSummary
from omniq.study.design.study import MAIN, StudyConfig, config_dict
from omniq.study.reproduce import RESULTS_FORMAT_VERSION, computing_run, reproduce
from omniq.study.run.engine import EngineOptions
from omniq.task.env import TaskConfig

COSTS = ("physics_steps", "bare_steps_per_s", "bare_steps_per_s_end", "workers", "wall_time_s")


def _config() -> StudyConfig:
    """The smallest study: one conventional seed for one episode, and the oracle, on Test1 at 1 s a target."""
    quick = StudyConfig.quick(seeds=1, workers=1, variants=MAIN[:1])
    return replace(
        quick,
        max_episodes=1,
        continuation_episodes=0,
        generated_sets=0,
        long_target_time_limit=None,
        log=False,
        task=TaskConfig(target_time_limit=1.0),
    )


def _run(config: StudyConfig, out, workers: int = 1) -> dict:
    reproduce(config, out, options=EngineOptions(workers=workers, bare_seconds=0.05), video=False)
    return json.loads((out / "results.json").read_text())


def _results(tmp_path, config: StudyConfig, engine: RunSummary):
    data = {"study": {"config": config_dict(config), "engine": engine.as_dict()}}
    (tmp_path / "results.json").write_text(strict_json({"format_version": RESULTS_FORMAT_VERSION, **data}))
    return tmp_path


def test_the_computing_run_is_the_same_studys_with_costs(tmp_path) -> None:
    """(fast) Which earlier summary a re-analysis keeps: the same study's (workers and worlds aside),
    one that computed something; its costs move, the counts stay."""
    config = _config()
    ran = RunSummary(
        "local", 2, 4, jobs=2, computed=2, physics_steps=900, bare_steps_per_s=10.0, wall_time_s=50.0
    )
    assert computing_run(tmp_path, config) is None  # no results.json
    assert computing_run(_results(tmp_path, config, ran), replace(config, workers=7, worlds=2)) == ran
    assert computing_run(_results(tmp_path, config, ran), replace(config, seeds=2)) is None
    assert computing_run(_results(tmp_path, config, RunSummary("local", 2, jobs=2, reused=2)), config) is None
    (tmp_path / "results.json").write_text("{")
    assert computing_run(tmp_path, config) is None
    again = RunSummary("local", 1, jobs=2, reused=2, store="s")
    again.keep_costs(ran)
    assert (again.workers, again.worlds, again.physics_steps, again.wall_time_s) == (2, 4, 900, 50.0)
    assert (again.jobs, again.reused, again.computed, again.store) == (2, 2, 0, "s")
    assert again.as_dict()["costs_kept"] is True and "costs_kept" not in ran.as_dict()
    assert again.efficiency == ran.efficiency == pytest.approx(900 / (10.0 * 2) / 50.0)


@pytest.mark.slow  # four tiny studies: a minute or two here
def test_a_reanalysis_keeps_the_computing_runs_costs(tmp_path) -> None:
    config, out = _config(), tmp_path / "study"
    first = _run(config, out)
    assert first["computed"] == 2 and first["physics_steps"] > 0 and first["wall_time_s"] > 0
    assert "costs_kept" not in first["study"]["engine"]
    for again in (_run(config, out, workers=2), _run(config, out)):  # a re-analysis, and one of it
        assert again["computed"] == 0 and again["study"]["engine"]["reused"] == 2
        assert {k: again[k] for k in COSTS} == {k: first[k] for k in COSTS}
        rounded = (
            first["physics_steps"] / (first["bare_steps_per_s"] * first["workers"]) / first["wall_time_s"]
        )
        assert again["efficiency"] == pytest.approx(rounded, abs=1e-4)  # from the stored (rounded) costs
        assert again["study"]["engine"]["costs_kept"] is True
        assert again["study"]["engine"]["wall_time_s"] == first["wall_time_s"]
        report = (out / "report.md").read_text()
        assert "A re-analysis: every job came from the store" in report and "Efficiency" in report
    (out / "results.json").unlink()  # no computing run to keep: what the records say
    bare = _run(config, out)
    assert bare["physics_steps"] == 0 and bare["wall_time_s"] == 0
    assert bare["physics_steps_all_jobs"] == first["physics_steps"]
    report = (out / "report.md").read_text()
    assert "Every job came from the store: " in report and "A re-analysis" not in report


@pytest.mark.slow
def test_another_studys_results_are_not_kept(tmp_path) -> None:
    config, out = _config(), tmp_path / "study"
    _run(config, out)
    other = replace(config, task=TaskConfig(target_time_limit=1.5))  # other jobs, computed
    assert _run(other, out)["computed"] == 2
    again = _run(replace(config, task=TaskConfig(target_time_limit=1.0)), out)  # its jobs in the store
    assert again["computed"] == 0 and again["physics_steps"] == 0  # the results.json was the other's
