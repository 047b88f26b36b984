"""Drive plans: a sequence of constant body twists, each held for a while (what `omniq drive` can follow).

A plan is JSON ``{"segments": [{"vx": 0.5, "vy": 0, "wz": 0, "seconds": 2}, ...]}``: body
frame, m/s, m/s and rad/s, a missing component is 0. Every segment needs a positive ``seconds`` of at
most `MAX_SECONDS`, twists within the bounds of `omniq drive`'s flags (`LIMITS`), and the whole plan
at most `MAX_PLAN_SECONDS`; an unknown key, a value that is not a number, or an empty list is an
`OmniqError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from omniq.errors import OmniqError
from omniq.inputs import json_number, read_json

COMPONENTS = ("vx", "vy", "wz")
SEGMENT_KEYS = (*COMPONENTS, "seconds")
MAX_SECONDS = 600.0  # one segment (and `omniq drive --seconds`): ten minutes of sim time
MAX_PLAN_SECONDS = 3600.0  # a whole plan: an hour of sim time
MAX_SPEED = 10.0  # m/s, either way (and `--vx`, `--vy`): any twist is scaled down to the wheel limits
MAX_YAW_RATE = 60.0  # rad/s, either way (and `--wz`)
LIMITS = {"vx": MAX_SPEED, "vy": MAX_SPEED, "wz": MAX_YAW_RATE}


@dataclass(frozen=True)
class Segment:
    """One constant body twist (vx m/s, vy m/s, wz rad/s) held for `seconds`."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0
    seconds: float = 2.0

    def __post_init__(self) -> None:
        for name in SEGMENT_KEYS:
            if not math.isfinite(getattr(self, name)):
                raise OmniqError(f"plan segment {name} must be finite, got {getattr(self, name)!r}")
        for name, limit in LIMITS.items():
            if abs(getattr(self, name)) > limit:
                raise OmniqError(
                    f"plan segment {name} must lie in [{-limit:g}, {limit:g}], got {getattr(self, name)!r}"
                )
        if self.seconds <= 0:
            raise OmniqError(f"plan segment seconds must be positive, got {self.seconds!r}")
        if self.seconds > MAX_SECONDS:
            raise OmniqError(f"plan segment seconds must be at most {MAX_SECONDS:g}, got {self.seconds!r}")

    @property
    def twist(self) -> np.ndarray:
        """(vx, vy, wz)."""
        return np.array([self.vx, self.vy, self.wz])

    def as_dict(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in SEGMENT_KEYS}


def parse_plan(data: object, source: str = "plan") -> tuple[Segment, ...]:
    """The segments of a decoded plan (see the module docstring); OmniqError naming what is wrong."""
    if not isinstance(data, dict):
        raise OmniqError(f'{source}: expected {{"segments": [{{"vx": ..., "seconds": ...}}, ...]}}')
    unknown = sorted(set(data) - {"segments"})
    if unknown:
        raise OmniqError(f"{source}: unknown key {unknown[0]!r} (a plan has only 'segments')")
    if "segments" not in data:
        raise OmniqError(f"{source}: 'segments' is missing")
    raw = data["segments"]
    if not isinstance(raw, list) or not raw:
        raise OmniqError(f"{source}: 'segments' must be a non-empty list")
    segments = []
    for index, entry in enumerate(raw, start=1):
        where = f"{source}: segment {index}"
        if not isinstance(entry, dict):
            raise OmniqError(f'{where} must be an object like {{"vx": 0.5, "seconds": 2}}')
        unknown = sorted(set(entry) - set(SEGMENT_KEYS))
        if unknown:
            raise OmniqError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(SEGMENT_KEYS)})")
        if "seconds" not in entry:
            raise OmniqError(f"{where}: 'seconds' is missing")
        values = {
            name: float(json_number(entry[name], f"{where}: {name}"))
            for name in SEGMENT_KEYS
            if name in entry
        }
        try:
            segments.append(Segment(**values))
        except OmniqError as exc:
            raise OmniqError(f"{where}: {exc}".replace("plan segment ", "")) from None
    total = sum(segment.seconds for segment in segments)
    if total > MAX_PLAN_SECONDS:
        raise OmniqError(f"{source}: the plan lasts {total:g} s, more than {MAX_PLAN_SECONDS:g}")
    return tuple(segments)


def load_plan(path: str | Path) -> tuple[Segment, ...]:
    """Read and check a plan file; OmniqError if it is missing, not JSON or not a valid plan."""
    return parse_plan(read_json(path, "plan file"), str(path))
