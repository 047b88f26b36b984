"""Findings pages generated from shipped results (omniq.study.report.findings, `omniq findings`): the
machinery on a small checkout the test builds, then the drift check on this repository's own pages."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from omniq.errors import OmniqError
from omniq.study.report import findings as F

REPO = Path(__file__).resolve().parents[3]


def _interval(point: float, low: float, high: float) -> dict[str, float]:
    return {"point": point, "low": low, "high": high}


def _scores(seeds: int, sct: tuple, success: tuple, spl: float) -> dict:
    """A variant of results.json's analysis.variants (omniq.study.analysis.results.VariantSummary.to_dict),
    the keys the template reads."""
    return {
        "seeds": seeds,
        "sct": _interval(*sct),
        "success": _interval(*success),
        "spl": _interval(spl, spl - 0.05, spl + 0.05),
        "reliable": seeds >= 5,
    }


def _results() -> dict:
    """A small results.json of `omniq reproduce`, shaped as the real one (format_version, the engine's
    numbers at the top level, the analysis under "analysis")."""
    return {
        "format_version": 3,
        "physics_steps": 12345678,
        "wall_time_s": 1234.4,
        "workers": 2,
        "efficiency": 0.8765,
        "analysis": {
            "variants": {
                "conventional": _scores(5, (0.5412, 0.502, 0.5724), (0.91, 0.84, 0.96), 0.635),
                "fuzzy": _scores(5, (0.6491, 0.6213, 0.676), (0.97, 0.92, 1.0), 0.667),
                "fql": _scores(5, (0.631, 0.594, 0.662), (0.93, 0.87, 0.98), 0.677),
                "oracle": _scores(1, (0.912, 0.912, 0.912), (1.0, 1.0, 1.0), 0.805),
            },
            "versus_conventional": {
                "fuzzy": {"sct_ratio": _interval(1.2012, 1.11, 1.31), "reliable": True},
                "fql": {"sct_ratio": _interval(1.17, 1.07, 1.28), "reliable": True},
            },
        },
    }


# A template of the default finding's shape, over the keys `_results` holds (the repository's own
# template reads more of the real results.json; its page is checked against the shipped results below).
TEMPLATE = """# The main job

