"""Learning curves by experience (omniq.study.analysis.curves) and their report section and figure,
on hand-made records whose answers are known: the IQM of 5 seeds is the mean of the middle three."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniq.study.analysis.curves import crossing, learning_curves, to_level, variant_curve
from omniq.study.base.records import EpisodeHistory, JobRecord, SetRecord, StudyRecord, TrainingRecord
from omniq.task.training import CurvePoint

STEPS = [100, 200, 300, 400, 500]  # K = 100, a budget of 500
RISING = [0.1, 0.5, 0.8, 0.95, 1.0]  # 90 % of its final 1.0 first at 400 steps
REPS = 300  # enough for the orderings these tests check, and fast


def _curve(score: list[float], success: list[float] | None = None) -> list[dict]:
    success = success or score
    return [
        {"control_steps": s, "sim_seconds": s * 0.5, "episode": k, "score": a, "success": b}
        for k, (s, a, b) in enumerate(zip(STEPS, score, success))
    ]


def _run(variant: str, seed: int, curve: list[dict]) -> JobRecord:
    sets = [SetRecord("Test1", 10.0, 1, 1, (10.0,), (), (0.0,), "")]
    training = TrainingRecord(
        "", 10, 10, 1, True, 1.0, EpisodeHistory([], [], []), [0] * 16, curve=[CurvePoint(**p) for p in curve]
    )
    return JobRecord(variant, seed, sets, training)


def _study(runs: list[JobRecord], **config) -> StudyRecord:
    oracle = JobRecord("oracle", 0, [SetRecord("Test1", 5.0, 1, 1, (5.0,), (), (0.0,), "")])
    order = list(dict.fromkeys(r.variant for r in runs))
    return StudyRecord({"budget_steps": 500, "checkpoint_every": 100, **config}, 1.0, runs, oracle, order)


def test_identical_seeds_give_their_curve_exactly_and_the_known_crossings() -> None:
    runs = [_run("same", seed, _curve(RISING)) for seed in range(5)]
    curve = variant_curve(runs, reps=REPS)
    assert curve.control_steps == STEPS and not curve.truncated and curve.seed_points == [5] * 5
    assert [p.point for p in curve.score] == pytest.approx(RISING)
    assert all(p.low == p.point == p.high for p in curve.score)  # no spread between seeds
    # crossed at 400, after the checkpoint at 300: known to (300, 400] (interval-censored)
    assert curve.to_score_90.steps.as_dict() == {"point": 400.0, "low": 300.0, "high": 400.0}
    assert curve.to_score_90.after == 300
    assert curve.to_success_90.steps.point == 400.0  # success RISING: 0.95 >= 0.9 first at 400
    assert not curve.to_score_90.point_censored and not curve.to_score_90.high_censored
    assert curve.auc.point == pytest.approx(np.mean(RISING))
    assert curve.late.point == pytest.approx(1.0)  # the last quarter of 5 checkpoints: the last one


def test_the_late_score_is_the_last_quarter_and_a_collapse_at_the_end_moves_it_less_than_the_final() -> None:
    from omniq.study.analysis.curves import late_window

    matrix = np.arange(40, dtype=float).reshape(2, 20)
    assert late_window(matrix).tolist() == [list(range(15, 20)), list(range(35, 40))]
    assert late_window(matrix[:, :3]).tolist() == [[2.0], [22.0]]  # at least one checkpoint

    def long_curve(last: float) -> list[dict]:  # 20 checkpoints at 0.7, the last one at `last`
        scores = [0.7] * 19 + [last]
        return [
            {
                "control_steps": 100 * (k + 1),
                "sim_seconds": 50.0 * (k + 1),
                "episode": k,
                "score": a,
                "success": 1.0,
            }
            for k, a in enumerate(scores)
        ]

    runs = [_run("dips", seed, long_curve(0.0 if seed < 3 else 0.7)) for seed in range(5)]
    curve = variant_curve(runs, reps=REPS)  # three of five seeds collapse at the last checkpoint
    assert curve.score[-1].point == pytest.approx(0.7 / 3)  # the IQM of 0, 0, 0, 0.7, 0.7
    # each collapsed seed's last 5: (4 x 0.7 + 0) / 5 = 0.56; the IQM of 0.56 x 3, 0.7 x 2
    assert curve.late.point == pytest.approx((0.56 + 0.56 + 0.7) / 3)


def test_the_iqm_drops_the_best_and_the_worst_seed_and_the_band_holds_it() -> None:
    offsets = [-0.3, -0.05, 0.0, 0.05, 0.02]  # the middle three of each checkpoint: -0.05, 0, 0.02
    base = [0.2, 0.4, 0.5, 0.6, 0.7]
    runs = [_run("spread", seed, _curve([b + o for b in base])) for seed, o in enumerate(offsets)]
    curve = variant_curve(runs, reps=REPS)
    expected = [b + (-0.05 + 0.0 + 0.02) / 3 for b in base]
    assert [p.point for p in curve.score] == pytest.approx(expected)
    for p in curve.score:
        assert p.low <= p.point <= p.high and p.low < p.high
    # 90 % of the final 0.69: 0.621, which the IQM curve first passes at 500 (0.59 at 400)
    assert curve.to_score_90.steps.point == 500.0 and not curve.to_score_90.point_censored


def test_a_level_never_reached_is_censored_at_the_last_checkpoint_not_dropped() -> None:
    good, bad = [0.0, 0.5, 0.9, 1.0, 1.0], [0.0] * 5
    # 3 good seeds of 5: the IQM success (middle three) peaks at 0.667, never 0.9: censored; resamples
    # with 4 or 5 good seeds (a third of them) reach it at 300
    runs = [_run("mixed", seed, _curve(RISING, good if seed < 3 else bad)) for seed in range(5)]
    cross = variant_curve(runs, reps=REPS).to_success_90
    assert cross.point_censored and cross.high_censored and cross.censored_at == 500
    assert cross.steps.point == 500.0 and cross.steps.high == 500.0 and cross.steps.low == 200.0
    assert cross.after == 500  # censored: nothing brackets it
    # 4 good seeds: the IQM reaches 0.9 at 300; a quarter of the resamples draw 2 bad seeds and never do
    success = np.array([good] * 4 + [bad])
    cross = crossing(success, STEPS, to_level(STEPS), reps=REPS)
    assert cross.steps.point == 300.0 and not cross.point_censored
    assert cross.high_censored and cross.steps.high == 500.0 and cross.steps.low == 200.0
    assert cross.after == 200  # reached by 300, after 200


def test_shorter_curves_truncate_the_variant_and_mismatched_checkpoints_skip_it() -> None:
    runs = [_run("short", seed, _curve(RISING)[: 5 - (seed == 2)]) for seed in range(3)]
    other = [_run("other-k", seed, _curve(RISING)) for seed in range(2)]
    other[1] = replace(
        other[1],
        training=replace(
            other[1].training,
            curve=[CurvePoint(**{**p, "control_steps": 2 * p["control_steps"]}) for p in _curve(RISING)],
        ),
    )
    analysis = learning_curves(_study([*runs, *other, _run("plain", 0, [])]), reps=REPS)
    curve = analysis.variants["short"]
    assert curve.truncated and curve.seed_points == [5, 5, 4] and curve.control_steps == STEPS[:4]
    assert curve.to_score_90.steps.point == 400.0  # 90 % of its final 0.95 (at 400): 0.855 at 400
    assert "other-k" not in analysis.variants and "different control steps" in analysis.skipped["other-k"]
    assert "plain" not in analysis.variants and "plain" not in analysis.skipped  # no curve at all
    data = analysis.to_dict()
    assert data["budget_steps"] == 500 and data["variants"]["short"]["seed_points"] == [5, 5, 4]
    assert set(data["variants"]["short"]["to_success_90"]) == {
        "steps",
        "after",
        "censored_at",
        "point_censored",
        "high_censored",
    }


def test_no_checkpoints_no_curves(synthetic_study, synthetic_analysis) -> None:
    assert learning_curves(synthetic_study) is None
    assert synthetic_analysis.curves is None and "curves" not in synthetic_analysis.to_dict()


def test_report_section_and_figure(synthetic_analysis, tmp_path) -> None:
    from omniq.study.report.curves import FIGURE, curve_figures, curves_section

    good, bad = [0.0, 0.5, 0.9, 1.0, 1.0], [0.0] * 5
    runs = [_run("five", seed, _curve(RISING)) for seed in range(5)]
    runs += [_run("two", seed, _curve(RISING, good if seed == 0 else bad)) for seed in range(2)]
    analysis = replace(synthetic_analysis, curves=learning_curves(_study(runs), reps=REPS))
    assert analysis.to_dict()["curves"]["variants"]["five"]["to_score_90"]["steps"]["point"] == 400.0
    text = "\n".join(curves_section(analysis))
    assert "## Learning curves by experience" in text and "budget of 500 control steps" in text
    five = next(line for line in text.splitlines() if line.startswith("| five |"))
    assert "| (300, 400] [300, 400] |" in five and "n < 5" not in five  # known to its checkpoints
    two = next(line for line in text.splitlines() if line.startswith("| two |"))
    assert two.count("n < 5") == 6 and ">= 500 (n < 5)" in two  # the IQM of 2 seeds never reaches 0.9
    [figure] = curve_figures(analysis, tmp_path)
    assert figure.name == FIGURE and figure.stat().st_size > 10_000


def test_the_band_is_the_whole_policy_bootstrap_of_each_checkpoint() -> None:
    from omniq.study.analysis.curves import checkpoint_intervals, iqm_curve
    from omniq.study.analysis.statistics import bootstrap_ci, iqm

    matrix = np.random.default_rng(3).random((6, 4))
    assert iqm_curve(matrix) == pytest.approx([iqm(matrix[:, j]) for j in range(4)])
    assert checkpoint_intervals(matrix, REPS) == [
        bootstrap_ci(matrix[:, [j]], iqm, reps=REPS, rng=0) for j in range(4)
    ]


def test_learning_cost_against_states_only_where_the_curves_span_several_state_counts(tmp_path) -> None:
    from omniq.study.analysis.summary import analyse
    from omniq.study.report.curves import STATES_FIGURE, states_figures, states_section

    slow = [0.0, 0.1, 0.2, 0.4, 0.5]  # 90 % of its final 0.5 never before 500
    runs = []
    for name, states, score in (("crisp-16", 16, RISING), ("crisp-256", 256, slow), ("fuzzy-16", 16, RISING)):
        for seed in range(5):
            run = _run(name, seed, _curve(score))
            runs.append(replace(run, training=replace(run.training, greedy_actions=[0] * states)))
    analysis = analyse(_study(runs))
    text = "\n".join(states_section(analysis))
    assert "## Learning cost against the number of states" in text
    rows = [line for line in text.splitlines() if line.startswith("| crisp-") or line.startswith("| fuzzy-")]
    assert [row.split(" | ")[:3] for row in rows] == [
        ["| crisp-16", "16", "5"],
        ["| crisp-256", "256", "5"],
        ["| fuzzy-16", "16", "5"],
    ]
    assert "| 0.500 [0.500, 0.500] |" in rows[1] and "| (400, 500] [400, 500] |" in rows[1]
    assert "| (300, 400] [300, 400] |" in rows[0]
    [figure] = states_figures(analysis, tmp_path)
    assert figure.name == STATES_FIGURE and figure.stat().st_size > 10_000
    one_count = analyse(_study([r for r in runs if r.variant != "crisp-256"]))
    assert states_section(one_count) == [] and states_figures(one_count, tmp_path / "none") == []
