"""A tiny `omniq reproduce`: the report, figures and results.json are produced and agree."""

import json
from dataclasses import replace
from pathlib import Path

import pytest

from omniq.logs import read_episode
from omniq.logs.measures import log_measures
from omniq.study.analysis.smoothness import MEASURES
from omniq.study.design.study import BLENDS, EXECUTION, GRIDS, MAIN, StudyConfig
from omniq.study.reproduce import reproduce
from omniq.study.run.engine import EngineOptions

BARE = 0.05  # s of each bare-rate measurement (a study measures 2 s before and after its jobs)
pytestmark = pytest.mark.slow  # real studies, each a minute or so


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    # one blend of the three and half the quick study's episodes: every output and key still appears
    quick = StudyConfig.quick(seeds=1, workers=2)
    variants = MAIN + BLENDS[:1] + GRIDS[:1] + EXECUTION
    config = replace(quick, variants=variants, max_episodes=10, continuation_episodes=3)
    out = tmp_path_factory.mktemp("study") / "results"
    return reproduce(config, out, options=EngineOptions(workers=config.workers, bare_seconds=BARE)), config


def test_outputs_exist_and_nothing_partial_is_left(tiny_study) -> None:
    out, config = tiny_study
    assert (out / "report.md").is_file() and (out / "results.json").is_file()
    assert not out.with_name(out.name + ".partial").exists()
    results = json.loads((out / "results.json").read_text())
    for figure in results["figures"]:
        assert (out / figure).is_file() and (out / figure).stat().st_size > 10_000
    assert {"trajectories_Test1.png", "learning_curves.png", "elapsed_distribution.png"} <= set(
        results["figures"]
    )
    runs = results["study"]["runs"]
    assert len(runs) == len(config.jobs())
    store = out / "store" / "jobs"
    learners = {v.name: v.learned_by for v in EXECUTION}
    for run in runs:
        (test_set,) = run["sets"]
        assert test_set["name"] == "Test1"
        job = Path(run["training"]["policy"]).parent  # a cross-execution variant: its learner's job
        assert job.parent == store and job.name.startswith(
            f"{learners.get(run['variant'], run['variant'])}-seed0-"
        )
        assert (job / "policy" / "q_table.npz").is_file() and (
            job / "policy-curriculum" / "q_table.npz"
        ).is_file()
        own = Path(test_set["log"]).parent.parent  # its own job's folder (no policy of its own)
        assert own.parent == store and own.name.startswith(f"{run['variant']}-seed0-")
        assert own == job or not (own / "policy").exists()
        assert test_set["log"] == str(own / "logs" / "Test1.mcap") and Path(test_set["log"]).is_file()
        assert run["curriculum_sets"][0]["log"] == str(own / "logs-curriculum" / "Test1.mcap")
    engine = results["study"]["engine"]
    assert all(
        results[k] == engine[k]
        for k in ("physics_steps", "bare_steps_per_s", "bare_steps_per_s_end", "workers", "efficiency")
    )
    assert engine["computed"] == len(runs) + 1 and engine["reused"] == 0 and not engine["failed"]
    assert engine["physics_steps"] == sum(r["physics_steps"] for r in [*runs, results["study"]["oracle"]])
    bound_s = engine["physics_steps"] / engine["workers"] / engine["wall_time_s"]
    assert engine["efficiency"] == pytest.approx(bound_s / engine["bare_steps_per_s"], rel=1e-3)
    assert engine["efficiency_end"] == pytest.approx(bound_s / engine["bare_steps_per_s_end"], rel=1e-3)


def test_every_log_names_its_states_and_actions(tiny_study) -> None:
    """What the video overlay reads: the study's own metadata brings the names (logs import no learner)."""
    out, _ = tiny_study
    logs = sorted((out / "store" / "jobs").glob("*/logs*/Test1.mcap"))
    jobs = [p.parent.parent.name for p in logs]
    assert any(j.startswith("oracle-") for j in jobs) and any("-64-" in j for j in jobs)
    for path, job in zip(logs, jobs):
        metadata = read_episode(path).metadata
        n_states = 64 if "-64-" in job else 16
        assert len(metadata["state_names"]) == n_states and metadata["action_names"][0] == "FWD", path


def test_report_and_results_agree(tiny_study) -> None:
    out, _ = tiny_study
    results = json.loads((out / "results.json").read_text())
    report = (out / "report.md").read_text()
    analysis = results["analysis"]
    for name, summary in analysis["variants"].items():
        elapsed = [run["sets"][0]["elapsed_s"] for run in results["study"]["runs"] if run["variant"] == name]
        if name == "oracle":
            elapsed = [results["study"]["oracle"]["sets"][0]["elapsed_s"]]
        assert summary["mean"] == pytest.approx(sum(elapsed) / len(elapsed), abs=1e-3)
        assert f"| {name} |" in report and f"{summary['mean']:.1f}" in report
    ratio = analysis["versus_conventional"]["fuzzy"]["ratio_of_means"]
    assert f"{ratio:.3f}" in report
    assert (
        "Table V" in report and "Table VIII" in report and "0.840" in report
    )  # the paper's ratio beside ours
    for blend in BLENDS[:1]:  # the blend's ratio to conventional, in the reading
        ratio = analysis["versus_conventional"][blend.name]["ratio_normalised_iqm"]["point"]
        assert f"- {blend.name} (" in report and f"{ratio:.3f}" in report


