"""The report's side-by-side video: conventional and fuzzy Q-learning on one test set, replayed from the
study's own MCAP logs (`omniq.logs.overlay.render_video`, as `omniq replay --video` draws two logs)."""

from __future__ import annotations

from pathlib import Path

import mujoco

from omniq.errors import OmniqError
from omniq.logs import read_episode
from omniq.logs.overlay import render_video
from omniq.sim.rendering import first_line
from omniq.study.base.records import JobRecord, StudyRecord

PAIR = ("conventional", "fuzzy")
FPS = 12.0  # the video's frames per second ...
SPEED = 6.0  # ... of sim time played this many times faster: a 60 s run is 120 frames
PANEL = (320, 240)  # each panel's width and height (px)
NO_LOGS = "no side-by-side video: the study's MCAP logs of conventional and fuzzy are not here"
SECONDS_PER_FRAME = (
    0.04  # CPU s a frame of two panels, Mesa software EGL (281 frames: 10-12 s; BENCHMARKS.md)
)


def video_runs(study: StudyRecord) -> tuple[JobRecord, ...]:
    """Each of conventional's and fuzzy's first policy (lowest seed), or () where either is missing."""
    first = {}
    for run in sorted(study.runs, key=lambda r: r.seed):
        if run.variant in PAIR:
            first.setdefault(run.variant, run)
    return tuple(first[name] for name in PAIR) if len(first) == len(PAIR) else ()


def video_name(study: StudyRecord) -> str:
    """The video's file name: of the study's first test set."""
    return f"side_by_side_{study.set_names[0]}.mp4"


def missing_logs(study: StudyRecord) -> bool:
    """Whether the logs the video replays are absent (a study run with --no-log, or moved without them)."""
    runs = video_runs(study)
    return not runs or not all(r.sets and r.sets[0].log and Path(r.sets[0].log).is_file() for r in runs)


def side_by_side_video(study: StudyRecord, out: Path) -> tuple[Path | None, str]:
    """Render the video into `out` where the logs exist; (its path or None, a line on what it cost or
    why there is none)."""
    if missing_logs(study):
        return None, NO_LOGS
    runs = video_runs(study)
    logs = [read_episode(r.sets[0].log) for r in runs]
    labels = [f"{r.variant} seed {r.seed} ({r.sets[0].elapsed_s:.1f} s)" for r in runs]
    path = out / video_name(study)
    try:
        frames = render_video(
            logs, path, fps=FPS, speed=SPEED, width=PANEL[0], height=PANEL[1], labels=labels, progress=False
        )
    except (OmniqError, mujoco.FatalError, RuntimeError, OSError) as e:  # no EGL, no ffmpeg: the rest stands
        return None, f"no side-by-side video: {first_line(e)}"
    cost = f"{frames} frames, about {frames * SECONDS_PER_FRAME / 60:.1f} CPU min"
    return path, f"side-by-side video of {study.set_names[0]} at {SPEED:g}x: {path.name} ({cost})"
