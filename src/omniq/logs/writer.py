"""Episode logs: one MCAP file per episode, readable by Foxglove and by omniq's replay.

Channels (all protobuf, schemas stored in the file):

- ``/physics`` (``omniq.PhysicsFrame``): sim time, the whole ``qpos``, target x/y and the
  chassis pose, at video rate;
- ``/tf`` (``foxglove.FrameTransforms``): world->base, base->wheel_i, world->target;
- ``/state`` (``omniq.StepState``): one :class:`StepRecord` per control step;
- ``/events`` (``foxglove.Log``): episode start/end, goal reached, target moved.

The MJCF text is attached as ``model.xml`` and the run's metadata is one Metadata record
named ``omniq``, both written before any message, so a file cut short by a crash still
holds everything needed to rebuild the scene. Timestamps are simulated time in ns.

Crash safety: the writer closes its chunk and flushes the file to the OS whenever
``flush_every_s`` of simulated time has passed, so SIGKILL loses at most that much.
:func:`read_episode` reads such a truncated file up to its last complete chunk and
:func:`recover` rewrites it as an indexed, finished file.
"""

from __future__ import annotations

import math
import operator
import struct
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import mujoco
import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from omniq.errors import OmniqError
from omniq.logs.kept import KeptEpisode
from omniq.logs.reader import EpisodeLog
from omniq.logs.schema import (
    CUT_SHORT_METADATA,
    EVENTS_TOPIC,
    F8,
    LOG_FORMAT_VERSION,
    METADATA_NAME,
    MODEL_ATTACHMENT,
    NS,
    PHYSICS_MESSAGE,
    PHYSICS_TOPIC,
    SCHEMA,
    STATE_MESSAGE,
    STATE_TOPIC,
    STEP_FIELDS,
    TF_TOPIC,
    PhysicsEncoder,
    StepRecord,
    StepState,
    metadata_strings,
    metadata_values,
)
from omniq.sim.structure import RobotStructure
from omniq.version import __version__

_MAX_PENDING = 64  # frames buffered before serialisation, should sim time stall


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of two (w, x, y, z) quaternions."""
    res = np.zeros(4)
    mujoco.mju_mulQuat(res, np.asarray(a, float), np.asarray(b, float))
    return res


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vector ``v`` rotated by the (w, x, y, z) quaternion ``q``."""
    res = np.zeros(3)
    mujoco.mju_rotVecQuat(res, np.asarray(v, float), np.asarray(q, float))
    return res


@dataclass(frozen=True)
class _Wheel:
    """What /tf needs for base->wheel: q(θ) = cos(θ/2)·q0 + sin(θ/2)·p, p = q0 ⊗ (0, axis)."""

    name: str
    qposadr: int
    qpos0: float
    q0: tuple[float, float, float, float]
    p: tuple[float, float, float, float]
    anchor: tuple[float, float, float]  # hinge anchor in the base frame
    jnt_pos: tuple[float, float, float]  # hinge anchor in the wheel frame (usually 0)
    moving_origin: bool  # the anchor is off the wheel's origin, which then moves with θ


def _wheels(model: mujoco.MjModel, structure: RobotStructure) -> list[_Wheel]:
    """The driven wheels (each with one hinge) as seen from the chassis."""
    base = structure.base_body
    wheels = []
    for wheel in structure.wheels:
        b = wheel.body
        name = model.body(b).name
        j = int(model.body_jntadr[b])
        if model.body_jntnum[b] != 1 or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            raise OmniqError(f"body '{name}' must have exactly one hinge joint")
        # static chain base -> parent of the wheel (bodies without joints)
        pos, quat = np.zeros(3), np.array([1.0, 0, 0, 0])
        chain = []
        parent = int(model.body_parentid[b])
        while parent != base:
            if parent == 0 or model.body_jntnum[parent] != 0:
                raise OmniqError(f"body '{name}' must be rigidly attached to 'base'")
            chain.append(parent)
            parent = int(model.body_parentid[parent])
        for c in [*reversed(chain), b]:
            pos = pos + _rotate(quat, model.body_pos[c])
            quat = _quat_mul(quat, model.body_quat[c])
        jpos = np.array(model.jnt_pos[j], float)
        p = _quat_mul(quat, np.r_[0.0, model.jnt_axis[j]])
        wheels.append(
            _Wheel(
                name=name,
                qposadr=int(model.jnt_qposadr[j]),
                qpos0=float(model.qpos0[model.jnt_qposadr[j]]),
                q0=tuple(quat.tolist()),  # type: ignore[arg-type]
                p=tuple(p.tolist()),  # type: ignore[arg-type]
                anchor=tuple((pos + _rotate(quat, jpos)).tolist()),  # type: ignore[arg-type]
                jnt_pos=tuple(jpos.tolist()),  # type: ignore[arg-type]
                moving_origin=bool(np.any(jpos)),
            )
        )
    return wheels


