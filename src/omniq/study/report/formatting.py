"""How the reports write numbers: an interval (with its seeds), a saved figure."""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from omniq.files import atomic_path
from omniq.study.analysis.results import MIN_SEEDS, Calibrated
from omniq.study.analysis.statistics import Interval

FIGURE_DPI = 110


def format_interval(interval: Interval | None, digits: int = 2, *, signed: bool = False) -> str:
    """ "point [low, high]" with `digits` decimals (a sign with `signed`); "-" for no interval."""
    if interval is None:
        return "-"
    if not math.isfinite(interval.point):
        return "undefined"  # e.g. a ratio to a baseline that scored 0
    f = f"{{:{'+' if signed else ''}.{digits}f}}"
    return f"{f.format(interval.point)} [{f.format(interval.low)}, {f.format(interval.high)}]"


def format_seeded_interval(
    interval: Interval | None, seeds: int, digits: int = 3, *, signed: bool = False
) -> str:
    """`format_interval`, or with fewer than `MIN_SEEDS` seeds the point and "n < 5" instead of the interval;
    `seeds` 0 marks a deterministic reference (the oracle), printed as its point alone."""
    if interval is None or seeds >= MIN_SEEDS or not math.isfinite(interval.point):
        return format_interval(interval, digits, signed=signed)
    f = f"{{:{'+' if signed else ''}.{digits}f}}"
    point = f.format(interval.point)
    return point if seeds == 0 else f"{point} (n < {MIN_SEEDS})"


def format_calibrated(calibrated: Calibrated | None) -> str:
    """ "size, coverage" measured at n ("0.062, 0.935"), "-" where there is none or nothing measured."""
    if calibrated is None or calibrated.size_at_n is None:
        return "-"
    coverage = "-" if calibrated.coverage_at_n is None else f"{calibrated.coverage_at_n:.3f}"
    return f"{calibrated.size_at_n:.3f}, {coverage}"


def save_figure(fig: Figure, path: Path) -> Path:
    """Render `fig` to the PNG `path` (replaced in one step)."""
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI)
    return path
