"""The factorial set (issue 36) and its pre-registered plan: the cells, one training distribution and
budget, log-spaced checkpoints apart from tuning's sets, and `--plan`'s refusal of an output made under
another plan."""

from __future__ import annotations

import json
import math

import pytest

from omniq.cli import main
from omniq.files import OUTPUT_MARKER
from omniq.study.design.factorial import CHECKPOINTS, FACTORIAL, checkpoints, factorial_config
from omniq.study.design.plan import PLAN_FILE, load_study_plan
from omniq.study.design.study import StudyConfig


def test_the_factorial_cells_cross_states_actions_and_method_on_random_targets() -> None:
    cells = [
        v
        for v in FACTORIAL
        if v.method in ("conventional", "fuzzy") and not v.curriculum and not v.alpha_decay
    ]
    assert len(cells) == 18
    assert {(v.method, v.n_states, v.n_actions) for v in cells} == {
        (m, s, a) for m in ("conventional", "fuzzy") for s in (16, 64, 256) for a in (6, 10, 18)
    }
    names = {v.name: v for v in FACTORIAL}
    assert names["crisp-256-18a"].n_distance == 8 and names["crisp-256-18a"].n_angle == 32
    assert names["tiles-6a"].method == "tiles" and not names["tiles-6a"].curriculum
    assert names["fuzzy-16-6a-curriculum"].curriculum and names["crisp-16-6a-decay"].alpha_decay > 0
    config = factorial_config(StudyConfig(seeds=2), budget=20_000)
    trainings = [spec.training for spec in config.specs() if spec.training is not None]
    assert {t.budget_steps for t in trainings} == {20_000}
    assert {t.checkpoint_at for t in trainings} == {(500, 1_000, 2_000, 5_000, 10_000, 20_000)}
    assert {t.checkpoint_first_set for t in trainings} == {8} and {t.checkpoint_every for t in trainings} == {
        None
    }
    by_name = {spec.label: spec.training for spec in config.specs() if spec.training is not None}
    assert by_name["fuzzy-64-18a"].n_actions == 18 and not by_name["fuzzy-64-18a"].curriculum
    assert by_name["fuzzy-16-6a-decay"].q.alpha_decay > 0 and by_name["crisp-16-6a"].q.alpha_decay == 0
    assert checkpoints(100_000)[-1] == 100_000 and checkpoints(700)[:2] == (500, 700)
    assert list(CHECKPOINTS) == sorted(CHECKPOINTS)


def _plan(tmp_path, **change) -> str:
    data = {
        "variants": ["crisp-16-6a", "fuzzy-16-6a"],
        "seeds": [200, 201],
        "budget_steps": 1000,
        "primary_measures": ["command_variation_per_m"],
        "contrasts": [{"a": "crisp-16-6a", "b": "fuzzy-16-6a", "measure": "command_variation_per_m"}],
        "test": {},
        "correction": "holm",
        **change,
    }
    path = tmp_path / f"plan-{len(list(tmp_path.iterdir()))}.json"
    path.write_text(json.dumps(data))
    return str(path)


def test_a_plan_fixes_variants_seeds_and_budget(tmp_path) -> None:
    plan = load_study_plan(_plan(tmp_path))
    config = plan.config(StudyConfig())
    assert [v.name for v in config.variants] == ["crisp-16-6a", "fuzzy-16-6a"]
    assert [s for _, s in config.jobs()] == [200, 201, 200, 201] and config.budget_steps == 1000
    assert config.plan_sha256 == plan.sha256 and len(plan.sha256) == 64
    assert plan.contrasts == (("C1", "crisp-16-6a", "fuzzy-16-6a", "command_variation_per_m"),)
    assert plan.exploratory() == []  # the one pair that differs in one setting is the family's


def test_the_shipped_plan_is_reachable_and_its_exploratory_pairs_differ_in_one_setting() -> None:
    from pathlib import Path

    shipped = Path(__file__).parents[3] / "experiments" / "factorial" / "plan.json"
    plan = load_study_plan(shipped)
    data = json.loads(shipped.read_text())
    n = len(plan.seeds)
    assert len(plan.contrasts) * 2 / math.comb(2 * n, n) < 0.05 and len(plan.measures) <= 4
    assert data["family"]["size"] == len(plan.contrasts)
    assert not set(plan.seeds) & set(range(5))  # no pilot seed (the resolution study's 0-4)
    pairs = {(a, b) for _, a, b, _ in plan.exploratory()}
    assert ("crisp-16-6a", "crisp-16-6a-curriculum") in pairs and (
        "crisp-16-6a",
        "fuzzy-256-18a",
    ) not in pairs


