"""The study's checkpoints and budget (StudyConfig.checkpoint_every, budget_steps), the resolution
variant set (omniq reproduce --variants resolution) and a small real study with learning curves."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from omniq.errors import ConfigError
from omniq.study.design.study import POWERED_SEEDS, RESOLUTION, VARIANT_SETS, StudyConfig
from omniq.task.env import TaskConfig


def test_checkpoints_and_budget_reach_every_policy_and_change_no_default_key() -> None:
    plain, set_none = StudyConfig().specs(), StudyConfig(checkpoint_every=None, budget_steps=None).specs()
    assert [s.key for s in plain] == [s.key for s in set_none]
    checked = StudyConfig(checkpoint_every=500, checkpoint_sets=2, budget_steps=20_000)
    for spec in checked.specs()[:-1]:
        spec = spec.policy or spec  # a cross-execution job: its learner's policy job
        assert spec.training.checkpoint_every == 500 and spec.training.budget_steps == 20_000
        assert spec.training.checkpoint_sets == 2
    assert not {s.key for s in checked.specs()[:-1]} & {s.key for s in plain}
    for bad in (0, True, 1.5):
        with pytest.raises(ConfigError, match="budget_steps"):
            StudyConfig(budget_steps=bad)
        with pytest.raises(ConfigError, match="checkpoint_every"):
            StudyConfig(checkpoint_every=bad)


def test_the_resolution_set_trains_every_variant_with_every_seed() -> None:
    config = StudyConfig(
        seeds=5, variants=VARIANT_SETS["resolution"], budget_steps=1000, checkpoint_every=100
    )
    grids = {v.name: (v.method, v.n_states) for v in RESOLUTION}
    assert grids == {
        "crisp-16": ("conventional", 16),
        "crisp-64": ("conventional", 64),
        "crisp-256": ("conventional", 256),
        "fuzzy-16": ("fuzzy", 16),
        "fuzzy-64": ("fuzzy", 64),
    }
    assert [config.seeds_of(v) for v in RESOLUTION] == [5] * 5  # the finer grids' seed cap is not theirs
    assert len(config.specs()) == 5 * 5 + 1
    assert StudyConfig().variants == VARIANT_SETS["powered"]  # the default study: the paper's question
    assert StudyConfig().seeds == POWERED_SEEDS
    assert sorted(VARIANT_SETS) == ["main", "paper", "powered", "resolution"]  # --variants choices


def test_reproduce_flags(tmp_path, capsys) -> None:
    from omniq.cli import main

    base = ["reproduce", "--out", str(tmp_path / "out"), "--dry-run"]
    for args, message in (
        (
            ["--variants", "resolution", "--checkpoint-every", "100"],
            "needs --budget-steps and --checkpoint-every",
        ),
        (["--budget-steps", "0"], "--budget-steps"),
        (["--checkpoint-every", "x"], "--checkpoint-every"),
        (["--variants", "coarse"], "--variants"),
        (["--checkpoint-sets", "2"], "--checkpoint-sets needs --checkpoint-every"),
        (["--checkpoint-every", "100", "--checkpoint-sets", "17"], "--checkpoint-sets"),
        (["--variants", "main", "--only", "crisp-256"], "'crisp-256' is not one"),
        (["--only", ","], "the powered variants are conventional, fuzzy, fql, conventional-exec-blend"),
        (["--only", "fuzzy-exec-crisp"], "runs the tables of 'fuzzy', which the study does not train"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            raise SystemExit(main([*base, *args]))
        assert exit_info.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err


def test_only_keeps_the_named_variants_with_the_jobs_of_the_whole_set(tmp_path, capsys) -> None:
    from omniq.cli import main

    argv = ["reproduce", "--out", str(tmp_path / "out"), "--dry-run", "--variants", "resolution"]
    argv += ["--budget-steps", "1000", "--checkpoint-every", "100", "--seeds", "2"]
    assert main(argv) == 0
    whole = [line.split()[0] for line in capsys.readouterr().out.splitlines() if "-seed" in line]
    assert main([*argv, "--only", "fuzzy-16, crisp-256"]) == 0
    some = [line.split()[0] for line in capsys.readouterr().out.splitlines() if "-seed" in line]
    assert len(whole) == 10 and len(some) == 4  # in the set's order, whatever the order named
    assert some == [job for job in whole if job.startswith(("crisp-256-", "fuzzy-16-"))]


@pytest.mark.slow  # a real study: 2 variants x 1 seed, 2 checkpoints each, run twice: 20-45 s
def test_a_small_study_reports_its_learning_curves(tmp_path) -> None:
    from omniq.files import strict_json
    from omniq.study.analysis.summary import analyse
    from omniq.study.base.records import StudyRecord
    from omniq.study.reproduce import reproduce
    from omniq.study.run.engine import EngineOptions

    config = StudyConfig(
        seeds=1,
        workers=1,
        test_sets=("Test1",),
        task=TaskConfig(target_time_limit=4.0),
        variants=(RESOLUTION[0], RESOLUTION[3]),
        log=False,
        checkpoint_every=30,
        budget_steps=60,
    )
    out = reproduce(
        config, tmp_path / "results", options=EngineOptions(workers=config.workers, bare_seconds=0.05)
    )
    results = json.loads((out / "results.json").read_text())
    for run in results["study"]["runs"]:
        assert [p["control_steps"] for p in run["training"]["curve"]] == [30, 60]
        assert sum(run["training"]["learning_curve"]["steps"]) == 60
    curves = results["analysis"]["curves"]
    assert curves["budget_steps"] == 60 and set(curves["variants"]) == {"crisp-16", "fuzzy-16"}
    assert curves["variants"]["fuzzy-16"]["control_steps"] == [30, 60]
    assert "learning_curves_sct.png" in results["figures"] and (out / "learning_curves_sct.png").is_file()
    report = (out / "report.md").read_text()
    assert "## Learning curves by experience" in report and "n < 5" in report
    grids = report[report.index("## More crisp states") :].split("\n\n")[1]
    assert "| crisp-16 | 16 |" in grids and "| fuzzy-16 | 16 |" in grids  # the resolution variants too
    study = StudyRecord.from_dict(results["study"])  # the curves read back
    assert json.loads(strict_json(analyse(study).to_dict())) == results["analysis"]
    again = reproduce(
        replace(config),
        tmp_path / "results",
        options=EngineOptions(workers=config.workers, bare_seconds=0.05),
    )  # every job reused
    assert json.loads((again / "results.json").read_text())["study"]["engine"]["reused"] == 3