def _is_interval(value: dict) -> bool:
    if set(value) != {"point", "low", "high"} or value["point"] is None:
        return False
    return value["low"] <= value["point"] <= value["high"]


def test_results_hold_the_normalised_headline_and_intervals(tiny_study) -> None:
    out, _ = tiny_study
    results = json.loads((out / "results.json").read_text())
    analysis, study = results["analysis"], results["study"]
    oracle_s = study["oracle"]["sets"][0]["elapsed_s"]
    assert analysis["variants"]["oracle"]["normalised_iqm"]["point"] == pytest.approx(1.0)
    for name, v in analysis["variants"].items():
        for key in ("normalised_iqm", "complete_runs", "targets_reached", "iqm_s"):
            assert _is_interval(v[key]), (name, key)
        runs = [r for r in study["runs"] if r["variant"] == name] or [study["oracle"]]
        if len(runs) == 1:  # one seed and one set: the normalised score is that run's over the oracle's
            assert v["normalised_iqm"]["point"] == pytest.approx(
                runs[0]["sets"][0]["elapsed_s"] / oracle_s, abs=1e-4
            )
        smooth = v["smoothness"]
        assert {m.key for m in MEASURES} == set(smooth)
        assert all(_is_interval(c) for c in smooth.values() if c is not None), name  # None: no reached leg
        assert smooth["command_changes_per_step"] is not None
    fuzzy = analysis["versus_conventional"]["fuzzy"]
    assert _is_interval(fuzzy["ratio_normalised_iqm"]) and _is_interval(fuzzy["p_better"])
    assert set(fuzzy["smoothness_difference"]) == set(analysis["variants"]["fuzzy"]["smoothness"])
    for run in study["runs"]:
        paths = run["sets"][0]["paths"]
        assert paths["forced_corners"] + paths["midleg_corners"] == paths["corners"]
        assert paths == log_measures(read_episode(run["sets"][0]["log"])).as_dict()  # what the log says


def test_results_hold_the_failure_inclusive_scores(tiny_study) -> None:
    """SCT, SPL and success for every variant (the oracle too) and both protocols, on the paper's sets
    and the generated ones, the longer limit's recoveries, and the comparisons with conventional."""
    out, config = tiny_study
    results = json.loads((out / "results.json").read_text())
    analysis, study = results["analysis"], results["study"]
    for name, v in analysis["variants"].items():
        for key in ("sct", "spl", "success", "sct_iqm", "sct_median"):
            assert _is_interval(v[key]), (name, key)
        assert v["seeds"] == 1 and v["reliable"] is False  # one seed: kept, flagged, not printed
        assert 0.0 <= v["sct"]["point"] <= v["success"]["point"] <= 1.0  # SCT <= S per leg
        assert v["generated"]["sets"] == config.generated_sets == 2 and _is_interval(v["generated"]["sct"])
        assert (
            v["long_limit"]["limit_s"] == config.long_target_time_limit == 30.0
            and v["long_limit"]["recovered"] <= v["long_limit"]["misses"]
        )
        if name != "oracle":
            assert _is_interval(analysis["paper_protocol"]["variants"][name]["sct"])
            assert "long_limit" in analysis["paper_protocol"]["variants"][name]
    assert analysis["variants"]["oracle"]["success"]["point"] == 1.0
    for name, versus in analysis["versus_conventional"].items():
        assert _is_interval(versus["sct_ratio"]) or versus["sct_ratio"]["point"] is None
        assert set(versus["generated"]) == {
            "sct_ratio",
            "sct_difference",
            "sct_ratio_calibration",  # the kept two-way bootstrap's size and coverage at n
            "sct_difference_calibration",
        }
        assert set(versus["smoothness_holm_p_value"]) == {m.key for m in MEASURES}
        # one seed a side: no size, coverage or minimum detectable effect, and why
        assert [versus[k] for k in ("procedure", "size_at_n", "coverage_at_n", "mde_ratio")] == [None] * 4
        assert "1 seed(s) a side" in versus["reason"]
        assert "sct_difference" in analysis["paper_protocol"]["versus_conventional"][name]
    for run in [*study["runs"], study["oracle"]]:
        assert [s["name"] for s in run["generated_sets"]] == [s.name for s in config.generated()]
        assert all(s["log"] == "" and s["sct"] is not None for s in run["generated_sets"])  # unlogged
        missed = {s["name"] for s in run["sets"] if s["missed"]}
        assert {s["name"] for s in run["long_sets"]} == missed  # only the runs with a miss, again
        for again in run["long_sets"]:
            first = next(s for s in run["sets"] if s["name"] == again["name"])
            k = min(first["missed"]) - 1  # the first missed leg (missed: 1-based target numbers)
            # deterministic: the same run up to the first miss (after it the robot starts elsewhere)
            assert again["per_target_sct"][:k] == first["per_target_sct"][:k]
            assert again["per_target_s"][:k] == first["per_target_s"][:k]
            assert again["per_target_s"][k] >= first["per_target_s"][k] - 1e-9  # not reached before 20 s
    for name in ("conventional-exec-blend", "fuzzy-exec-crisp"):  # the cross-execution variants too
        assert {"procedure", "size_at_n", "coverage_at_n", "mde_ratio", "reason"} <= set(
            analysis["versus_conventional"][name]
        )
    assert "conventional-exec-blend" not in analysis.get("curves", {}).get("variants", {})
    report = (out / "report.md").read_text()
    assert "## Learning apart from execution" in report and "| fuzzy | " in report
    assert "## Headline: success weighted by completion time (SCT), failures counted" in report
    assert "## Slowness apart from failure" in report and "(n < 5)" in report


