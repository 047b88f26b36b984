"""`omniq compare` (omniq.study.analysis.comparison and .contrasts, omniq.study.report.compare): studies
side by side from their results.json, and pairs of variants of one study with the Holm correction."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from omniq.cli import main
from omniq.files import strict_json
from omniq.study.analysis.contrasts import contrast_variants
from omniq.study.base.records import StudyRecord
from omniq.study.report.compare import contrast_tables


def _results_folder(folder: Path, study: StudyRecord, analysis: dict) -> Path:
    """`folder` holding a results.json shaped as `omniq reproduce` writes it (format version, engine
    numbers at the top, the analysis and the study's records)."""
    folder.mkdir()
    results = {"format_version": 2, "workers": 1, "wall_time_s": study.wall_time_s, "analysis": analysis}
    results["study"] = study.to_dict()
    (folder / "results.json").write_text(strict_json(results))
    return folder


def _table_rows(lines: list[str]) -> dict[str, list[str]]:
    """The body rows of markdown tables, by their first cell (a later table's row replaces an earlier)."""
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines if line.startswith("| ")]
    return {row[0]: row[1:] for row in cells if row[0] != "measure"}


def _contrast_study(seeds: int) -> StudyRecord:
    """Variant "a" reaches validation success 0.9 at 200 control steps on every seed; "b" at 400,
    except seed 0, which never does (censored at the budget, 500); b's seed 1 scores 0 at 400. Each
    leg of a run scores SCT `sct` and varies its command by `variation` over 1 m."""
    from omniq.logs.legs import LegShape
    from omniq.study.base.records import EpisodeHistory, JobRecord, SetRecord, TrainingRecord
    from omniq.task.training import CurvePoint

    def run(variant: str, seed: int, reach_at: int | None, sct: float, variation: float) -> JobRecord:
        dip = {400: 0.0} if (variant, seed) == ("b", 1) else {}  # b's seed 1 collapses once, at 400
        success = [0.95 if reach_at is not None and s >= reach_at else 0.5 for s in (100, 200, 300, 400, 500)]
        curve = [
            CurvePoint(control_steps=s, sim_seconds=s / 2, episode=k, score=dip.get(s, sct), success=p)
            for k, (s, p) in enumerate(zip((100, 200, 300, 400, 500), success))
        ]
        legs = LegShape(1, 1.0, 2.0, 0.5, 9.0, 1, variation)
        sets = [SetRecord("Test1", 2.0, 1, 1, (2.0,), (), (0.0,), "", None, (0.9,), (sct,), (1.0,), legs)]
        training = TrainingRecord("", 10, 10, 1, True, 1.0, EpisodeHistory([], [], []), [0] * 16, curve=curve)
        return JobRecord(variant, seed, sets, training)

    runs = [run("a", s, 200, 0.8, 1.0) for s in range(seeds)]
    runs += [run("b", s, None if s == 0 else 400, 0.6, 3.0) for s in range(seeds)]
    oracle = JobRecord("oracle", 0, runs[0].sets)
    return StudyRecord({"budget_steps": 500, "checkpoint_every": 100}, 1.0, runs, oracle, ["a", "b"])


def test_two_studies_side_by_side(synthetic_study, synthetic_analysis, tmp_path, capsys) -> None:
    analysis = json.loads(strict_json(synthetic_analysis.to_dict()))
    one = _results_folder(tmp_path / "study-a", synthetic_study, analysis)
    two = _results_folder(tmp_path / "study-b", synthetic_study, analysis)
    assert main(["compare", f"one={one}", str(two)]) == 0
    lines = capsys.readouterr().out.splitlines()
    fuzzy = synthetic_analysis.versus_conventional["fuzzy"].sct_ratio.point
    rows = [line for line in lines if line.startswith(("| one | fuzzy |", "| study-b | fuzzy |"))]
    assert len(rows) == 2 and all(f"{fuzzy:.2f} (n < 5)" in row for row in rows)  # 2 seeds: no interval
    assert any(line.startswith("| one | oracle | - |") for line in lines)

    undefined = json.loads(
        json.dumps(analysis)
    )  # a baseline that scored 0: the ratio is null in results.json
    undefined["versus_conventional"]["fuzzy"]["sct_ratio"] = {"point": None, "low": None, "high": None}
    three = _results_folder(tmp_path / "zero", synthetic_study, undefined)
    assert main(["compare", str(three)]) == 0
    (row,) = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| zero | fuzzy |")]
    assert row.split(" | ")[6] == "undefined"  # the ratio's column

    assert main(["compare", str(one), str(two), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["study"], r["variant"]) for r in rows][:2] == [
        ("study-a", "conventional"),
        ("study-a", "fuzzy"),
    ]
    assert rows[1]["sct_ratio"]["point"] == pytest.approx(fuzzy) and rows[1]["seeds"] == 2


def test_compare_refuses_what_is_no_study_in_one_line(synthetic_study, tmp_path, capsys) -> None:
    assert main(["compare", f"x={tmp_path / 'none'}"]) == 2
    assert "no such folder" in capsys.readouterr().err
    assert main(["compare", "=folder"]) == 2
    assert "LABEL=FOLDER" in capsys.readouterr().err
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "results.json").write_text('{"format_version": 2, "runs": []}')
    assert main(["compare", str(tmp_path / "other")]) == 2
    assert "not a study analysis" in capsys.readouterr().err
    broken = _results_folder(tmp_path / "broken", synthetic_study, {"variants": {"fuzzy": {"seeds": 2}}})
    assert main(["compare", str(broken)]) == 2
    err = capsys.readouterr().err
    assert "not a study analysis" in err and len(err.strip().splitlines()) == 1