_Getter = Callable[[tuple[float, ...]], tuple[float, ...]]


def _qpos_picker(
    nq: int, first: list[int], rest: list[int]
) -> tuple[Callable[[bytes], tuple[float, ...]], _Getter, _Getter]:
    """Functions that read some qpos entries from the raw (little-endian) qpos bytes.

    ``pick(raw)`` unpacks just the entries in ``first`` and ``rest`` (one struct call);
    ``get_first(picked)`` and ``get_rest(picked)`` return them in the order given.
    """
    order = sorted(set(first + rest))
    fmt, last = "<", -1
    for i in order:
        fmt += f"{8 * (i - last - 1)}xd" if i - last > 1 else "d"
        last = i
    fmt += f"{8 * (nq - last - 1)}x"
    where = {i: order.index(i) for i in order}
    get_rest = (
        operator.itemgetter(*[where[i] for i in rest])
        if len(rest) > 1
        else (lambda picked: tuple(picked[where[i]] for i in rest))
    )
    return struct.Struct(fmt).unpack, operator.itemgetter(*[where[i] for i in first]), get_rest


def _foxglove_schema(writer: Writer, message_class: Any) -> int:
    """Register a generated protobuf class (with its dependencies) as an MCAP schema."""
    fds = build_file_descriptor_set(message_class)
    return writer.register_schema(
        name=message_class.DESCRIPTOR.full_name, encoding="protobuf", data=fds.SerializeToString()
    )


_LEVELS = {"WARN": "WARNING", **{name: name for name in Log.Level.keys()}}


