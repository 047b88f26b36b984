"""The deep baselines' pool (omniq.study.baselines) and its page and figure (omniq.study.report.baselines,
docs/findings/_templates/deep-baselines.md.in), on a stand-in pooled results.json: no torch, no SB3.

The fixture's deep-baseline numbers are made up (a test fixture, not results); the tabular part is the
shipped findings/budget-5000 study's, read as `pool` reads it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from omniq.errors import OmniqError
from omniq.study import baselines as B
from omniq.study.report import findings as F
from omniq.study.report.baselines import FIGURE, curves_figure, run_md

REPO = Path(__file__).resolve().parents[2]
BUDGET_5000 = REPO / "findings" / "budget-5000"
AT_BEST = REPO / "findings" / "tuning" / "at-best"
STEPS = [500, 1_000, 1_500, 2_000, 3_000, 4_000, 5_000, 10_000, 20_000, 50_000, 100_000, 150_000]


def _interval(point: float, half: float = 0.05, top: float = 1.0) -> dict[str, float]:
    return {"point": point, "low": max(0.0, point - half), "high": min(top, point + half)}


def _comparison(ratio: float) -> dict:
    """An entry as `comparison(...).to_dict()` writes it, the keys the page reads."""
    return {
        "sct_ratio": _interval(ratio, 0.2, top=10.0),
        "sct_p_value": 0.0079,
        "sct_p_holm": 0.0474,
        "procedure": "Welch t interval on the log ratio of mean per-seed scores",
        "size_at_n": 0.05,
        "coverage_at_n": 0.94,
        "mde_ratio": 1.3,
    }


def _final(config: str, level: float, seeds: list[int]) -> dict:
    """A stand-in `pool_final` entry: a curve rising to `level`, made-up scores and costs."""
    curve = [level * min(1.0, s / 20_000) for s in STEPS]
    return {
        "config": config,
        "seeds": seeds,
        "control_steps": STEPS[-1],
        "training_wall_s": {"mean": 1234.5, "min": 1100.0, "max": 1400.0},
        "env_steps_per_s": {"mean": 121.5, "min": 107.1, "max": 136.4},
        "training_cpu_s": {"mean": 800.0, "min": 790.0, "max": 810.0},
        "cpu_s_per_1000_steps": 5.33,
        "test_sct_mean": level,
        "test_sct_by_seed": {"mean": level, "min": level - 0.1, "max": level + 0.1},
        "scores": {
            "seeds": len(seeds),
            "sct": _interval(level),
            "success": _interval(0.95, 0.04),
            "normalised_iqm": _interval(1.4, 0.1, top=10.0),
        },
        "generated": {"sets": 16, "seeds": len(seeds), "sct": _interval(level - 0.02)},
        "curve": {
            "seeds": len(seeds),
            "control_steps": STEPS,
            "score": [_interval(c) for c in curve],
            "success": [_interval(min(1.0, 1.2 * c)) for c in curve],
            "late": _interval(level),
        },
        "at_tabular_budget": {
            "control_steps": 5_000,
            "score": _interval(curve[6]),
            "success": _interval(0.3),
        },
        "to_success_90_text": "(10,000, 20,000] [10,000, 50,000]",
        "versus_tabular": {
            name: _comparison(r) for name, r in (("conventional", 1.2), ("fuzzy", 1.1), ("fql", 1.05))
        },
    }


def pooled(complete: bool = True) -> dict:
    """A stand-in pooled results.json of `experiments/sb3_baselines.py pool` (a test fixture)."""
    curves, _ = B.tabular_study(BUDGET_5000)
    done = {"dqn": [100, 101, 102, 103, 104], "ppo": [100, 101, 102, 103, 104] if complete else [100, 101]}
    is_complete, note = B.completeness(done, (100, 101, 102, 103, 104))
    return {
        "script": "sb3_baselines",
        "complete": is_complete,
        "note": note,
        "tune_seeds": [0, 1],
        "tune_steps": 30_000,
        "tuning_sets": ["G2-01", "G2-02", "G2-03", "G2-04"],
        "curve_sets": ["G2-05", "G2-06", "G2-07", "G2-08"],
        "final_seeds": [100, 101, 102, 103, 104],
        "final_steps": 150_000,
        "tabular": B.tabular_entry(curves, "findings/budget-5000"),
        "tabular_tuned": B.tabular_entry(B.tabular_study(AT_BEST)[0], "findings/tuning/at-best"),
        "algorithms": {
            algo: {"tuning": {}, "best": config, "final": _final(config, level, done[algo])}
            for algo, config, level in (("dqn", "study", 0.62), ("ppo", "study-gamma0.99", 0.55))
        },
    }


def _render(tmp_path: Path, results: dict) -> str:
    """The deep-baselines page as `omniq findings` renders it from `results` in a checkout at tmp_path."""
    (tmp_path / "docs/findings").mkdir(parents=True)
    shutil.copytree(REPO / "docs/findings/_templates", tmp_path / "docs/findings/_templates")
    shutil.copy(REPO / "docs/findings/findings.json", tmp_path / "docs/findings/findings.json")
    (tmp_path / "findings/deep-baselines").mkdir(parents=True)
    (tmp_path / "findings/deep-baselines/results.json").write_text(json.dumps(results))
    finding = next(f for f in F.load_manifest(tmp_path) if f.name == "deep-baselines")
    page = F.render(tmp_path, finding)
    assert page.regenerated
    return page.text


def test_the_page_renders_from_a_pooled_results_json(tmp_path: Path) -> None:
    text = _render(tmp_path, pooled())
    assert "{{" not in text and "PPO" in text and "DQN" in text and "150,000 control steps" in text
    assert "| DQN | `study` | 5 | 150,000 | 0.620 [0.570, 0.670] |" in text
    assert (
        "1.20 [1.00, 1.40] (p 0.008, Holm 0.047; 0.050, 0.940)" in text
    )  # the calibrated comparison, with its size
    assert "every planned final seed of each algorithm (5: 100, 101, 102, 103, 104)" in text
    assert "validation sets G2-05-G2-08" in text and "sets G2-01-G2-04" in text
    assert "withdrawn" in text and "0.426" not in text
    shipped = json.loads((BUDGET_5000 / "results.json").read_text())["analysis"]["curves"]["variants"]
    assert f"| fuzzy | {shipped['fuzzy']['score'][-1]['point']:.3f}" in text  # the tabular study's own
    tuned = json.loads((AT_BEST / "results.json").read_text())["analysis"]["curves"]["variants"]
    assert f"| FQL, tuned | {tuned['fql']['score'][-1]['point']:.3f}" in text  # at the tuned settings
    assert "`findings/tuning/at-best`" in text


def test_a_partial_pool_says_so_on_the_page_and_the_figure(tmp_path: Path) -> None:
    results = pooled(complete=False)
    assert not results["complete"]
    text = _render(tmp_path, results)
    assert "a PARTIAL run: DQN 5 of 5 seeds (100, 101, 102, 103, 104); PPO 2 of 5 seeds (100, 101)" in text
    md = run_md(results | {"pooled": B.pooled_by()}, "python x.py")
    assert "The pool holds a PARTIAL run: DQN 5 of 5 seeds" in md and "python x.py final --algo ppo" in md
    assert "- **PPO training wall time:** the search 0 s, the finals 2,469 s" in md  # 2 seeds x 1,234.5 s
    assert "- **Pooled:** 20" in md and " UTC on commit " in md


def test_the_figure_puts_both_on_one_log_axis(tmp_path: Path) -> None:
    path = curves_figure(pooled(), tmp_path / FIGURE)
    assert path.stat().st_size > 20_000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_completeness_and_the_refusal_to_pool_a_partial_run(tmp_path: Path) -> None:
    planned = (100, 101, 102)
    assert B.completeness({"dqn": [100, 101, 102], "ppo": [102, 101, 100]}, planned)[0]
    assert B.pool_problem(tmp_path, {"dqn": [100, 101, 102], "ppo": [100, 101, 102]}, planned, False) is None
    problem = B.pool_problem(tmp_path, {"dqn": [100, 101, 102], "ppo": [100]}, planned, False)
    assert "PPO 1 of 3 seeds (100)" in problem and "--partial" in problem and "\n" not in problem
    assert B.pool_problem(tmp_path, {"dqn": [100], "ppo": [101]}, planned, True) is None
    assert "no final seed of ppo" in B.pool_problem(tmp_path, {"dqn": [100], "ppo": []}, planned, True)


def test_the_tabular_study_is_read_as_shipped() -> None:
    curves, runs = B.tabular_study(BUDGET_5000)
    assert sorted(runs) == ["conventional", "fql", "fuzzy"] and {len(r) for r in runs.values()} == {5}
    entry = B.tabular_entry(curves, "findings/budget-5000")
    assert entry["budget_steps"] == 5_000 and entry["validation_sets"] == [5, 8]
    fuzzy = entry["variants"]["fuzzy"]
    assert fuzzy["at_budget"]["control_steps"] == 5_000 and fuzzy["to_success_90_text"].startswith("(")
    with pytest.raises(OmniqError, match="no learning curves"):
        B.tabular_study(REPO / "findings" / "default")


def test_spread_and_a_crossing_never_reached() -> None:
    assert (
        B.spread([1.0, 2.0, 6.0]) == {"mean": 3.0, "min": 1.0, "max": 6.0} and B.spread([1.0, None]) is None
    )
    never = {"steps": {"point": 150_000, "low": 150_000, "high": 150_000}, "after": 150_000}
    never |= {"censored_at": 150_000, "point_censored": True, "high_censored": True}
    assert B.crossing_text(never, 5).startswith(">= 150,000 [")


def test_the_pool_s_comparisons_are_one_holm_family() -> None:
    pooled = {
        algo: {"final": {"versus_tabular": {m: {"sct_p_value": p} for m, p in zip(("a", "b", "c"), ps)}}}
        for algo, ps in (("dqn", (0.01, 0.04, 0.5)), ("ppo", (0.02, 0.03, 0.9)))
    }
    pooled["sac"] = {"tuning": {}, "best": None}  # tuned only: no comparisons
    B.holm_family(pooled)
    adjusted = [pooled[a]["final"]["versus_tabular"][m]["sct_p_holm"] for a in ("dqn", "ppo") for m in "abc"]
    assert adjusted == [0.06, 0.12, 1.0, 0.1, 0.12, 1.0]  # 6 x 0.01, then 5 x 0.02, 4 x 0.03 (kept monotone)