def test_contrast_gives_the_known_differences_and_counts_a_censored_seed_at_the_budget() -> None:
    rows = _table_rows(contrast_tables(contrast_variants(_contrast_study(5), [("a", "b")])))
    assert rows["SCT on the test sets"][:3] == ["0.800", "0.600", "0.200 [0.200, 0.200]"]
    # b: seeds 1-4 at 400, seed 0 censored at 500 -> mean 420; a: 200 on every seed
    assert rows["control steps to success 0.9"][:2] == ["200.000", "420.000"]
    assert rows["control steps to success 0.9"][2].startswith("-220.000 [")
    assert rows["command variation per metre"][2] == "-2.000 [-2.000, -2.000]"
    assert rows["late validation score (last quarter)"][:2] == ["0.800", "0.600"]  # the last point
    assert rows["worst validation score (second half)"][:2] == ["0.800", "0.480"]  # (4 x 0.6 + 0) / 5


def test_contrast_gives_no_interval_under_5_seeds_and_holm_spans_every_pair() -> None:
    table = contrast_tables(contrast_variants(_contrast_study(4), [("a", "b")]))
    assert "(n < 5)" in table[-1] and table[-1].endswith("| - |")
    found = contrast_variants(_contrast_study(5), [("a", "b"), ("b", "a")])
    both = contrast_tables(found)
    assert "Holm over the 14 comparisons" in both[0] and "b against a, 5 seeds a side:" in both
    assert _table_rows(both)["SCT on the test sets"][2] == "-0.200 [-0.200, -0.200]"  # the last pair's row
    measures = [m for pair in found.pairs for m in pair.measures]
    assert all(m.holm_p >= m.p_value for m in measures)  # the adjustment only raises a p-value
    assert found.smallest_p == pytest.approx(2 / 252)  # the exact test at 5 seeds a side
    assert not found.decidable and "cannot reach 0.05" in both[0]  # 14 x 2/252 > 0.05
    assert all(line.split("|")[-3].strip() == "-" for line in both if line.startswith("| SCT"))


def test_each_contrast_carries_its_size_and_coverage_measured_at_its_seeds() -> None:
    """Known answers: a constant difference is covered by every simulated study; b's steps to success
    (four seeds at 400, one censored at 500; a's all 200) give a study whose five draws of b are all 400
    with probability 0.8^5 = 0.328, a zero-variance interval that misses the true -220, and the Welch
    interval covers it otherwise: coverage 1 - 0.328."""
    (pair,) = contrast_variants(_contrast_study(5), [("a", "b")]).pairs
    rows = {m.measure: m for m in pair.measures}
    assert rows["SCT on the test sets"].coverage_at_n == 1.0
    steps = rows["control steps to success 0.9"]
    assert abs(steps.coverage_at_n - (1 - 0.8**5)) < 0.05  # 1,000 simulated studies: +-0.015 each
    assert all(0 <= m.size_at_n <= 0.06 for m in pair.measures)
    table = contrast_tables(contrast_variants(_contrast_study(5), [("a", "b")]))
    assert _table_rows(table)["control steps to success 0.9"][-1] == (
        f"{steps.size_at_n:.3f}, {steps.coverage_at_n:.3f}"
    )
    (small,) = contrast_variants(_contrast_study(4), [("a", "b")]).pairs
    assert all(m.size_at_n is None and m.coverage_at_n is None for m in small.measures)  # under 5 seeds


def test_compare_pairs_on_the_command_line(tmp_path, capsys) -> None:
    folder = _results_folder(tmp_path / "study", _contrast_study(6), {"variants": {}})
    assert main(["compare", str(folder), "--pairs", "a", "b"]) == 0
    rows = _table_rows(capsys.readouterr().out.splitlines())
    assert rows["SCT on the test sets"][3] == f"{2 / 924 * 7:.3f}"  # exact test's least p x 7 (Holm's first)
    assert main(["compare", str(folder), "--pairs", "a", "b", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["family"] == 7 and found["decidable"]  # 7 x 2/924 < 0.05 (7 x 2/252 at 5 seeds is not)
    (pair,) = found["pairs"]
    assert pair["a"] == "a" and pair["reliable"] and len(pair["measures"]) == 7
    for argv, says in (
        ([str(folder), "--pairs", "a"], "come in pairs"),
        ([str(folder), "--pairs", "a", "c"], "no variant 'c'"),
        ([str(folder), "--pairs", "a", "a"], "against itself"),
        ([str(folder), str(folder), "--pairs", "a", "b"], "within one study"),
        ([str(tmp_path / "missing"), "--pairs", "a", "b"], "no such folder"),
    ):
        assert main(["compare", *argv]) == 2, argv
        assert says in capsys.readouterr().err, argv


def test_a_study_without_checkpoints_is_contrasted_on_its_test_set_measures() -> None:
    from dataclasses import replace

    from omniq.study.analysis.contrasts import WITHOUT_CURVES

    study = _contrast_study(5)
    runs = [replace(r, training=replace(r.training, curve=[])) for r in study.runs]
    found = contrast_variants(replace(study, runs=runs), [("a", "b")])
    assert found.measures == WITHOUT_CURVES and found.family == 2
    table = contrast_tables(found)
    assert table[0].startswith("The study has no learning curves") and "(2 measures x 1 pairs)" in table[0]
    assert _table_rows(table)["SCT on the test sets"][2] == "0.200 [0.200, 0.200]"