def test_report_names_the_claim_each_smoothness_measure_tests(tiny_study) -> None:
    out, _ = tiny_study
    report = (out / "report.md").read_text()
    assert "normalised IQM" in report and "whole policies" in report
    assert "Against the paper's Tables VII-VIII" in report
    for claim in ('"abrupt transitions of action", command changes', '"smoother paths", mid-leg corners'):
        assert claim in report
    assert "abrupt turns per test run" not in report  # the older measure left the headline


def test_old_results_without_paths_still_read(tiny_study) -> None:
    from omniq.study.base.records import SetRecord

    out, _ = tiny_study
    data = json.loads((out / "results.json").read_text())["study"]["runs"][0]["sets"][0]
    del data["paths"]
    assert SetRecord.from_dict(data).paths is None


def test_results_json_reads_back_into_records_that_give_the_same_analysis(tiny_study) -> None:
    from omniq.files import strict_json
    from omniq.study.analysis.summary import analyse
    from omniq.study.base.records import StudyRecord

    out, config = tiny_study
    results = json.loads((out / "results.json").read_text())
    study = StudyRecord.from_dict(results["study"])
    assert [v.name for v in config.variants] == study.variant_order
    assert set(study.by_variant()) == {v.name for v in config.variants}
    assert json.loads(strict_json(analyse(study).to_dict())) == results["analysis"]


def test_the_papers_protocol_stands_beside_ours(tiny_study) -> None:
    """Every policy is also evaluated as it stood at the end of the curriculum, and reported."""
    out, config = tiny_study
    results = json.loads((out / "results.json").read_text())
    protocol = results["analysis"]["paper_protocol"]
    assert set(protocol["variants"]) == {v.name for v in config.variants}
    assert set(protocol["versus_conventional"]) == {v.name for v in config.variants} - {"conventional"}
    for run in results["study"]["runs"]:
        (first,) = run["curriculum_sets"]
        assert first["name"] == "Test1" and Path(first["log"]).is_file()
    assert "The paper's protocol" in (out / "report.md").read_text()


def _refuse(constant: str) -> None:
    raise ValueError(f"{constant} is not JSON")


def test_a_study_without_logs_reports_its_path_measures_as_undefined(tmp_path) -> None:
    """--no-log: the study completes without trajectory figures, and results.json is standard JSON
    whose undefined measures are null (they read back as undefined)."""
    from omniq.study.base.records import StudyRecord

    quick = StudyConfig.quick(seeds=1, workers=1)
    config = replace(
        quick, variants=MAIN[:2], log=False, max_episodes=10, continuation_episodes=3, generated_sets=0
    )
    out = reproduce(
        config, tmp_path / "results", options=EngineOptions(workers=config.workers, bare_seconds=BARE)
    )
    text = (out / "results.json").read_text()
    results = json.loads(text, parse_constant=_refuse)
    assert not any(name.startswith("trajectories_") for name in results["figures"])
    first = results["study"]["runs"][0]["sets"][0]
    assert first["log"] == "" and first["paths"] is None
    assert results["analysis"]["variants"]["fuzzy"]["smoothness"] == {}
    assert results["analysis"]["variants"]["fuzzy"]["path_shape"] == {}
    study = StudyRecord.from_dict(results["study"])
    assert study.runs[0].sets[0].paths is None
    assert study.runs[0].sets[0].elapsed_s > 0


def test_the_page_and_the_video_and_a_moved_study_rerendered(tiny_study, tmp_path) -> None:
    from omniq.cli import main

    out, _ = tiny_study
    page = (out / "report.html").read_text()
    videos = list(out.glob("side_by_side_*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0 and f'href="{videos[0].name}"' in page
    moved = tmp_path / "moved"
    out.rename(moved)  # the logs' paths in results.json lead nowhere now: found in the moved store
    try:
        assert main(["report", str(moved), "--out", str(tmp_path / "again")]) == 0
    finally:
        moved.rename(out)
    again = tmp_path / "again"
    assert (again / "trajectories_Test1.png").is_file() and (again / "report.html").is_file()
    assert f'href="{videos[0].name}"' not in (again / "report.html").read_text()  # no video there, none made
