"""How the reports write numbers: an interval, which side of a reference it lies on, a saved figure."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from omniq.files import atomic_path

FIGURE_DPI = 110


def ci(interval: dict[str, float] | None, digits: int = 2, *, signed: bool = False) -> str:
    """ "point [low, high]" with `digits` decimals (a sign with `signed`); "-" for no interval."""
    if not interval:
        return "-"
    f = f"{{:{'+' if signed else ''}.{digits}f}}"
    return f"{f.format(interval['point'])} [{f.format(interval['low'])}, {f.format(interval['high'])}]"


def side(interval: dict[str, float], reference: float) -> str:
    """ "below" or "above" where the interval excludes `reference`, else "undecided"."""
    if interval["high"] < reference:
        return "below"
    if interval["low"] > reference:
        return "above"
    return "undecided"


def save_figure(fig: Figure, path: Path) -> Path:
    """Render `fig` to the PNG `path` (replaced in one step)."""
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI)
    return path