class EpisodeLogWriter:
    """Writes one episode to an MCAP file; use as a context manager.

    Args:
        path: the file, written in place so that a crash leaves a recoverable prefix.
        model: the simulated model (``base`` free joint, ``wheel_i`` hinges, mocap ``target``).
        model_xml: its MJCF text, attached as ``model.xml`` so replay needs only the log.
        metadata: run facts (seed, method, ...); str values verbatim, others as JSON.
        chunk_size: the largest uncompressed chunk in bytes.
        flush_every_s: simulated seconds between flushes (the most a SIGKILL loses).
        keep: also keep what is written in memory, for `episode` (what `read_episode` of the
            finished file returns, without reading it back).
    """

    def __init__(
        self,
        path: str | Path,
        model: mujoco.MjModel,
        model_xml: str,
        metadata: dict[str, object],
        *,
        chunk_size: int = 64 * 1024,
        flush_every_s: float = 0.5,
        keep: bool = False,
    ) -> None:
        self.path = Path(path)
        self._kept: KeptEpisode | None = KeptEpisode(model_xml) if keep else None
        structure = RobotStructure.read(model, need_target=False, actuators=None)
        self._base_adr = structure.base_qposadr
        self._wheels = _wheels(model, structure)
        self._mocap = structure.target_mocap
        # the log's own format_version, whatever the caller's metadata (a policy's) carries
        meta = metadata_strings({**metadata, "format_version": LOG_FORMAT_VERSION})
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file: IO[bytes] | None = open(self.path, "wb")
        except OSError as e:
            raise OmniqError(f"cannot write the log {self.path}: {e.strerror or e}") from None
        self._flush_every_s = flush_every_s
        self._last_flush = -math.inf
        w = self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.LZ4)
        w.start(library=f"omniq/{__version__} mcap-python")
        now = _time.time_ns()
        w.add_attachment(now, 0, MODEL_ATTACHMENT, "application/xml", model_xml.encode())
        w.add_metadata(METADATA_NAME, meta)
        if self._kept is not None:
            self._kept.metadata = {k: v for k, v in metadata_values(meta).items() if k != "format_version"}

        own = w.register_schema
        physics_schema = own(SCHEMA.full_name(PHYSICS_MESSAGE), "protobuf", SCHEMA.schema_data)
        state_schema = own(SCHEMA.full_name(STATE_MESSAGE), "protobuf", SCHEMA.schema_data)
        channel = w.register_channel
        self._physics_ch = channel(PHYSICS_TOPIC, "protobuf", physics_schema)
        self._tf_ch = channel(TF_TOPIC, "protobuf", _foxglove_schema(w, FrameTransforms))
        self._state_ch = channel(STATE_TOPIC, "protobuf", state_schema)
        self._events_ch = channel(EVENTS_TOPIC, "protobuf", _foxglove_schema(w, Log))
        w.flush()  # header, model and metadata reach the OS before any message

        # Reused messages: frame() only overwrites numbers (no per-call object churn).
        self._pending: list[tuple[float, bytes, list[float] | None, list[float] | None]] = []
        self._physics = PhysicsEncoder(model.nq)
        base = [self._base_adr + i for i in range(7)]
        self._pick, self._pick_base, self._pick_wheels = _qpos_picker(
            model.nq, base, [w.qposadr for w in self._wheels]
        )
        self._tf = FrameTransforms()
        self._stamps: list[Any] = []

        def transform(parent: str, child: str) -> tuple[Any, Any]:
            tf = self._tf.transforms.add(parent_frame_id=parent, child_frame_id=child)
            tf.rotation.w = 1.0
            self._stamps.append(tf.timestamp)
            return tf.translation, tf.rotation

        self._base_tf = transform("world", "base")
        self._wheel_tf = [(*transform("base", wh.name), wh) for wh in self._wheels]
        for tr, _, wh in self._wheel_tf:
            tr.x, tr.y, tr.z = wh.anchor
        self._target_tf = transform("world", "target") if self._mocap is not None else None

    # -- context manager
    def __enter__(self) -> EpisodeLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- writing
    def _check_open(self) -> None:
        if self._file is None:
            raise RuntimeError(f"the log {self.path} is closed")

    def _maybe_flush(self, t: float) -> None:
        """Flush when ``flush_every_s`` of sim time has passed, or time restarted (a reset)."""
        every = self._flush_every_s
        if t - self._last_flush >= every or t < self._last_flush - every:
            self.flush()
            self._last_flush = t

    def _add(self, channel: int, t: float, data: bytes) -> None:
        """Write one message at sim time ``t`` after the frames still pending."""
        self._check_open()
        self._write_pending()
        ns = round(t * NS)
        self._writer.add_message(channel, ns, data, ns)
        self._maybe_flush(t)

    def frame(self, data: mujoco.MjData) -> None:
        """Log a physics frame (``/physics`` and ``/tf``) at ``data.time``.

        The state is only copied here; frames are serialised in batches (before the next
        step/event message and at every flush), which keeps the interpreter's caches warm.
        A batch never spans a flush, so crash safety is unchanged.
        """
        self._check_open()
        t = data.time
        qpos = data.qpos.astype(F8, copy=False).tobytes()  # a copy; no-op cast on little-endian hosts
        m = self._mocap
        if m is None:
            self._pending.append((t, qpos, None, None))
        else:
            self._pending.append((t, qpos, data.mocap_pos[m].tolist(), data.mocap_quat[m].tolist()))
        if len(self._pending) >= _MAX_PENDING:
            self._write_pending()
        self._maybe_flush(t)

    def _write_pending(self) -> None:
        """Serialise and write the buffered frames."""
        for frame in self._pending:
            self._write_frame(*frame)
        self._pending.clear()

    def _write_frame(
        self, t: float, qpos: bytes, target: list[float] | None, target_quat: list[float] | None
    ) -> None:
        ns = round(t * NS)
        picked = self._pick(qpos)
        x, y, z, qw, qx, qy, qz = self._pick_base(picked)
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        xy = (target[0], target[1]) if target is not None else (math.nan, math.nan)
        add = self._writer.add_message
        add(self._physics_ch, ns, self._physics.encode(t, qpos, xy, (x, y, yaw)), ns)
        if self._kept is not None:
            self._kept.frames.append((t, qpos, xy, (x, y, yaw)))

        sec, nanos = divmod(ns, NS)
        for stamp in self._stamps:
            stamp.seconds = sec
            stamp.nanos = nanos
        tr, rot = self._base_tf
        tr.x, tr.y, tr.z = x, y, z
        rot.x, rot.y, rot.z, rot.w = qx, qy, qz, qw
        for (tr, rot, wh), angle in zip(self._wheel_tf, self._pick_wheels(picked)):
            half = 0.5 * (angle - wh.qpos0)
            c, s = math.cos(half), math.sin(half)
            (w0, x0, y0, z0), (w1, x1, y1, z1) = wh.q0, wh.p
            rot.w, rot.x, rot.y, rot.z = c * w0 + s * w1, c * x0 + s * x1, c * y0 + s * y1, c * z0 + s * z1
            if wh.moving_origin:  # hinge not at the body origin: the origin moves with θ
                off = _rotate(np.array([rot.w, rot.x, rot.y, rot.z]), wh.jnt_pos).tolist()
                tr.x, tr.y, tr.z = (wh.anchor[0] - off[0], wh.anchor[1] - off[1], wh.anchor[2] - off[2])
        if self._target_tf is not None and target is not None and target_quat is not None:
            tr, rot = self._target_tf  # (target is None exactly when the model has no target)
            tr.x, tr.y, tr.z = target
            rot.w, rot.x, rot.y, rot.z = target_quat
        add(self._tf_ch, ns, self._tf.SerializeToString(), ns)

    def step(self, record: StepRecord) -> None:
        """Log one control step on ``/state``."""
        values: dict[str, object] = {}
        for name, kind in STEP_FIELDS:
            v = getattr(record, name)
            if kind == "doubles":
                values[name] = np.asarray(v, dtype=float).ravel().tolist()
            elif kind == "int64":
                values[name] = int(v)
            else:
                values[name] = float(v)
        self._add(self._state_ch, float(record.time), StepState(**values).SerializeToString())
        if self._kept is not None:
            self._kept.step(values)

    def event(self, time: float, message: str, level: str = "INFO") -> None:
        """Log an event (``/events``, ``foxglove.Log``) at simulated ``time``."""
        try:
            lvl = Log.Level.Value(_LEVELS[level.upper()])
        except KeyError:
            raise ValueError(f"unknown log level {level!r}; use one of {', '.join(_LEVELS)}") from None
        msg = Log(level=lvl, message=message, name="omniq")
        msg.timestamp.seconds, msg.timestamp.nanos = divmod(round(time * NS), NS)
        self._add(self._events_ch, time, msg.SerializeToString())
        if self._kept is not None:
            self._kept.event(time, message)

    def cut_short(self, time: float, reason: str) -> None:
        """Record that the episode ended at simulated `time` because of `reason` (an exception), not
        as episodes end: an ERROR event and a `CUT_SHORT_METADATA` record, which readers report."""
        self.event(time, f"episode cut short: {reason}", "ERROR")
        self._writer.add_metadata(CUT_SHORT_METADATA, {"reason": reason, "sim_time": f"{time:.3f}"})

    def flush(self) -> None:
        """Write pending frames, close the open chunk and hand everything to the OS."""
        if self._file is not None:
            self._write_pending()
            self._writer.flush()  # finishes the chunk, then flushes the file object

    def episode(self) -> EpisodeLog:
        """What this writer has written, as `read_episode` would read the file back; only for a
        writer made with ``keep=True``."""
        if self._kept is None:
            raise RuntimeError("the writer was made without keep=True")
        self._write_pending()  # frames still buffered are part of the episode
        return self._kept.episode(self.path)

    def close(self) -> None:
        """Finish the file (summary, indexes, footer) and close it; idempotent."""
        if self._file is None:
            return
        try:
            self._write_pending()
            self._writer.finish()
        finally:
            self._file.close()
            self._file = None
