"""trials.json, tune.json and sensitivity.png, from what `omniq.study.tuning.run_tuning` found.

Everything is read from the results (their "spec" is the tuning's identity), so the report needs
nothing of the design or the engine. The figure: per hyperparameter of the space (columns) the
score (top row: mean SCT over seeds x validation sets) and the success (bottom row) of every
trial, per method (colours): a seed's value as a faint dot, the trial's mean as a marker with its
standard error over seeds, each method's best trial (by its re-score on fresh seeds) as a star, the
trial at the defaults ringed; on a grid, a line through the best trial at each value of the
hyperparameter (the others at their best for it).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from omniq.files import strict_json, write_text
from omniq.study.analysis.tuning import TuningResult
from omniq.study.report.formatting import save_figure

FIGURE = "sensitivity.png"


def write_tuning(results: TuningResult, out: Path) -> list[Path]:
    """Write trials.json, tune.json and the figure into `out`, each replaced in one step."""
    out = Path(out)
    figure = sensitivity_figure(results, out / FIGURE)
    return [
        write_text(out / "trials.json", strict_json(results.trials_json())),
        write_text(out / "tune.json", strict_json({**results.tune_json(), "figure": figure.name})),
        figure,
    ]


def _log_axis(spec: dict, name: str) -> bool:
    space = spec["space"][name]
    if isinstance(space, dict):
        return bool(space.get("log"))
    positive = [v for v in space if v > 0]
    return len(positive) == len(space) and len(space) > 1 and max(positive) / min(positive) >= 10


def _shifted(x: float, offset: float, log: bool, span: float) -> float:
    """`x` moved by `offset` (a fraction of the axis) so that methods at one grid value stand apart."""
    return x * 10 ** (offset * span) if log else x + offset * span


def _profile(trials: list, name: str, measure: str) -> list[tuple[float, float]]:
    """The best `measure` of `trials` at each value of `name`, in order (a grid's profile line)."""
    profile: dict[float, float] = {}
    for trial in trials:
        x = trial.values[name]
        profile[x] = max(profile.get(x, -math.inf), getattr(trial, measure))
    return sorted(profile.items())


def _plain_log_axis(ax: Axes, decades: float) -> None:
    """A log x axis over `decades` labelled 0.01, 0.02, 0.05, 0.1 ... (at most 2 decades; every decade
    beyond) and unlabelled minor ticks (matplotlib labels a narrow decade's minor ticks 3x10^-2,
    4x10^-2, ..., which overlap)."""
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0) if decades <= 2 else (1.0,)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def sensitivity_figure(results: TuningResult, path: Path) -> Path:
    """Score and success against each hyperparameter, per method (see the module docstring)."""
    spec = results.spec
    names = list(spec["space"])
    methods = spec["methods"]
    grid = spec["sampler"] == "grid"
    fig = Figure(figsize=(max(6.0, 4.2 * len(names)), 6.6), layout="constrained")
    axes = fig.subplots(2, len(names), squeeze=False, sharey="row")
    best = {m: e.best.trial.key for m, e in results.methods.items() if e.best is not None}
    for col, name in enumerate(names):
        log = _log_axis(spec, name)
        xs = [t.values[name] for t in results.trials] or [0.0, 1.0]
        low, high = min(xs), max(xs)
        span = (math.log10(high / low) if log and low > 0 else high - low) or (1.0 if not log else 0.1)
        for row, measure in enumerate(("score", "success")):
            ax = axes[row][col]
            for k, method in enumerate(methods):
                color = f"C{k}"
                offset = (k - (len(methods) - 1) / 2) * 0.02 if grid else 0.0
                trials = [t for t in results.trials if t.method == method and getattr(t, measure) is not None]
                if trials:
                    xs = [_shifted(t.values[name], offset, log, span) for t in trials]
                    seeds = [[getattr(s, measure) for s in t.seeds] for t in trials]
                    dots = [(x, v) for x, values in zip(xs, seeds) for v in values]
                    ax.scatter(*zip(*dots), s=6, color=color, alpha=0.25, linewidths=0)
                    errors = [np.std(v, ddof=1) / math.sqrt(len(v)) if len(v) > 1 else 0.0 for v in seeds]
                    means = [getattr(t, measure) for t in trials]
                    ax.errorbar(
                        xs, means, yerr=errors, fmt="o", markersize=5, color=color, capsize=2, label=method
                    )
                    for x, mean, trial in zip(xs, means, trials):
                        if trial.key == best.get(method):
                            ax.plot(x, mean, "*", markersize=14, color=color, markeredgecolor="black")
                        if trial.is_default:
                            ax.plot(x, mean, "o", markersize=11, fillstyle="none", color="black")
                if grid and trials:
                    line = _profile(trials, name, measure)
                    xs = [_shifted(x, offset, log, span) for x, _ in line]
                    ax.plot(xs, [v for _, v in line], color=color, linewidth=1, alpha=0.7)
            if log:
                _plain_log_axis(ax, math.log10(high / low) if low > 0 else 1.0)
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel(name)
            if col == 0:
                ax.set_ylabel(
                    "score (mean SCT, validation)" if measure == "score" else "success (targets reached)"
                )
    axes[0][0].legend(fontsize=8, loc="best")
    sets = len(spec["validation_sets"])
    fig.suptitle(
        f"tuning {spec['name']}: {spec['sampler']}, {spec['seeds']} seeds x {sets} validation set(s) per trial\n"
        "dots: seeds; markers: trial means +- s.e.; stars: each method's best (re-scored); rings: the defaults",
        fontsize=10,
    )
    return save_figure(fig, path)
