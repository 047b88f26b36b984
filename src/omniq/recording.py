"""Episode recording: connects a running episode to an MCAP `EpisodeLogWriter`.

Layout under the log folder (default `logs/`): one folder per run, one file per episode:

    logs/<run>/episode_00000.mcap      (train: every curriculum/continuation episode)
    logs/<run>/<TestSet>.mcap          (evaluate: one per test set)
    logs/<run>/drive.mcap              (drive)

where <run> is `<command>-<what>-<UTC time>`, e.g. `train-fuzzy-seed3-20261211T120000Z`.
"""

from __future__ import annotations

import subprocess
import time
from functools import lru_cache
from pathlib import Path

import numpy as np
from dm_control.rl import control

from omniq.agents import Decision
from omniq.mcaplog import EpisodeLogWriter, StepRecord
from omniq.robot import OmniPhysics


@lru_cache(maxsize=1)
def git_revision() -> str:
    """The repository's HEAD commit, or 'unknown' outside a git checkout."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_folder(log_dir: str | Path, name: str) -> Path:
    """A fresh folder for one run's logs: <log_dir>/<name>-<UTC time>."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    folder = Path(log_dir) / f"{name}-{stamp}"
    suffix = 1
    while folder.exists():
        suffix += 1
        folder = Path(log_dir) / f"{name}-{stamp}-{suffix}"
    folder.mkdir(parents=True)
    return folder


class PhysicsRecorder:
    """Writes physics frames (through the frame observer) and events of one episode to MCAP."""

    def __init__(self, path: str | Path, metadata: dict[str, object], episode: int = 0) -> None:
        self.path = Path(path)
        self.metadata = {**metadata, "git_revision": git_revision()}
        self.episode = episode
        self._writer: EpisodeLogWriter | None = None
        self._observer = None
        self._pending: dict | None = None

    def start(self, physics: OmniPhysics) -> None:
        """Open the file (the model attached) and log every physics frame from now on."""
        xml = Path(physics.xml_path).read_text()
        self._writer = EpisodeLogWriter(self.path, physics.model.ptr, xml, self.metadata)
        writer = self._writer
        self._observer = lambda p: writer.frame(p.data.ptr)
        physics.frame_observers.append(self._observer)
        writer.frame(physics.data.ptr)

    def event(self, when: float, message: str) -> None:
        """Log one event (foxglove.Log)."""
        self._writer.event(when, message)

    def stop(self, physics: OmniPhysics) -> None:
        """Stop observing and finish the file."""
        if self._observer in physics.frame_observers:
            physics.frame_observers.remove(self._observer)
        if self._writer is not None:
            self._writer.event(float(physics.data.time), "episode end")
            self._writer.close()
            self._writer = None


class EpisodeRecorder(PhysicsRecorder):
    """A `PhysicsRecorder` that also logs each control step of an agent in an environment."""

    def attach(self, env: control.Environment) -> None:
        """Open the file and start logging physics frames of `env`."""
        self.start(env.physics)

    def before_step(self, env: control.Environment, decision: Decision, step: int) -> None:
        """Note the state a decision was made in (logged by `after_step`, with its reward)."""
        physics: OmniPhysics = env.physics
        distance, angle = physics.target_polar()
        self._pending = dict(
            time=float(physics.data.time),
            episode=self.episode,
            step=step,
            qpos=physics.data.qpos.copy(),
            qvel=physics.data.qvel.copy(),
            distance=distance,
            angle=angle,
            base_pose=physics.base_pose(),
            target=physics.target_xy(),
            memberships=np.asarray(decision.memberships, dtype=float),
            weights=np.asarray(decision.weights, dtype=float),
            dominant_state=int(decision.dominant_state),
            dominant_action=int(decision.dominant_action),
        )

    def after_step(self, env: control.Environment, reward: float) -> None:
        """Log one control step: the state at the decision, the command it gave, the reward it earned."""
        physics: OmniPhysics = env.physics
        twist = np.asarray(physics.twist_command, dtype=float)
        self._writer.step(StepRecord(**self._pending, twist_command=twist,
                                     wheel_command=physics.ik.wheel_speeds(twist), reward=float(reward)))
        self._pending = None

    def events(self, events: list[tuple[float, str]]) -> None:
        """Log task events (episode start/end, target moved, goal reached)."""
        for when, message in events:
            self.event(when, message)

    def detach(self, env: control.Environment) -> None:
        """Stop observing and finish the file."""
        self.stop(env.physics)
