"""The study's figures: the headline (SCT per method with its interval), trajectories (Figs. 3-4),
learning curves per episode, elapsed-time distributions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from omniq.logs import read_episode
from omniq.logs.plots import plot_trajectories
from omniq.study.analysis.results import Analysis
from omniq.study.base.records import SetRecord, StudyRecord
from omniq.study.report.curves import curve_figures, states_figures
from omniq.study.report.formatting import save_figure

TRAJECTORY_VARIANTS = ("conventional", "fuzzy", "fql", "oracle")
HEADLINE = "headline_sct.png"
PANEL_COLUMNS = 4  # the per-episode learning curves: at most this many variants a row


def headline_figure(analysis: Analysis, out: Path) -> Path | None:
    """Mean SCT per method with its 95 % whole-policy interval, against conventional's (its value and
    interval shaded) and the oracle's (None where the study has no per-leg scores)."""
    scored = {n: v.scores.sct for n, v in analysis.variants.items() if v.scores.sct is not None}
    if not scored:
        return None
    oracle = scored.pop("oracle", None)
    names = list(scored)[::-1]  # the first method on top
    fig = Figure(figsize=(5.0, 1.5 + 0.36 * len(names)), layout="constrained")
    ax = fig.add_subplot()
    base = scored.get("conventional")
    if base is not None:
        ax.axvspan(base.low, base.high, color="C0", alpha=0.12, label="conventional 95 % CI")
        ax.axvline(base.point, color="C0", ls="--", lw=1, label="conventional")
    if oracle is not None:
        ax.axvline(oracle.point, color="C3", lw=1.5, label="oracle")
    for y, name in enumerate(names):
        i = scored[name]
        seeds = analysis.variants[name].seeds
        ax.errorbar(
            i.point,
            y,
            xerr=[[i.point - i.low], [i.high - i.point]],
            fmt="o",
            color="black",
            ms=5,
            capsize=3,
            lw=1.2,
        )
        ax.annotate(
            f"{i.point:.3f}" + ("" if seeds >= 5 else f" (n={seeds})"),
            (i.high, y),
            textcoords="offset points",
            xytext=(5, 3),
            fontsize=8,
        )
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(-0.7, len(names) - 0.3)
    ax.set_xlim(-0.03, 1.05)
    ax.set_xlabel("SCT (0-1, no unit; higher is better)")
    ax.set_title("SCT per method: mean, 95 % interval", fontsize=10)
    ax.grid(True, axis="x", lw=0.5, alpha=0.5)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    return save_figure(fig, out / HEADLINE)


def _logged(record: SetRecord) -> bool:
    """Whether the run's MCAP log is here (not: run with --no-log, or the study moved without its logs)."""
    return bool(record.log) and Path(record.log).is_file()


def trajectory_figures(study: StudyRecord, out: Path) -> list[Path]:
    """Per test set, the paths of each method's first policy (its lowest seed) and the oracle,
    overlaid (none for a study run without episode logs)."""
    chosen: dict = {}
    for run in sorted(study.runs, key=lambda r: r.seed):
        if run.variant in TRAJECTORY_VARIANTS:
            chosen.setdefault(run.variant, run)
    seed = min((r.seed for r in chosen.values()), default=0)
    chosen["oracle"] = study.oracle
    names = [n for n in TRAJECTORY_VARIANTS if n in chosen and all(_logged(s) for s in chosen[n].sets)]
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
            arena_half_size=arena_half_size(study),
        )
        paths.append(path)
    return paths


def arena_half_size(study: StudyRecord) -> float | None:
    """The half size (m) of the study's arena, from its task configuration."""
    return study.config.get("task", {}).get("arena_half_size")


def learning_curves_figure(study: StudyRecord, out: Path, window: int = 10) -> Path | None:
    """Steps per training episode (moving average), median and quartiles over seeds: a panel per
    variant on shared axes, conventional's median in grey in every other panel for reference (None
    where no variant trained for `window` episodes)."""
    curves = {}
    for name, runs in study.by_variant().items():
        steps = [np.array(r.training.learning_curve.steps, float) for r in runs if r.training]
        length = min(len(c) for c in steps)
        if length >= window:  # shorter is too short to smooth: nothing meaningful to draw
            kernel = np.ones(window) / window
            curves[name] = np.array([np.convolve(c[:length], kernel, mode="valid") for c in steps])
    if not curves:
        return None
    columns = min(PANEL_COLUMNS, max(1, len(curves)))
    rows = max(1, -(-len(curves) // columns))
    fig = Figure(figsize=(2.9 * columns + 0.8, 2.3 * rows + 0.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, columns, sharex=True, sharey=True, squeeze=False)).ravel()
    reference = curves.get("conventional")
    for i, (ax, (name, smoothed)) in enumerate(zip(axes, curves.items())):
        x = np.arange(smoothed.shape[1]) + window
        if reference is not None and name != "conventional":
            ax.plot(np.arange(reference.shape[1]) + window, np.median(reference, axis=0), color="0.6", lw=1)
        ax.plot(x, np.median(smoothed, axis=0), color=f"C{i}")
        ax.fill_between(x, *np.percentile(smoothed, [25, 75], axis=0), color=f"C{i}", alpha=0.2)
        ax.set_title(f"{name} ({len(smoothed)} seeds)", fontsize=9)
        ax.grid(True, lw=0.5, alpha=0.5)
    for ax in axes[len(curves) :]:
        ax.set_visible(False)
    fig.supxlabel("training episode", fontsize=10)
    fig.supylabel(f"control steps per episode\n({window}-episode moving average)", fontsize=10)
    fig.suptitle(
        "Learning curves: median (line) and interquartile range (band) over seeds, up to the shortest run;"
        + ("\ngrey: conventional's median" if reference is not None and len(curves) > 1 else ""),
        fontsize=10,
    )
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
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return save_figure(fig, out / "elapsed_distribution.png")


def all_figures(study: StudyRecord, analysis: Analysis, out: Path) -> list[Path]:
    """Every figure of the report."""
    headline, episodes = headline_figure(analysis, out), learning_curves_figure(study, out)
    return [
        *([headline] if headline else []),
        *trajectory_figures(study, out),
        *([episodes] if episodes else []),
        elapsed_distribution(study, analysis, out),
        *curve_figures(analysis, out),
        *states_figures(analysis, out),
    ]