`omniq reproduce` on its defaults: the paper's study, 5 seeds of each method and the oracle. SCT is
success weighted by completion time per leg, a missed target counting 0
([the measures](../measures.md#scores-that-count-failures)); mean over seeds x the paper's 4 test sets
with a 95 % bootstrap interval over whole policies.

| method | seeds | SCT | SCT ratio to conventional | success per target | SPL |
|---|---:|---|---|---|---|
| conventional (Table I) | {{analysis.variants.conventional.seeds}} | {{analysis.variants.conventional.sct|ci:.3f}} | - | {{analysis.variants.conventional.success|ci:.2f}} | {{analysis.variants.conventional.spl.point|.3f}} |
| fuzzy (Table II) | {{analysis.variants.fuzzy.seeds}} | {{analysis.variants.fuzzy.sct|ci:.3f}} | {{analysis.versus_conventional.fuzzy.sct_ratio|ci:.2f}} | {{analysis.variants.fuzzy.success|ci:.2f}} | {{analysis.variants.fuzzy.spl.point|.3f}} |
| FQL | {{analysis.variants.fql.seeds}} | {{analysis.variants.fql.sct|ci:.3f}} | {{analysis.versus_conventional.fql.sct_ratio|ci:.2f}} | {{analysis.variants.fql.success|ci:.2f}} | {{analysis.variants.fql.spl.point|.3f}} |
| oracle (straight-line pursuit) | - | {{analysis.variants.oracle.sct.point|.3f}} | - | {{analysis.variants.oracle.success.point|.2f}} | {{analysis.variants.oracle.spl.point|.3f}} |

The run: {{physics_steps|,}} physics steps in {{wall_time_s|,.0f}} s on {{workers}} workers (efficiency
{{efficiency|.2f}} of the physics bound). The full report is `omniq report findings/default`.
"""


@pytest.fixture
def checkout(tmp_path: Path) -> Path:
    """A checkout with two findings: `default` shipped (with `TEMPLATE`), `gone` not."""
    (tmp_path / "docs/findings/_templates").mkdir(parents=True)
    (tmp_path / "docs/findings/_templates/default.md.in").write_text(TEMPLATE)
    manifest = {
        "findings": [
            {
                "name": "default",
                "title": "The main job",
                "source": "results.json",
                "regenerate": "`omniq reproduce --out findings/default` writes them",
                "summary": "fuzzy {{analysis.versus_conventional.fuzzy.sct_ratio|ci:.2f}} times conventional",
            },
            {
                "name": "gone",
                "title": "A lost run",
                "source": "sweep.json",
                "regenerate": "`omniq sweep spec.json --out findings/gone` writes them",
                "summary": "it was 0.9 once",
            },
        ]
    }
    (tmp_path / "docs/findings/findings.json").write_text(json.dumps(manifest))
    (tmp_path / "docs/findings/gone.md").write_text("# A lost run\n\nIt scored 0.905 [0.834, 0.964].\n")
    (tmp_path / "findings/default").mkdir(parents=True)
    (tmp_path / "findings/default/results.json").write_text(json.dumps(_results()))
    (tmp_path / "findings/default/RUN.md").write_text("# Run\n\n`omniq reproduce`, commit abc, 2 cores.\n")
    (tmp_path / "README.md").write_text(f"# x\n\n{F.SUMMARY_BEGIN}\nold\n{F.SUMMARY_END}\n\n## Citing\n")
    return tmp_path


def test_regenerate_fills_pages_and_the_readme(checkout: Path) -> None:
    said = F.regenerate(checkout)
    assert said[0].endswith("default.md: regenerated") and "not regenerated" in said[1]
    page = (checkout / "docs/findings/default.md").read_text()
    assert page.startswith("% Generated by `omniq findings`")
    assert (
        "| fuzzy (Table II) | 5 | 0.649 [0.621, 0.676] | 1.20 [1.11, 1.31] | 0.97 [0.92, 1.00] | 0.667 |"
        in page
    )
    assert "| oracle (straight-line pursuit) | - | 0.912 | - | 1.00 | 0.805 |" in page
    assert "12,345,678 physics steps in 1,234 s on 2 workers" in page and "{{" not in page
    assert "```{include} ../../findings/default/RUN.md" in page
    readme = (checkout / "README.md").read_text()
    assert (
        "- **The main job**: fuzzy 1.20 [1.11, 1.31] times conventional ([page](docs/findings/default.md))"
        in readme
    )
    assert "- **A lost run**: it was 0.9 once *(not regenerated)*" in readme
    assert "old" not in readme and readme.endswith("## Citing\n")
    kept = (checkout / "docs/findings/gone.md").read_text()
    assert kept.startswith("# A lost run\n\n" + F.NOT_REGENERATED) and "findings/gone/" in kept
    assert "spec.json --out findings/gone" in kept and "It scored 0.905 [0.834, 0.964]." in kept
    assert all(d.problem is None for d in F.drift(checkout))
    F.regenerate(checkout)  # a second run changes nothing
    assert (checkout / "docs/findings/gone.md").read_text() == kept


def test_drift_finds_a_page_or_summary_that_differs_from_its_results(checkout: Path) -> None:
    F.regenerate(checkout)
    page = checkout / "docs/findings/default.md"
    page.write_text(page.read_text().replace("0.649 [0.621", "0.650 [0.621"))
    problems = {d.name: d.problem for d in F.drift(checkout)}
    assert problems["default"] and problems["gone"] is None and problems["README.md"] is None
    F.regenerate(checkout)
    results = json.loads((checkout / "findings/default/results.json").read_text())
    results["analysis"]["versus_conventional"]["fuzzy"]["sct_ratio"]["point"] = 1.25
    (checkout / "findings/default/results.json").write_text(json.dumps(results))
    problems = {d.name: d.problem for d in F.drift(checkout)}
    assert problems["default"] and problems["README.md"]  # the new results differ from both
    F.regenerate(checkout)
    gone = checkout / "docs/findings/gone.md"
    gone.write_text("# A lost run\n\nIt scored 0.905 [0.834, 0.964].\n")  # the note taken away
    assert {d.name: d.regenerated for d in F.drift(checkout)} == {
        "default": True,
        "gone": False,
        "README.md": True,
    }
    assert next(d for d in F.drift(checkout) if d.name == "gone").problem


def test_a_placeholder_naming_nothing_is_refused_before_anything_is_written(checkout: Path) -> None:
    template = checkout / "docs/findings/_templates/default.md.in"
    template.write_text("# x\n\n{{analysis.variants.fuzzy.sct_typo|.3f}}\n")
    readme = (checkout / "README.md").read_text()
    with pytest.raises(OmniqError, match="sct_typo"):
        F.regenerate(checkout)
    assert (checkout / "README.md").read_text() == readme
    assert not (checkout / "docs/findings/default.md").exists()
    template.unlink()
    with pytest.raises(OmniqError, match="template"):
        F.regenerate(checkout)


def test_a_value_the_format_does_not_fit_is_one_line() -> None:
    with pytest.raises(OmniqError, match="cannot format"):
        F.fill("{{a|ci:.2f}}", {"a": 0.5}, "t")
    assert F.fill("{{a.1|.1f}} and {{ b }}", {"a": [0, 2.25], "b": None}, "t") == "2.2 and -"


def test_a_page_reads_another_shipped_finding(checkout: Path) -> None:
    """A comparison page reads a second finding's results through `<folder>/<file>::<path>`; a file
    that is not shipped (or is outside findings/) is one clear error, before anything is written."""
    (checkout / "findings/other").mkdir()
    (checkout / "findings/other/RUN.md").write_text("# Run\n")
    (checkout / "findings/other/results.json").write_text(json.dumps({"a": {"b": 0.4567}}))
    template = checkout / "docs/findings/_templates/default.md.in"
    template.write_text(
        "fuzzy {{analysis.variants.fuzzy.sct.point|.3f}}, other {{ other/results.json :: a.b |.2f}}\n"
    )
    F.regenerate(checkout)
    page = (checkout / "docs/findings/default.md").read_text()
    assert "fuzzy 0.649, other 0.46" in page
    template.write_text("{{gone/results.json::a.b|.2f}}\n")
    with pytest.raises(OmniqError, match="findings/gone/results.json, which is not a shipped"):
        F.regenerate(checkout)
    template.write_text("{{../README.md::a|.2f}}\n")
    with pytest.raises(OmniqError, match="not a shipped results file"):
        F.regenerate(checkout)
    assert "other 0.46" in (checkout / "docs/findings/default.md").read_text()
    with pytest.raises(OmniqError, match="reads another file"):
        F.fill("{{x/results.json::a}}", {}, "t")


def test_the_folders_keep_the_layout(checkout: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert F.folder_problems(checkout) == []
    (checkout / "findings/default/store/jobs/j").mkdir(parents=True)
    (checkout / "findings/default/store/jobs/j/Test1.mcap").write_bytes(b"x")
    (checkout / "findings/other").mkdir()
    monkeypatch.setattr(F, "FOLDER_LIMIT", 100)
    problems = F.folder_problems(checkout)
    assert any("Test1.mcap" in p and "never shipped" in p for p in problems)
    assert any(p.endswith("no RUN.md (command, commit, machine, date, wall time)") for p in problems)
    assert any("default: " in p and "over" in p for p in problems)


def test_the_command(checkout: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from omniq.cli import main

    assert main(["findings", "--root", str(checkout)]) == 0
    assert "default.md: regenerated" in capsys.readouterr().out
    assert main(["findings", "--root", str(checkout), "--check"]) == 0
    (checkout / "README.md").write_text((checkout / "README.md").read_text().replace("1.20", "1.30"))
    assert main(["findings", "--root", str(checkout), "--check"]) == 1
    assert "README.md's findings summary differs" in capsys.readouterr().out
    assert main(["findings", "--root", str(checkout / "docs")]) == 2
    assert "no docs/findings/findings.json" in capsys.readouterr().err


def _repo_drift() -> dict[str, F.Drift]:
    return {d.name: d for d in F.drift(REPO)}


FOLDERS = {f.name: f.shipped for f in F.load_manifest(REPO)}


@pytest.mark.parametrize("name", [*FOLDERS, "README.md"])
def test_this_repository_s_findings_pages_match_their_shipped_results(name: str) -> None:
    found = _repo_drift()[name]
    assert found.problem is None, f"{found.problem}: run `omniq findings`"
    if not found.regenerated and not found.in_progress:
        pytest.skip(
            f"not regenerated: findings/{FOLDERS[name]}/ has no results file yet"
            if name != "README.md"
            else "not regenerated: no finding's results are shipped"
        )


def test_this_repository_s_findings_folders_keep_the_layout() -> None:
    assert F.folder_problems(REPO) == []


def test_a_finding_not_shipped_yet_gets_a_marked_page_and_no_placeholders(checkout: Path) -> None:
    shutil.rmtree(checkout / "findings/default")
    F.regenerate(checkout)
    readme = (checkout / "README.md").read_text()
    assert (
        "- **The main job**: filled in from findings/default/ once it is shipped *(not regenerated)*"
        in readme
    )
    page = (checkout / "docs/findings/default.md").read_text()
    assert page.startswith("# The main job\n\n" + F.NOT_REGENERATED) and "{{" not in readme + page


def test_a_key_holding_dots_is_matched_whole() -> None:
    data = {"m": {"steps_to_success_0.9": {"point": 3000.0}, "steps_to_success_0": 1}}
    assert F.fill("{{m.steps_to_success_0.9.point|,.0f}}", data, "t") == "3,000"
    with pytest.raises(OmniqError, match="names nothing"):
        F.fill("{{m.steps_to_success_0.8.point}}", data, "t")


PLAN = {
    "question": "Does a finer crisp grid reach fuzzy-16's smoothness?",
    "variants": ["crisp-16-6a", "fuzzy-16-6a"],
    "seeds": [200, 201],
    "contrasts": [
        {
            "id": "C1",
            "a": "crisp-16-6a",
            "b": "fuzzy-16-6a",
            "measure": "command_variation_per_m",
            "question": "smoother?",
        }
    ],
}


def _job(folder: Path, variant: str, seed: int) -> None:
    (folder / f"{variant}-seed{seed}").mkdir(parents=True)
    record = {"identity": {}, "record": {"variant": variant, "seed": seed}}
    (folder / f"{variant}-seed{seed}/job.json").write_text(json.dumps(record))


@pytest.fixture
def planned(checkout: Path) -> Path:
    """`checkout` with a finding `planned` whose run of PLAN is under way: 2 of its 4 policy jobs and
    the oracle stored, and one job of another study."""
    manifest = json.loads((checkout / "docs/findings/findings.json").read_text())
    manifest["findings"].append(
        {
            "name": "planned",
            "title": "A planned run",
            "source": "results.json",
            "regenerate": "`omniq reproduce --plan plan.json --out findings/planned` writes them",
            "summary": "C1 {{planned.contrasts.0.interval|ci:+.2f}} ({{planned.contrasts.0.verdict}})",
            "plan": "experiments/plan.json",
        }
    )
    (checkout / "docs/findings/findings.json").write_text(json.dumps(manifest))
    (checkout / "experiments").mkdir()
    (checkout / "experiments/plan.json").write_text(json.dumps(PLAN))
    jobs = checkout / "findings/planned/store/jobs"
    for variant, seed in (("crisp-16-6a", 200), ("fuzzy-16-6a", 201), ("oracle", 0), ("conventional", 200)):
        _job(jobs, variant, seed)
    (checkout / "findings/planned/RUN.md").write_text("# Run\n\n`omniq reproduce --plan`, started.\n")
    return checkout


def test_a_planned_run_in_progress_says_how_far_it_got(planned: Path) -> None:
    import hashlib

    said = F.regenerate(planned)
    assert "docs/findings/planned.md: in progress (3 of 5 jobs of the pre-registered plan stored)" in said
    page = (planned / "docs/findings/planned.md").read_text()
    digest = hashlib.sha256((planned / "experiments/plan.json").read_bytes()).hexdigest()
    assert "the run is in progress" in page and "3 of 5 jobs" in page and digest in page
    assert "| C1 | crisp-16-6a | fuzzy-16-6a | command_variation_per_m | smoother? |" in page
    assert "```{include} ../../findings/planned/RUN.md" in page and "{{" not in page
    readme = (planned / "README.md").read_text()
    assert (
        "- **A planned run**: run in progress: 3 of 5 jobs of the pre-registered plan stored *(in progress)*"
        in readme
    )
    assert all(d.problem is None for d in F.drift(planned))
    assert {d.name: d.in_progress for d in F.drift(planned)}["planned"]
    _job(
        planned / "findings/planned/store/jobs", "crisp-16-6a", 201
    )  # a new record committed, no regeneration
    problems = {d.name: d.problem for d in F.drift(planned)}
    assert problems["planned"] and problems["README.md"]
    F.regenerate(planned)
    assert "4 of 5 jobs" in (planned / "docs/findings/planned.md").read_text()
    shutil.rmtree(planned / "findings/planned")  # before the run's first commit
    F.regenerate(planned)
    page = (planned / "docs/findings/planned.md").read_text()
    assert F.NOT_REGENERATED in page and "plan `experiments/plan.json` has shipped nothing yet" in page


def test_a_planned_run_s_results_fill_its_template_under_its_own_plan(planned: Path) -> None:
    import hashlib

    digest = hashlib.sha256((planned / "experiments/plan.json").read_bytes()).hexdigest()
    contrast = {"interval": _interval(0.61, 0.3, 0.92), "verdict": "decided higher"}
    results = {"planned": {"plan_sha256": digest, "contrasts": [contrast]}}
    (planned / "findings/planned/results.json").write_text(json.dumps(results))
    (planned / "docs/findings/_templates/planned.md.in").write_text(
        "# A planned run\n\nPlan {{planned.plan_sha256}}: C1 {{planned.contrasts.0.interval|ci:+.2f}}.\n"
    )
    assert F.folder_problems(planned) == []
    said = F.regenerate(planned)
    assert "docs/findings/planned.md: regenerated" in said
    assert f"Plan {digest}: C1 +0.61 [+0.30, +0.92]." in (planned / "docs/findings/planned.md").read_text()
    assert (
        "- **A planned run**: C1 +0.61 [+0.30, +0.92] (decided higher)" in (planned / "README.md").read_text()
    )
    (planned / "experiments/plan.json").write_text(json.dumps({**PLAN, "seeds": [200, 201, 202]}))
    problems = F.folder_problems(planned)
    assert len(problems) == 1 and "made under plan" in problems[0] and digest in problems[0]


def test_a_finding_may_read_another_finding_s_folder(checkout: Path) -> None:
    """`"folder"`: the page keeps its own name and template and reads findings/<folder>/."""
    manifest = json.loads((checkout / "docs/findings/findings.json").read_text())
    manifest["findings"].append(
        {
            "name": "answer",
            "title": "The answer",
            "source": "results.json",
            "regenerate": "the main job writes it",
            "summary": "fuzzy {{analysis.versus_conventional.fuzzy.sct_ratio|ci:.2f}}",
            "folder": "default",
        }
    )
    (checkout / "docs/findings/findings.json").write_text(json.dumps(manifest))
    (checkout / "docs/findings/_templates/answer.md.in").write_text("# The answer\n\n{{workers}} workers.\n")
    said = F.regenerate(checkout)
    assert "docs/findings/answer.md: regenerated" in said
    page = (checkout / "docs/findings/answer.md").read_text()
    assert "from findings/default/results.json and docs/findings/_templates/answer.md.in" in page
    assert "2 workers." in page and "```{include} ../../findings/default/RUN.md" in page
    assert (
        "- **The answer**: fuzzy 1.20 [1.11, 1.31] ([page](docs/findings/answer.md))"
        in (checkout / "README.md").read_text()
    )
    manifest["findings"][-1]["folder"] = "../default"
    (checkout / "docs/findings/findings.json").write_text(json.dumps(manifest))
    with pytest.raises(OmniqError, match="lower-case name"):
        F.load_manifest(checkout)
