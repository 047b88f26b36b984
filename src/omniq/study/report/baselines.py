"""The deep baselines' pooled results as a figure and a RUN.md (`experiments/sb3_baselines.py pool`):
their learning curves beside the tabular methods' on one log axis of control steps, and the table of
their final policies. Both read the pooled results.json's content (`omniq.study.baselines`)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from omniq.study.analysis.statistics import Interval
from omniq.study.report.curves import log_steps_axis
from omniq.study.report.formatting import format_interval, save_figure

FIGURE = "learning_curves.png"
TABULAR_STYLE = {"conventional": "C0", "fuzzy": "C1", "fql": "C2"}  # the study's own colours
DEEP_STYLE = {"dqn": "C3", "ppo": "C4", "sac": "C5"}
NAMES = {"fql": "FQL"}


def _band(ax, curve: dict, colour: str, label: str, style: str = "-", band: bool = True) -> None:
    x = curve["control_steps"][: len(curve["score"])]
    points = curve["score"]
    ax.plot(x, [p["point"] for p in points], color=colour, ls=style, marker=".", label=label)
    if band:
        ax.fill_between(x, [p["low"] for p in points], [p["high"] for p in points], color=colour, alpha=0.12)


def _seeds(n: int) -> str:
    return f"{n} seed" if n == 1 else f"{n} seeds"


def curves_figure(results: dict, path: Path) -> Path:
    """Validation SCT against control steps (log x): each deep baseline's IQM over its final seeds with
    the 95 % whole-policy band (solid), and the tabular study's methods on the same axes: at their
    defaults (dashed, with bands) and, where the results hold them, at their tuned settings (dotted)."""
    fig = Figure(figsize=(8.5, 5.0), layout="constrained")
    ax = fig.add_subplot()
    tabular = results.get("tabular") or {}
    budget = tabular.get("budget_steps")
    for name, curve in (tabular.get("variants") or {}).items():
        label = f"{NAMES.get(name, name)} (tabular, {_seeds(curve['seeds'])}, {budget:,}-step budget)"
        _band(ax, curve, TABULAR_STYLE.get(name, "C7"), label, style="--")
    tuned = results.get("tabular_tuned") or {}
    for name, curve in (tuned.get("variants") or {}).items():
        label = f"{NAMES.get(name, name)} (tabular, tuned, {_seeds(curve['seeds'])})"
        _band(ax, curve, TABULAR_STYLE.get(name, "C7"), label, style=":", band=False)
    for algo, entry in results["algorithms"].items():
        final = entry.get("final")
        if final is not None:
            label = f"{algo.upper()} ({_seeds(len(final['seeds']))}, {final['config']})"
            _band(ax, final["curve"], DEEP_STYLE.get(algo, "C6"), label)
    if budget:
        ax.axvline(budget, color="0.4", lw=0.8, ls=":", label=f"the tabular budget ({budget:,} steps)")
    log_steps_axis(ax)
    ax.set_xlabel("experience (control steps of training, log scale)")
    sets = results.get("curve_sets") or ["?"]
    ax.set_ylabel(f"validation SCT (mean over validation sets {sets[0]}-{sets[-1]}, 0-1)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(True, lw=0.5, alpha=0.5)
    ax.legend(loc="upper left", fontsize=8, frameon=True, framealpha=0.9)
    title = "Deep baselines and tabular Q-learning: IQM over seeds, 95 % whole-policy bootstrap band"
    if not results.get("complete", True):
        title += " (PARTIAL run)"
    ax.set_title(title, fontsize=10)
    return save_figure(fig, path)


def run_md(results: dict, script: str) -> str:
    """How the results were made (`script`'s stages for each algorithm pooled), what the pool holds,
    and its headline numbers."""
    stages = [f"{script} {s} --algo {a} --out OUT" for a in results["algorithms"] for s in ("tune", "final")]
    commands = ["export OMP_NUM_THREADS=1", *stages, f"{script} pool --out OUT"]
    lines = ["# Deep baselines on omniq/TargetReaching-v1", "", f"Made by `{script.split()[-1]}`:", ""]
    lines += [f"    {c}" for c in commands] + ["", f"The pool holds {results['note']}.", ""]
    made = results.get("pooled") or {}
    lines += [
        f"- **Pooled:** {made.get('date', '?')} on commit {made.get('commit', '?')}, {made.get('machine', '?')}"
    ]
    for algo, entry in results["algorithms"].items():
        search = sum(t["training_wall_s"] for t in entry["tuning"].values())
        finals = entry.get("final", {}).get("training_wall_s") or {"mean": 0.0}
        count = len(entry.get("final", {}).get("seeds", []))
        lines.append(
            f"- **{algo.upper()} training wall time:** the search {search:,.0f} s, the finals "
            f"{finals['mean'] * count:,.0f} s (checkpoints and evaluations excluded)"
        )
    lines.append("")
    lines += [
        "| algorithm | configuration | seeds | control steps | test SCT | success per target | "
        "generated-set SCT | training wall s (mean) | env steps/s (mean) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for algo, entry in results["algorithms"].items():
        f = entry.get("final")
        if f is None:
            lines.append(f"| {algo} | tuning only (best: {entry['best']}) | | | | | | | |")
            continue
        sct, success = f["scores"].get("sct"), f["scores"].get("success")
        gen = f"{f['generated']['sct']['point']:.3f}" if f.get("generated") else "-"
        lines.append(
            f"| {algo} | {f['config']} | {len(f['seeds'])} | {f['control_steps']:,} | "
            f"{_ci(sct)} | {_ci(success, 2)} | {gen} | {f['training_wall_s']['mean']:.0f} | "
            f"{f['env_steps_per_s']['mean']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def _ci(interval: dict | None, digits: int = 3) -> str:
    return format_interval(None if interval is None else Interval(**interval), digits)
