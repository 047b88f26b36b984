"""Episode recording: connects a running episode to an MCAP `EpisodeLogWriter`.

Layout under the log folder (default `logs/`): one folder per run, one file per episode:

    logs/<run>/episode_00000.mcap      (train: every curriculum/continuation episode)
    logs/<run>/<TestSet>.mcap          (evaluate: one per test set)
    logs/<run>/drive.mcap              (drive)

where <run> is `<command>-<what>-<UTC time>`, e.g. `train-fuzzy-seed3-20261211T120000Z`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np
from dm_control.rl import control

from omniq.files import file_name
from omniq.inputs import check_name
from omniq.logs.reader import EpisodeLog
from omniq.logs.schema import StepRecord
from omniq.logs.writer import EpisodeLogWriter
from omniq.provenance import git_revision
from omniq.sim.physics import OmniPhysics


class DecisionLike(Protocol):
    """What the recorder reads of a learner's decision (the learning layer's `Decision`)."""

    memberships: np.ndarray
    weights: np.ndarray
    dominant_state: int
    dominant_action: int


def run_folder(log_dir: str | Path, name: str) -> Path:
    """A fresh folder for one run's logs: <log_dir>/<name>-<UTC time>; `name` is a name, never a path."""
    check_name(name, "log folder")
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    name = file_name(name, "log folder name")
    folder = Path(log_dir) / f"{name}-{stamp}"
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    suffix = 1
    while True:  # mkdir, not exists(): several runs started in one second each get their own folder
        try:
            folder.mkdir()
            return folder
        except FileExistsError:
            suffix += 1
            folder = Path(log_dir) / f"{name}-{stamp}-{suffix}"


def training_log_factory(folder: Path, metadata: dict[str, object]) -> Callable[[str, int], EpisodeRecorder]:
    """(phase, episode) -> the recorder of one training episode: <folder>/episode_<n>.mcap."""

    def episode_log(phase: str, episode: int) -> EpisodeRecorder:
        return EpisodeRecorder(folder / f"episode_{episode:05d}.mcap", {**metadata, "phase": phase}, episode)

    return episode_log


def evaluation_log(
    folder: Path, metadata: dict[str, object], test_set: str, keep: bool = False
) -> EpisodeRecorder:
    """The recorder of one run through a test set: <folder>/<test set>.mcap (`keep`: see
    `PhysicsRecorder`)."""
    check_name(test_set, "test set")
    return EpisodeRecorder(
        folder / f"{file_name(test_set, 'set name')}.mcap", {**metadata, "test_set": test_set}, keep=keep
    )


class PhysicsRecorder:
    """Writes physics frames (through the frame observer) and events of one episode to MCAP.

    With `keep`, the finished episode is also kept in memory (`episode`): what `read_episode`
    of the file returns, for callers that measure the log right after writing it."""

    def __init__(
        self, path: str | Path, metadata: dict[str, object], episode: int = 0, keep: bool = False
    ) -> None:
        self.path = Path(path)
        self.keep = keep
        self.episode_log: EpisodeLog | None = None  # the finished episode, with `keep`
        self.metadata = {**metadata, "git_revision": git_revision()}
        self.episode = episode
        self._writer: EpisodeLogWriter | None = None
        self._observer = None
        self._pending: dict | None = None

    def start(self, physics: OmniPhysics) -> None:
        """Open the file (the model attached) and log every physics frame from now on."""
        xml = physics.model_xml()  # with the faults that change the model: a replay shows that robot
        self._writer = EpisodeLogWriter(self.path, physics.model.ptr, xml, self.metadata, keep=self.keep)
        writer = self._writer
        self._observer = lambda p: writer.frame(p.data.ptr)
        physics.frame_observers.append(self._observer)
        writer.frame(physics.data.ptr)

    def event(self, when: float, message: str) -> None:
        """Log one event (foxglove.Log)."""
        self._writer.event(when, message)

    def stop(self, physics: OmniPhysics, cut_short: str | None = None) -> None:
        """Stop observing and finish the file; `cut_short`: the reason the episode ended early (an
        exception in the controller or the physics), which the log then says (`logs info`, readers)."""
        if self._observer in physics.frame_observers:
            physics.frame_observers.remove(self._observer)
        if self._writer is not None:
            now = float(physics.data.time)
            if cut_short is None:
                self._writer.event(now, "episode end")
            else:
                self._writer.cut_short(now, cut_short)
            self._writer.close()
            if self.keep:
                self.episode_log = self._writer.episode()
            self._writer = None


class EpisodeRecorder(PhysicsRecorder):
    """A `PhysicsRecorder` that also logs each control step of an agent in an environment.

    The caller's metadata names the state and action indices of `/state` (``state_names``,
    ``action_names``: `omniq.learning.agents.decision_names`), so that a replay can show them:
    this layer does not import the learners. `training_metadata` and `load_controller` do.
    """

    def attach(self, env: control.Environment) -> None:
        """Open the file and start logging physics frames of `env`."""
        self.start(env.physics)

    def before_step(self, env: control.Environment, decision: DecisionLike, step: int) -> None:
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
            base_twist=physics.base_twist(),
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
        self._writer.step(
            StepRecord(
                **self._pending,
                twist_command=twist,
                wheel_command=physics.ik.wheel_speeds(twist),
                reward=float(reward),
            )
        )
        self._pending = None

    def events(self, events: list[tuple[float, str]]) -> None:
        """Log task events (episode start/end, target moved, goal reached)."""
        for when, message in events:
            self.event(when, message)

    def detach(self, env: control.Environment, cut_short: str | None = None) -> None:
        """Stop observing and finish the file (`cut_short`: see `PhysicsRecorder.stop`)."""
        self.stop(env.physics, cut_short)
