"""The study's figures: trajectories (Figs. 3-4), learning curves, elapsed-time distributions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from omniq.logs import read_episode
from omniq.logs.plots import plot_trajectories
from omniq.study.analysis.results import Analysis
from omniq.study.base.records import StudyRecord
from omniq.study.report.curves import curve_figures, states_figures
from omniq.study.report.formatting import save_figure

TRAJECTORY_VARIANTS = ("conventional", "fuzzy", "fql", "oracle")


def trajectory_figures(study: StudyRecord, out: Path) -> list[Path]:
    """Per test set, the paths of each method's first policy (its lowest seed) and the oracle,
    overlaid (none for a study run without episode logs)."""
    chosen: dict = {}
    for run in sorted(study.runs, key=lambda r: r.seed):
        if run.variant in TRAJECTORY_VARIANTS:
            chosen.setdefault(run.variant, run)
    seed = min((r.seed for r in chosen.values()), default=0)
    chosen["oracle"] = study.oracle
    names = [n for n in TRAJECTORY_VARIANTS if n in chosen and all(s.log for s in chosen[n].sets)]
    paths = []
    for k, test in enumerate(study.set_names if names else ()):
        logs = [read_episode(chosen[n].sets[k].log) for n in names]
        labels = [f"{n} ({chosen[n].sets[k].elapsed_s:.1f} s)" for n in names]
        path = out / f"trajectories_{test}.png"
        plot_trajectories(
            logs,
            path,
            labels=labels,
            title=f"{test}: paths of seed {seed} per method (arrows: heading every 0.5 s)",
        )
        paths.append(path)
    return paths


def learning_curves_figure(study: StudyRecord, out: Path, window: int = 10) -> Path:
    """Steps per training episode (moving average), median and quartiles over seeds, per variant."""
    fig = Figure(figsize=(9, 5), layout="constrained")
    ax = fig.add_subplot()
    for i, (name, runs) in enumerate(study.by_variant().items()):
        curves = [np.array(r.training.learning_curve["steps"], float) for r in runs if r.training]
        length = min(len(c) for c in curves)
        if length < window:  # too short to smooth: nothing meaningful to draw
            continue
        kernel = np.ones(window) / window
        smoothed = np.array([np.convolve(c[:length], kernel, mode="valid") for c in curves])
        x = np.arange(smoothed.shape[1]) + window
        ax.plot(x, np.median(smoothed, axis=0), color=f"C{i}", label=f"{name} ({len(curves)} seeds)")
        ax.fill_between(x, *np.percentile(smoothed, [25, 75], axis=0), color=f"C{i}", alpha=0.15)
    ax.set_xlabel("training episode")
    ax.set_ylabel(f"control steps per episode ({window}-episode moving average)")
    ax.set_title("Learning curves: median and interquartile range over seeds (up to the shortest run)")
    ax.grid(True, lw=0.5, alpha=0.5)
    ax.legend(fontsize=8)
    return save_figure(fig, out / "learning_curves.png")


def elapsed_distribution(study: StudyRecord, analysis: Analysis, out: Path) -> Path:
    """Elapsed time of every (seed, test set) per variant: box plot with the points and the IQM."""
    variants = analysis.variants
    names = list(variants)
    fig = Figure(figsize=(max(7, 1.2 * len(names)), 5), layout="constrained")
    ax = fig.add_subplot()
    data = [np.ravel(variants[n].elapsed_s) for n in names]
    ax.boxplot(data, showfliers=False)
    rng = np.random.default_rng(0)
    for i, values in enumerate(data, start=1):
        ax.scatter(i + rng.uniform(-0.15, 0.15, len(values)), values, s=10, alpha=0.6, color="C0")
        iqm = variants[names[i - 1]].iqm_s
        ax.errorbar(
            i + 0.3,
            iqm.point,
            yerr=[[iqm.point - iqm.low], [iqm.high - iqm.point]],
            fmt="D",
            color="C3",
            ms=5,
            capsize=3,
            label="IQM, 95 % CI" if i == 1 else None,
        )
    ax.set_xticks(range(1, len(names) + 1), names, rotation=20)
    ax.set_ylabel("elapsed time per test set (s)")
    ax.set_title("Elapsed time per run (seed x test set); lower is better")
    ax.grid(True, axis="y", lw=0.5, alpha=0.5)
    ax.legend(fontsize=8)
    return save_figure(fig, out / "elapsed_distribution.png")


def all_figures(study: StudyRecord, analysis: Analysis, out: Path) -> list[Path]:
    """Every figure of the report."""
    return [
        *trajectory_figures(study, out),
        learning_curves_figure(study, out),
        elapsed_distribution(study, analysis, out),
        *curve_figures(analysis, out),
        *states_figures(analysis, out),
    ]
