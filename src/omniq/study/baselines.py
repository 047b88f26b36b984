"""Deep baselines pooled over their seeds as the study pools a method (`experiments/sb3_baselines.py
pool`): their final policies' scores with the study's whole-policy intervals, their learning curves as
the study summarises a variant's (`omniq.study.analysis.curves`), and their SCT against the tabular
methods' at the budget-5000 study (`findings/budget-5000/`) by the study's calibrated comparison
(`omniq.study.analysis.scores.comparison`: Welch t interval of the ratio of mean per-seed SCT, exact
permutation p-value, their size and coverage measured at these seed counts), the p-values of one pool
Holm-corrected as one family.

The seed reports are the script's JSON files (a final seed's: its training's numbers, its curve and its
`omniq.evaluate_policy` result); everything here reads those dicts and returns results.json's parts.
The seed is the unit of every interval: a resampled seed brings all its sets.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from omniq.errors import OmniqError
from omniq.files import strict_json, write_text
from omniq.inputs import read_json
from omniq.provenance import git_revision, versions
from omniq.study.analysis.curves import Crossing, points_curve
from omniq.study.analysis.resampling import holm
from omniq.study.analysis.scores import comparison
from omniq.study.analysis.statistics import Interval
from omniq.study.base.records import JobRecord
from omniq.study.external import LONG_TARGET_TIME_LIMIT, oracle_runs, summarise
from omniq.study.report.curves import crossing_cell
from omniq.task.evaluation import TestSet

TABULAR = ("conventional", "fuzzy", "fql")  # the tabular methods the baselines are set beside


def spread(values: Sequence[float | None]) -> dict[str, float] | None:
    """Mean, least and largest of `values` (None where any is missing)."""
    if not values or any(v is None for v in values):
        return None
    array = np.asarray(values, dtype=float)
    return {
        "mean": round(float(array.mean()), 2),
        "min": round(float(array.min()), 2),
        "max": round(float(array.max()), 2),
    }


def tabular_study(folder: Path) -> tuple[dict, dict[str, list[JobRecord]]]:
    """A shipped study's learning curves (results.json's ``analysis.curves``) and its final policies'
    records of the `TABULAR` methods (store/jobs/*/job.json), by method; OmniqError where it has none."""
    results = read_json(folder / "results.json", "tabular study results")
    curves = results.get("analysis", {}).get("curves") if isinstance(results, dict) else None
    if not isinstance(curves, dict) or not curves.get("variants"):
        raise OmniqError(f"{folder / 'results.json'} has no learning curves (analysis.curves)")
    runs: dict[str, list[JobRecord]] = {}
    for path in sorted((folder / "store" / "jobs").glob("*/job.json")):
        record = JobRecord.from_dict(json.loads(path.read_text())["record"])
        if record.variant in TABULAR:
            runs.setdefault(record.variant, []).append(record)
    return curves, runs


def tabular_entry(curves: dict, source: str) -> dict:
    """What the page and figure read of the tabular study: its budget, its validation sets and, per
    method, the curve (control steps, score and success intervals, late score, crossings)."""
    keep = ("seeds", "control_steps", "score", "success", "late", "auc", "to_success_90")
    variants = {name: {k: v[k] for k in keep} for name, v in curves["variants"].items() if name in TABULAR}
    for v in variants.values():
        last = {"control_steps": v["control_steps"][-1], "score": v["score"][-1], "success": v["success"][-1]}
        v["at_budget"] = last
        v["to_success_90_text"] = crossing_text(v["to_success_90"], v["seeds"])
    return {
        "source": source,
        "budget_steps": curves.get("budget_steps"),
        "validation_sets": curves.get("validation_sets"),
        "variants": variants,
    }


def crossing_text(crossing: Mapping, seeds: int) -> str:
    """A curve's crossing (its JSON form) as the study's reports print it: "(a, b] [low, high]", or
    ">= N" where the curve never gets there by its last checkpoint N."""
    steps = Interval(**crossing["steps"])
    keys = ("censored_at", "point_censored", "high_censored", "after")
    return crossing_cell(Crossing(steps, *(crossing[k] for k in keys)), seeds)


def pool_final(
    seeds: Sequence[Mapping],
    oracle: JobRecord,
    tabular: Mapping[str, list[JobRecord]] | None = None,
    budget: int | None = None,
) -> dict:
    """One algorithm's final seeds (the script's final seed reports, all of one configuration and
    budget) pooled: the study's scores with whole-policy intervals, the generated sets, the longer
    limit and smoothness (`summarise`), the learning curve over seeds, the training's cost, and the
    SCT against each tabular method's runs (`tabular`) where they ran the same test sets; the curve's
    score and success at the tabular study's `budget` where it has a checkpoint there."""
    if not seeds:
        raise ValueError("no final seeds to pool")
    configs = {(r["config"], r["control_steps"]) for r in seeds}
    if len(configs) > 1:
        raise OmniqError(f"the final seeds mix configurations or budgets: {sorted(configs)}")
    records = [JobRecord.from_dict(r["evaluation"]["policy"]) for r in seeds]
    curve = points_curve(
        [[(p["control_steps"], p["score"], p["success"]) for p in r["curve"]] for r in seeds]
    )
    steps = seeds[0]["control_steps"]
    cpu = [r.get("training_cpu_s") for r in seeds]
    return {
        "config": seeds[0]["config"],
        "seeds": [r["seed"] for r in seeds],
        "control_steps": steps,
        "training_wall_s": spread([r["training_wall_s"] for r in seeds]),
        "env_steps_per_s": spread([r["env_steps_per_s"] for r in seeds]),
        "training_cpu_s": spread(cpu),
        "cpu_s_per_1000_steps": None if spread(cpu) is None else round(1000 * spread(cpu)["mean"] / steps, 2),
        "test_sct_mean": round(float(np.mean([np.mean(r["sct"]) for r in seeds])), 6),
        "test_sct_by_seed": spread([float(np.mean(r["sct"])) for r in seeds]),
        **summarise(records, oracle, LONG_TARGET_TIME_LIMIT),
        "curve": curve.to_dict(),
        "at_tabular_budget": _at(curve.to_dict(), budget),
        "to_success_90_text": crossing_cell(curve.to_success_90, curve.seeds),
        "versus_tabular": {
            name: comparison(records, runs, oracle).to_dict()
            for name, runs in (tabular or {}).items()
            if runs and all([s.name for s in r.sets] == [s.name for s in records[0].sets] for r in runs)
        },
    }


def _at(curve: dict, steps: int | None) -> dict | None:
    """The curve's score and success intervals at the checkpoint of `steps` (None: none there)."""
    if steps not in curve["control_steps"]:
        return None
    i = curve["control_steps"].index(steps)
    return {"control_steps": steps, "score": curve["score"][i], "success": curve["success"][i]}


def completeness(done: Mapping[str, Sequence[int]], planned: Sequence[int]) -> tuple[bool, str]:
    """Whether every algorithm of `done` (its final seeds) has all of `planned`, and a line saying what
    the pool holds (the page prints it)."""
    missing = {algo: sorted(set(planned) - set(seeds)) for algo, seeds in done.items()}
    if not any(missing.values()):
        seeds = ", ".join(map(str, planned))
        return True, f"every planned final seed of each algorithm ({len(planned)}: {seeds})"
    parts = [
        f"{algo.upper()} {len(seeds)} of {len(planned)} seeds ({', '.join(map(str, sorted(seeds))) or 'none'})"
        for algo, seeds in done.items()
    ]
    return False, (
        f"a PARTIAL run: {'; '.join(parts)}; its intervals are over the seeds done and wider than the "
        "planned run's, and the seeds missing may not be missing at random (a run stopped for time)"
    )


def tuning_table(folder: Path, names: Sequence[str]) -> dict[str, dict]:
    """Per configuration of `names` with results in `folder` (<name>/seed-<N>.json): its seeds'
    selection scores (the final models' mean SCT on the tuning sets) and their mean, and its seeds'
    late curve scores (on the curve sets: never selected on)."""
    table = {}
    for name in names:
        reports = [json.loads(p.read_text()) for p in sorted((folder / name).glob("seed-*.json"))]
        if reports:
            scores = {r["seed"]: r["selection"]["score"] for r in reports}
            table[name] = {
                "selection_scores": scores,
                "mean": round(float(np.mean(list(scores.values()))), 6),
                "late_scores": {r["seed"]: r["late_score"] for r in reports},
                "training_wall_s": round(sum(r["training_wall_s"] for r in reports), 1),
            }
    return table


def best_of(table: Mapping[str, dict]) -> str | None:
    """The configuration with the highest mean selection score, the first among equals (None: none)."""
    return max(table, key=lambda name: table[name]["mean"]) if table else None


def final_seeds(folder: Path) -> list[dict]:
    """The evaluated final seed reports in `folder` (seed-<N>.json), by seed."""
    reports = [json.loads(p.read_text()) for p in folder.glob("seed-*.json")]
    return sorted(reports, key=lambda r: r["seed"])


def done_seeds(out: Path, algorithms: Sequence[str]) -> dict[str, list[int]]:
    """Per algorithm, the final seeds evaluated in `out` (final/<algo>/seed-<N>.json)."""
    return {algo: [r["seed"] for r in final_seeds(out / "final" / algo)] for algo in algorithms}


def pool_problem(
    out: Path, done: Mapping[str, Sequence[int]], planned: Sequence[int], partial: bool
) -> str | None:
    """Why `out` cannot be pooled (None: it can): every algorithm of `done` needs all `planned` final
    seeds, or with `partial` at least one."""
    complete, note = completeness(done, planned)
    if complete or (partial and all(done.values())):
        return None
    if partial:
        return f"{out}: no final seed of {', '.join(a for a, s in done.items() if not s)} to pool: run final first"
    held = note.removeprefix("a PARTIAL run: ").split("; its")[0]
    return f"{out} holds {held}: finish final, or pool --partial"


def pool_algorithms(
    out: Path,
    search: Mapping[str, Mapping],
    oracle: JobRecord,
    tabular: Mapping[str, list[JobRecord]],
    budget: int | None = None,
) -> dict[str, dict]:
    """Per algorithm of `search` with results in `out`: its tuning table, its best configuration and,
    where it has final seeds, `pool_final` of them (against `tabular`, at its `budget`)."""
    pooled = {}
    for algo, names in search.items():
        finals, table = final_seeds(out / "final" / algo), tuning_table(out / "tune" / algo, list(names))
        if finals or table:
            pooled[algo] = {"tuning": table, "best": best_of(table)}
            if finals:
                pooled[algo]["final"] = pool_final(finals, oracle, tabular, budget)
    holm_family(pooled)
    return pooled


def holm_family(pooled: Mapping[str, dict]) -> None:
    """Add to every comparison of the pooled algorithms with a tabular method its Holm-adjusted
    permutation p-value (`sct_p_holm`): the comparisons of one pool are one family."""
    entries = [
        versus
        for entry in pooled.values()
        for versus in entry.get("final", {}).get("versus_tabular", {}).values()
        if versus.get("sct_p_value") is not None
    ]
    for versus, adjusted in zip(entries, holm([v["sct_p_value"] for v in entries])):
        versus["sct_p_holm"] = round(adjusted, 4)


def check_out(out: Path, settings: Mapping, marker_name: str) -> str | None:
    """Why `out` cannot take a run of `settings` (None: it can): a non-empty folder whose marker file
    (`marker_name`) is not that script's, or of another format."""
    if not out.exists() or not any(out.iterdir()):
        return None
    marker = out / marker_name
    try:
        theirs = json.loads(marker.read_text()) if marker.is_file() else None
    except (OSError, ValueError):
        theirs = None
    script = settings["script"]
    if not isinstance(theirs, dict) or theirs.get("script") != script:
        return f"{out} is not empty and not an {script} folder ({marker_name}): choose another --out"
    if theirs.get("format") != settings["format"]:
        return f"{out} holds an {script} run of another format (see {marker}): choose another --out"
    return None


def load_oracle(path: Path, test_sets: Sequence[TestSet] | None = None) -> JobRecord:
    """The oracle through the test sets (default the shipped ones; no logs), run once, kept at `path`."""
    if path.is_file():
        return JobRecord.from_dict(json.loads(path.read_text()))
    oracle = oracle_runs(test_sets=test_sets, log_dir=None)
    write_text(path, strict_json(oracle.to_dict()))
    return oracle


def pooled_by() -> dict:
    """Where and when the pool was made: the commit, the date (UTC), the machine, the versions."""
    return {
        "commit": git_revision(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
        "versions": versions(),
    }
