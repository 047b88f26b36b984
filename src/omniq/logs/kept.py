"""An episode kept in memory as it is written: what `read_episode` of the finished file returns.

`EpisodeLogWriter(..., keep=True)` hands every frame, step and event it writes to a `KeptEpisode`
too, so that a caller who measures the log right after writing it (the study) needs no read-back.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from omniq.logs.reader import EpisodeLog
from omniq.logs.schema import F8, NS, STEP_FIELDS, StepRecord

_KINDS = dict(STEP_FIELDS)


@dataclass
class KeptEpisode:
    """The frames, steps and events of one episode log, as written."""

    model_xml: str
    metadata: dict[str, object] = field(default_factory=dict)  # as the file's reader decodes it
    frames: list[tuple[float, bytes, tuple[float, float], tuple[float, float, float]]] = field(
        default_factory=list
    )  # (time, raw float64 qpos, target x y, base pose x y yaw)
    steps: list[StepRecord] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)

    def step(self, values: dict[str, object]) -> None:
        """Keep a `/state` message's field values (doubles as float vectors, as the reader gives)."""
        self.steps.append(
            StepRecord(
                **{k: np.array(v, dtype=float) if _KINDS[k] == "doubles" else v for k, v in values.items()}
            )
        )

    def event(self, time: float, message: str) -> None:
        """Keep an event at its nanosecond stamp, as the reader gives it."""
        self.events.append((round(time * NS) / NS, message))

    def episode(self, path: Path) -> EpisodeLog:
        """An `EpisodeLog` with the same values, in the same order, as the file's reader returns."""
        frames = sorted(self.frames, key=operator.itemgetter(0))
        n = len(frames)
        qpos = np.frombuffer(b"".join(f[1] for f in frames), dtype=F8).astype(float)
        return EpisodeLog(
            model_xml=self.model_xml,
            metadata=dict(self.metadata),
            frame_times=np.array([f[0] for f in frames], dtype=float),
            qpos=qpos.reshape(n, len(qpos) // n if n else 0),
            targets=np.array([f[2] for f in frames], dtype=float).reshape(n, 2),
            base_poses=np.array([f[3] for f in frames], dtype=float).reshape(n, 3),
            steps=sorted(self.steps, key=lambda s: s.time),
            events=sorted(self.events, key=operator.itemgetter(0)),
            truncated=False,
            path=path,
        )
