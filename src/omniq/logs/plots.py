"""Trajectory plots of episode logs: paths in the plane with targets and headings (paper Figs. 3, 4)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from omniq.errors import OmniqError
from omniq.files import atomic_path
from omniq.logs.reader import EpisodeLog

# --------------------------------------------------------------------------- plots

_HEADING_EVERY_S = 0.5


def _path_of(log: EpisodeLog) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, poses x/y/yaw, targets) from the physics frames, else from the steps."""
    if len(log.frame_times):
        return log.frame_times, log.base_poses, log.targets
    if log.steps:
        return log.step_field("time"), log.step_field("base_pose"), log.step_field("target")
    return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 2))


def _targets_in_order(targets: np.ndarray) -> np.ndarray:
    """The distinct target positions in order of appearance (consecutive repeats dropped)."""
    finite = targets[np.all(np.isfinite(targets), axis=1)]
    if not len(finite):
        return np.zeros((0, 2))
    keep = np.r_[True, np.any(np.abs(np.diff(finite, axis=0)) > 1e-9, axis=1)]
    return finite[keep]


def _describe_run(metadata: dict) -> str:
    """'fuzzy seed 0 Test1' from a log's metadata; '' when it names no method."""
    method = metadata.get("variant") or metadata.get("method")
    if not method:
        return ""
    seed = f" seed {metadata['seed']}" if "seed" in metadata else ""
    where = f" {metadata['test_set']}" if "test_set" in metadata else ""
    return f"{method}{seed}{where}"


def _names(logs: Sequence[EpisodeLog], labels: Sequence[str] | None) -> list[str]:
    """The legend name of each log: its label, else what its metadata says, else its file."""
    if labels is not None:
        if len(labels) != len(logs):
            raise OmniqError(f"{len(labels)} labels for {len(logs)} logs")
        return list(labels)
    return [
        str(
            log.metadata.get("label")
            or _describe_run(log.metadata)
            or (log.path.stem if log.path else f"episode {i + 1}")
        )
        for i, log in enumerate(logs)
    ]


def _draw_targets(ax, seq: np.ndarray, colour: str, label: str | None) -> None:
    """Numbered circles at the targets, in the order they appeared."""
    ax.scatter(
        seq[:, 0],
        seq[:, 1],
        s=160,
        marker="o",
        facecolors="white",
        edgecolors=colour,
        linewidths=1.5,
        zorder=4,
        label=label,
    )
    for k, (x, y) in enumerate(seq, start=1):
        ax.annotate(str(k), (x, y), ha="center", va="center", fontsize=8, color=colour, zorder=5)


def _draw_path(ax, times: np.ndarray, poses: np.ndarray, colour: str, name: str) -> None:
    """The path, a heading arrow every `_HEADING_EVERY_S` and a square at the start."""
    ax.plot(poses[:, 0], poses[:, 1], color=colour, lw=1.6, label=name, zorder=2)
    marks = np.searchsorted(times, np.arange(times[0], times[-1] + 1e-9, _HEADING_EVERY_S))
    marks = np.unique(np.clip(marks, 0, len(times) - 1))
    x, y, yaw = poses[marks].T
    ax.quiver(
        x,
        y,
        np.cos(yaw),
        np.sin(yaw),
        color=colour,
        angles="xy",
        scale_units="inches",
        scale=4.0,
        width=0.004,
        headwidth=4,
        zorder=3,
    )
    ax.plot(poses[0, 0], poses[0, 1], marker="s", ms=8, color=colour, mec="black", zorder=5)


_VIEW_MARGIN_M = 0.5  # the view keeps this much floor around the arena


def _leaves(poses: np.ndarray, half_size: float) -> int | None:
    """The index of the first pose outside the square arena [-h, h]^2, None if it stays in."""
    outside = np.flatnonzero(np.any(np.abs(poses[:, :2]) > half_size, axis=1))
    return int(outside[0]) if len(outside) else None


def _draw_arena(ax, half_size: float, paths: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
    """The arena's edge, the view fixed on it, and a cross where a path first leaves it."""
    h = half_size
    ax.plot(
        [-h, h, h, -h, -h], [-h, -h, h, h, -h], color="0.35", lw=1.0, ls="--", label="arena edge", zorder=1
    )
    runaway = False
    for i, (times, poses, _) in enumerate(paths):
        k = _leaves(poses, h) if len(times) else None
        if k is not None:
            x, y = np.clip(poses[k, :2], -h, h)
            ax.plot(x, y, marker="X", ms=11, color=f"C{i % 10}", mec="black", zorder=6)
            ax.annotate(
                f"left at {times[k] - times[0]:.1f} s",
                (x, y),
                textcoords="offset points",
                xytext=(6, 6),
                fontsize=8,
                color=f"C{i % 10}",
                zorder=6,
            )
            runaway = True
    if runaway:
        ax.plot([], [], marker="X", ls="none", color="grey", mec="black", label="left the arena")
    ax.set_xlim(-h - _VIEW_MARGIN_M, h + _VIEW_MARGIN_M)
    ax.set_ylim(-h - _VIEW_MARGIN_M, h + _VIEW_MARGIN_M)
    ax.set_aspect("equal", adjustable="box")


def plot_trajectories(
    logs: Sequence[EpisodeLog],
    out: str | Path,
    *,
    labels: Sequence[str] | None = None,
    title: str | None = None,
    arena_half_size: float | None = None,
) -> None:
    """Plot the robot's x-y path(s) with heading arrows, start and numbered targets.

    Several logs are overlaid in different colours. Targets are drawn once if every log
    saw the same sequence, else per log in its colour. With ``arena_half_size`` (m) the view
    stays on the arena, its edge drawn, and a cross marks where a path first leaves it. The
    legend sits below the axes, off the data. The format follows ``out``'s suffix.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not logs:
        raise OmniqError("no logs to plot")
    names = _names(logs, labels)
    fig = Figure(figsize=(7, 8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = [f"C{i % 10}" for i in range(len(logs))]
    paths = [_path_of(log) for log in logs]
    sequences = [_targets_in_order(targets) for _, _, targets in paths]
    shared = all(s.shape == sequences[0].shape and np.allclose(s, sequences[0]) for s in sequences)
    for (times, poses, _), seq, name, colour in zip(paths, sequences, names, colours):
        if not len(times):
            continue
        _draw_path(ax, times, poses, colour, name)
        if not shared and len(seq):
            _draw_targets(ax, seq, colour, f"targets ({name})")
    if shared and len(sequences[0]):
        _draw_targets(ax, sequences[0], "black", "targets (in order)")
    ax.plot([], [], marker="s", ls="none", color="grey", mec="black", label="start")
    if arena_half_size is None:
        ax.set_aspect("equal", adjustable="datalim")
    else:
        _draw_arena(ax, arena_half_size, paths)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.5, alpha=0.5)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncols=3, fontsize=8, frameon=False)
    ax.set_title(title or "robot path (arrows: heading every 0.5 s)", fontsize=10)

    out = Path(out)
    fmt = out.suffix.lstrip(".").lower() or "png"
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format=fmt, dpi=120)
    except ValueError as e:  # unknown format
        raise OmniqError(f"cannot write {out}: {e}") from None