@pytest.mark.parametrize(
    "change, message",
    [
        ({"seeds": [200, 202]}, "consecutive"),
        ({"variants": ["crisp-16-6a", "nope"]}, "not one of the factorial"),
        ({"primary_measures": ["a", "b", "c", "d", "e"]}, "1 to 4"),
        (
            {"contrasts": [{"a": "crisp-16-6a", "b": "fuzzy-16-6a", "measure": "auc"}]},
            "not a primary measure",
        ),
    ],
)
def test_a_bad_plan_is_one_line_and_exit_2(tmp_path, capsys, change, message) -> None:
    out = tmp_path / "out"
    assert main(["reproduce", "--plan", _plan(tmp_path, **change), "--dry-run", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and not out.exists()


def test_plan_refuses_an_output_made_under_another_plan(tmp_path, capsys) -> None:
    first, second = _plan(tmp_path), _plan(tmp_path, budget_steps=2000)
    out = tmp_path / "out"
    out.mkdir()
    (out / OUTPUT_MARKER).touch()  # as a run under the first plan leaves it, stopped early
    (out / "store").mkdir()
    (out / PLAN_FILE).write_text(load_study_plan(first).sha256 + "\n")
    assert main(["reproduce", "--plan", first, "--dry-run", "--out", str(out), "--workers", "1"]) == 0
    assert "crisp-16-6a-seed200" in capsys.readouterr().out
    assert main(["reproduce", "--plan", second, "--dry-run", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "made under plan" in err
    assert (out / PLAN_FILE).read_text().strip() == load_study_plan(first).sha256  # nothing changed
    assert main(["reproduce", "--plan", first, "--seeds", "3", "--dry-run", "--out", str(out)]) == 2


@pytest.mark.slow
def test_a_planned_run_records_its_plan_and_its_reading_and_ships_as_a_finding(tmp_path, capsys) -> None:
    """The factorial's machinery end to end on a tiny plan (20 control steps, 2 seeds, 3 variants):
    reproduce --plan, planned.md, results.json's planned, the figure (and omniq report's), then the
    findings page while the run is in progress (k of N from the store) and once results.json is there."""
    import shutil

    from omniq.study.report import findings as F

    plan = _plan(
        tmp_path,
        variants=["crisp-16-6a", "fuzzy-16-6a", "crisp-16-6a-decay"],
        budget_steps=20,
        primary_measures=["final_test_sct", "auc"],
        contrasts=[{"id": "C1", "a": "crisp-16-6a", "b": "fuzzy-16-6a", "measure": "final_test_sct"}],
    )
    out = tmp_path / "out"
    quick = [
        "--workers",
        "1",
        "--target-time-limit",
        "1",
        "--long-target-time-limit",
        "1",
        "--generated-sets",
        "0",
    ]
    assert main(["reproduce", "--plan", plan, "--out", str(out), "--no-log", "--quiet", *quick]) == 0
    digest = load_study_plan(plan).sha256
    results = json.loads((out / "results.json").read_text())
    assert results["study"]["config"]["plan_sha256"] == digest == (out / PLAN_FILE).read_text().strip()
    planned = results["planned"]
    kinds = [c["kind"] for c in planned["contrasts"]]
    assert kinds[0] == "confirmatory" and set(kinds[1:]) == {"exploratory"} and len(kinds) > 1
    assert planned["contrasts"][0]["size_at_n"] is not None and planned["plan_sha256"] == digest
    assert [(d["id"], d["measure"]) for d in planned["dips"]] == [("D1", "late_score"), ("D2", "dips")]
    assert set(planned["scores"]) == {"crisp-16-6a", "fuzzy-16-6a", "crisp-16-6a-decay"}
    assert (
        planned["effects"] == {} and "no effects" in planned["effects_note"]
    )  # one state count, one action set
    assert "factorial_measures.png" in results["figures"] and (out / "factorial_measures.png").is_file()
    text = (out / "planned.md").read_text()
    assert "Confirmatory" in text and "| exploratory |" in text and "(exploratory)" in text
    assert main(["report", str(out), "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again/factorial_measures.png").is_file()
    capsys.readouterr()
    changed = _plan(tmp_path, budget_steps=21)
    assert main(["reproduce", "--plan", changed, "--dry-run", "--out", str(out)]) == 2
    assert "made under plan" in capsys.readouterr().err

    root = tmp_path / "checkout"  # the run shipped as a finding, first in progress
    (root / "docs/findings/_templates").mkdir(parents=True)
    entry = {
        "name": "tiny",
        "title": "A tiny factorial",
        "source": "results.json",
        "regenerate": "`omniq reproduce --plan plan.json --out findings/tiny` writes them",
        "summary": "C1 {{planned.contrasts.0.interval|ci:+.3f}}, {{planned.contrasts.0.verdict}}",
        "plan": "plan.json",
    }
    (root / "docs/findings/findings.json").write_text(json.dumps({"findings": [entry]}))
    (root / "README.md").write_text(f"# x\n\n{F.SUMMARY_BEGIN}\n{F.SUMMARY_END}\n")
    shutil.copy(plan, root / "plan.json")
    shutil.copytree(out / "store/jobs", root / "findings/tiny/store/jobs")
    (root / "findings/tiny/RUN.md").write_text("# Run\n\nstarted\n")
    shutil.rmtree(next((root / "findings/tiny/store/jobs").glob("fuzzy-16-6a-seed201-*")))
    assert (
        "docs/findings/tiny.md: in progress (6 of 7 jobs of the pre-registered plan stored)"
        in F.regenerate(root)
    )
    assert digest in (root / "docs/findings/tiny.md").read_text()
    shutil.copy(out / "results.json", root / "findings/tiny/results.json")  # the run ended
    (root / "docs/findings/_templates/tiny.md.in").write_text(
        "# A tiny factorial\n\nplan {{planned.plan_sha256}}; C1 ({{planned.contrasts.0.kind}}) "
        "{{planned.contrasts.0.interval|ci:+.3f}}\n"
    )
    assert F.folder_problems(root) == [] and "docs/findings/tiny.md: regenerated" in F.regenerate(root)
    page = (root / "docs/findings/tiny.md").read_text()
    assert f"plan {digest}; C1 (confirmatory)" in page and all(d.problem is None for d in F.drift(root))
