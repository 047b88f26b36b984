"""How the reports write numbers: an interval, which side of a reference it lies on, a saved figure."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from omniq.files import atomic_path
from omniq.study.analysis.results import MIN_SEEDS
from omniq.study.analysis.statistics import Interval

FIGURE_DPI = 110


def as_interval(interval: Interval | Mapping[str, float]) -> Interval:
    """An interval, also from its JSON form (as sweep.json keeps it)."""
    return (
        interval
        if isinstance(interval, Interval)
        else Interval(**{k: interval[k] for k in ("point", "low", "high")})
    )


def format_interval(
    interval: Interval | Mapping[str, float] | None, digits: int = 2, *, signed: bool = False
) -> str:
    """ "point [low, high]" with `digits` decimals (a sign with `signed`); "-" for no interval."""
    if not interval:
        return "-"
    i = as_interval(interval)
    if not math.isfinite(i.point):
        return "undefined"  # e.g. a ratio to a baseline that scored 0
    f = f"{{:{'+' if signed else ''}.{digits}f}}"
    return f"{f.format(i.point)} [{f.format(i.low)}, {f.format(i.high)}]"


def format_seeded_interval(
    interval: Interval | Mapping[str, float] | None, seeds: int, digits: int = 3, *, signed: bool = False
) -> str:
    """`format_interval`, or with fewer than `MIN_SEEDS` seeds the point and "n < 5" instead of the interval;
    `seeds` 0 marks a deterministic reference (the oracle), printed as its point alone."""
    if not interval or seeds >= MIN_SEEDS or not math.isfinite(as_interval(interval).point):
        return format_interval(interval, digits, signed=signed)
    f = f"{{:{'+' if signed else ''}.{digits}f}}"
    point = f.format(as_interval(interval).point)
    return point if seeds == 0 else f"{point} (n < {MIN_SEEDS})"


def interval_side(interval: Interval | Mapping[str, float], reference: float) -> str:
    """ "below" or "above" where the interval excludes `reference`, else "undecided"."""
    i = as_interval(interval)
    if i.high < reference:
        return "below"
    if i.low > reference:
        return "above"
    return "undecided"


def save_figure(fig: Figure, path: Path) -> Path:
    """Render `fig` to the PNG `path` (replaced in one step)."""
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI)
    return path
