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

import dataclasses
import json
import math
import operator
import os
import struct
import tempfile
import time as _time
import typing
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Callable

import mujoco
import numpy as np
import zstandard
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory
from mcap_protobuf.schema import build_file_descriptor_set

from omniq import __version__
from omniq.errors import OmniqError
from omniq.log_schema import PHYSICS_FIELDS, PHYSICS_MESSAGE, STATE_MESSAGE, FieldKind, LogSchema, PhysicsEncoder

__all__ = [
    "EpisodeLog",
    "EpisodeLogWriter",
    "StepRecord",
    "TruncatedLogWarning",
    "describe",
    "read_episode",
    "recover",
    "PhysicsFrame",
    "StepState",
]

PHYSICS_TOPIC = "/physics"
TF_TOPIC = "/tf"
STATE_TOPIC = "/state"
EVENTS_TOPIC = "/events"
MODEL_ATTACHMENT = "model.xml"
METADATA_NAME = "omniq"
_JSON_KEYS = "_json_keys"  # metadata key listing the keys whose values are JSON
_NS = 1_000_000_000
_F8 = np.dtype("<f8")  # a packed ``repeated double`` is little-endian float64
_MAX_PENDING = 64  # frames buffered before serialisation, should sim time stall


@dataclass(frozen=True, eq=False)
class StepRecord:
    """One control step (one per control period): the state a decision was made in, the command
    it gave and the reward that step earned. Arrays are float vectors; every field but
    wheel_command, twist_command and reward is read at the decision time `time`."""

    time: float
    episode: int
    step: int
    qpos: np.ndarray
    qvel: np.ndarray
    wheel_command: np.ndarray  # (3,) rad/s: the IK's wheel speeds for twist_command (the ramp's goal)
    twist_command: np.ndarray  # (3,) body twist this decision commanded: vx m/s, vy m/s, wz rad/s
    distance: float  # observation: target distance in the robot frame, m
    angle: float  # observation: target bearing in the robot frame, rad
    base_pose: np.ndarray  # (3,) x, y, yaw in the world
    target: np.ndarray  # (2,) target x, y in the world
    memberships: np.ndarray  # (n_states,) fuzzy memberships
    weights: np.ndarray  # (n_states,) state weights
    dominant_state: int
    dominant_action: int
    reward: float


def _step_fields() -> tuple[tuple[str, FieldKind], ...]:
    """The ``omniq.StepState`` fields, derived from :class:`StepRecord`'s annotations."""
    kinds: dict[object, FieldKind] = {float: "double", int: "int64", np.ndarray: "doubles"}
    hints = typing.get_type_hints(StepRecord)
    return tuple((f.name, kinds[hints[f.name]]) for f in dataclasses.fields(StepRecord))


STEP_FIELDS = _step_fields()
SCHEMA = LogSchema({PHYSICS_MESSAGE: PHYSICS_FIELDS, STATE_MESSAGE: STEP_FIELDS})
PhysicsFrame = SCHEMA.classes[PHYSICS_MESSAGE]
StepState = SCHEMA.classes[STATE_MESSAGE]


class TruncatedLogWarning(UserWarning):
    """A log ended before its footer (the writer crashed); only complete chunks were read."""


# --------------------------------------------------------------------------- writing


def _metadata_strings(metadata: dict[str, object]) -> dict[str, str]:
    """MCAP metadata values must be strings: str values stay, others become JSON."""

    def default(value: object) -> object:
        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, np.ndarray):
            return value.tolist()
        return str(value)

    out: dict[str, str] = {}
    json_keys = []
    for key, value in metadata.items():
        if key == _JSON_KEYS:
            raise ValueError(f"metadata key {_JSON_KEYS!r} is reserved")
        if isinstance(value, str):
            out[str(key)] = value
        else:
            out[str(key)] = json.dumps(value, default=default)
            json_keys.append(str(key))
    if json_keys:
        out[_JSON_KEYS] = ",".join(json_keys)
    return out


def _metadata_values(data: dict[str, str]) -> dict[str, object]:
    """Inverse of :func:`_metadata_strings`."""
    json_keys = set(filter(None, data.get(_JSON_KEYS, "").split(",")))
    out: dict[str, object] = {}
    for key, value in data.items():
        if key == _JSON_KEYS:
            continue
        try:
            out[key] = json.loads(value) if key in json_keys else value
        except ValueError:
            out[key] = value
    return out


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


def _base_free_joint(model: mujoco.MjModel) -> int:
    """qpos address of the free joint of the body ``base``."""
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    if base < 0:
        raise OmniqError("the model has no body named 'base'")
    for j in range(model.body_jntadr[base], model.body_jntadr[base] + model.body_jntnum[base]):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            if model.body_parentid[base] != 0:
                raise OmniqError("body 'base' with a free joint must be a child of the world")
            return int(model.jnt_qposadr[j])
    raise OmniqError("body 'base' has no free joint")


def _wheels(model: mujoco.MjModel) -> list[_Wheel]:
    """The bodies ``wheel_1``, ``wheel_2``, ... (each with one hinge) as seen from ``base``."""
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    wheels = []
    for i in range(1, model.nbody + 1):
        name = f"wheel_{i}"
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            break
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


def _qpos_picker(nq: int, first: list[int], rest: list[int]) -> tuple[Callable[[bytes], tuple[float, ...]], _Getter, _Getter]:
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
    get_rest = operator.itemgetter(*[where[i] for i in rest]) if len(rest) > 1 else (
        lambda picked: tuple(picked[where[i]] for i in rest))
    return struct.Struct(fmt).unpack, operator.itemgetter(*[where[i] for i in first]), get_rest


def _target_mocap(model: mujoco.MjModel) -> int | None:
    """Mocap index of the body ``target``, or None when the model has none."""
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "target")
    if b < 0 or model.body_mocapid[b] < 0:
        return None
    return int(model.body_mocapid[b])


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
    ) -> None:
        self.path = Path(path)
        self._base_adr = _base_free_joint(model)
        self._wheels = _wheels(model)
        self._mocap = _target_mocap(model)
        meta = _metadata_strings(metadata)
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
        self._pick, self._pick_base, self._pick_wheels = _qpos_picker(model.nq, base, [w.qposadr for w in self._wheels])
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
        ns = round(t * _NS)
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
        qpos = data.qpos.astype(_F8, copy=False).tobytes()  # a copy; no-op cast on little-endian hosts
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

    def _write_frame(self, t: float, qpos: bytes, target: list[float] | None, target_quat: list[float] | None) -> None:
        ns = round(t * _NS)
        picked = self._pick(qpos)
        x, y, z, qw, qx, qy, qz = self._pick_base(picked)
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        xy = (target[0], target[1]) if target is not None else (math.nan, math.nan)
        add = self._writer.add_message
        add(self._physics_ch, ns, self._physics.encode(t, qpos, xy, (x, y, yaw)), ns)

        sec, nanos = divmod(ns, _NS)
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

    def event(self, time: float, message: str, level: str = "INFO") -> None:
        """Log an event (``/events``, ``foxglove.Log``) at simulated ``time``."""
        try:
            lvl = Log.Level.Value(_LEVELS[level.upper()])
        except KeyError:
            raise ValueError(f"unknown log level {level!r}; use one of {', '.join(_LEVELS)}") from None
        msg = Log(level=lvl, message=message, name="omniq")
        msg.timestamp.seconds, msg.timestamp.nanos = divmod(round(time * _NS), _NS)
        self._add(self._events_ch, time, msg.SerializeToString())

    def flush(self) -> None:
        """Write pending frames, close the open chunk and hand everything to the OS."""
        if self._file is not None:
            self._write_pending()
            self._writer.flush()  # finishes the chunk, then flushes the file object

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


# --------------------------------------------------------------------------- reading

# What a damaged or truncated MCAP raises while it is parsed (struct.error: short reads;
# ValueError: CRC mismatch, bad UTF-8; ZstdError/RuntimeError: a cut compressed chunk).
_PARSE_ERRORS = (McapError, struct.error, EOFError, ValueError, KeyError, IndexError,
                 OverflowError, MemoryError, RuntimeError, zstandard.ZstdError)


@dataclass
class _Scan:
    """Every record of an MCAP file read front to back, as far as it is readable."""

    path: Path
    size: int
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    complete: bool = False  # the footer was reached
    error: str | None = None  # why the read stopped early

    def topic_messages(self, topic: str) -> list[Message]:
        ids = {c.id for c in self.channels.values() if c.topic == topic}
        return [m for m in self.messages if m.channel_id in ids]


def _open(path: str | Path) -> tuple[Path, IO[bytes], int]:
    p = Path(path)
    try:
        f = open(p, "rb")
    except FileNotFoundError:
        raise OmniqError(f"no such log file: {p}") from None
    except OSError as e:
        raise OmniqError(f"cannot read {p}: {e.strerror or e}") from None
    return p, f, os.fstat(f.fileno()).st_size


def _scan(path: str | Path) -> _Scan:
    """Read all records; a truncated or damaged tail ends the scan with ``error`` set."""
    p, f, size = _open(path)
    scan = _Scan(path=p, size=size)
    with f:
        reader = StreamReader(f, validate_crcs=True, record_size_limit=max(size, 64))
        records = reader.records
        try:
            first = next(records)
        except (InvalidMagic, EndOfFile, struct.error):  # wrong or missing magic bytes
            raise OmniqError(f"{p} is not an MCAP file") from None
        except _PARSE_ERRORS as e:
            raise OmniqError(f"{p} is a damaged MCAP file: its header does not read ({type(e).__name__})") from None
        if not isinstance(first, Header):
            raise OmniqError(f"{p} is a damaged MCAP file: it does not start with a header record")
        scan.header = first
        try:
            for record in records:
                if isinstance(record, Message):
                    scan.messages.append(record)
                elif isinstance(record, Channel):
                    scan.channels.setdefault(record.id, record)
                elif isinstance(record, Schema):
                    scan.schemas.setdefault(record.id, record)
                elif isinstance(record, Metadata):
                    scan.metadata.append(record)
                elif isinstance(record, Attachment):
                    scan.attachments.append(record)
                elif isinstance(record, Footer):
                    scan.complete = True
        except _PARSE_ERRORS as e:
            scan.error = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
            scan.complete = False
    return scan


@dataclass
class EpisodeLog:
    """An episode read back from its MCAP file.

    ``frame_times`` (N,), ``qpos`` (N, nq), ``targets`` (N, 2) and ``base_poses`` (N, 3:
    x, y, yaw) come from ``/physics``; ``steps`` from ``/state``; ``events`` are
    (sim time, message) from ``/events``. ``truncated``: the file ended early (crash).
    """

    model_xml: str
    metadata: dict[str, object]
    frame_times: np.ndarray
    qpos: np.ndarray
    targets: np.ndarray
    base_poses: np.ndarray
    steps: list[StepRecord]
    events: list[tuple[float, str]]
    truncated: bool
    path: Path | None = None

    @property
    def duration(self) -> float:
        """Simulated time from the first to the last physics frame, s."""
        return float(self.frame_times[-1] - self.frame_times[0]) if len(self.frame_times) else 0.0

    def step_field(self, name: str) -> np.ndarray:
        """One :class:`StepRecord` field over all steps, stacked: (M,) or (M, k)."""
        if name not in {f.name for f in dataclasses.fields(StepRecord)}:
            raise KeyError(name)
        return np.array([getattr(s, name) for s in self.steps], dtype=float)


def _decoder(scan: _Scan, topic: str, expected: str) -> Callable[[bytes], Any] | None:
    """A decoder for ``topic`` using the schema stored in the file, or None if absent."""
    channels = [c for c in scan.channels.values() if c.topic == topic]
    if not channels:
        return None
    schema = scan.schemas.get(channels[0].schema_id)
    if schema is None or schema.name != expected:
        found = schema.name if schema else "no schema"
        raise OmniqError(f"{scan.path}: channel {topic} has {found}, expected {expected}")
    try:
        decode = DecoderFactory().decoder_for(channels[0].message_encoding, schema)
    except Exception as e:  # noqa: BLE001 - any failure to load a schema means a bad file
        raise OmniqError(f"{scan.path}: unusable schema for {topic}: {e}") from None
    if decode is None:
        raise OmniqError(f"{scan.path}: channel {topic} is not protobuf")
    return decode


def _step_record(msg: Any) -> StepRecord:
    values: dict[str, Any] = {}
    for name, kind in STEP_FIELDS:
        v = getattr(msg, name)
        values[name] = np.array(v, dtype=float) if kind == "doubles" else v
    return StepRecord(**values)


def _truncation_note(scan: _Scan) -> str:
    return f"{scan.path} is truncated ({scan.error}); read {len(scan.messages)} messages from its complete chunks"


def read_episode(path: str | Path) -> EpisodeLog:
    """Read an episode log; a truncated file is read up to its last complete chunk.

    Raises :class:`OmniqError` for a missing file, a file that is not MCAP or not an omniq
    episode (no ``model.xml``), or one too damaged to read. Warns
    :class:`TruncatedLogWarning` (and sets ``truncated``) for a file cut short.
    """
    scan = _scan(path)
    model = next((a for a in scan.attachments if a.name == MODEL_ATTACHMENT), None)
    if model is None:
        why = f" (the file is damaged: {scan.error})" if scan.error else ""
        raise OmniqError(f"{scan.path} is not an omniq episode log: no {MODEL_ATTACHMENT} attachment{why}")
    if not scan.complete:
        warnings.warn(_truncation_note(scan), TruncatedLogWarning, stacklevel=2)
    metadata: dict[str, object] = {}
    for record in scan.metadata:
        if record.name == METADATA_NAME:
            metadata.update(_metadata_values(record.metadata))

    try:
        frames = []
        decode = _decoder(scan, PHYSICS_TOPIC, SCHEMA.full_name(PHYSICS_MESSAGE))
        if decode is not None:
            frames = [decode(m.data) for m in scan.topic_messages(PHYSICS_TOPIC)]
        steps = []
        decode = _decoder(scan, STATE_TOPIC, SCHEMA.full_name(STATE_MESSAGE))
        if decode is not None:
            steps = [_step_record(decode(m.data)) for m in scan.topic_messages(STATE_TOPIC)]
        events = []
        decode = _decoder(scan, EVENTS_TOPIC, Log.DESCRIPTOR.full_name)
        if decode is not None:
            events = [(m.log_time / _NS, decode(m.data).message) for m in scan.topic_messages(EVENTS_TOPIC)]
    except OmniqError:
        raise
    except Exception as e:  # noqa: BLE001 - protobuf DecodeError and friends
        raise OmniqError(f"{scan.path}: a message does not decode ({type(e).__name__}: {e})") from None

    nq = Counter(len(f.qpos) for f in frames)
    if len(nq) > 1:
        raise OmniqError(f"{scan.path}: physics frames have different qpos sizes {sorted(nq)}")
    order = np.argsort([f.time for f in frames], kind="stable")
    frames = [frames[i] for i in order]
    steps.sort(key=lambda s: s.time)
    events.sort(key=lambda e: e[0])
    n, width = len(frames), next(iter(nq), 0)
    return EpisodeLog(
        model_xml=model.data.decode("utf-8", errors="replace"),
        metadata=metadata,
        frame_times=np.array([f.time for f in frames], dtype=float),
        qpos=np.array([f.qpos for f in frames], dtype=float).reshape(n, width),
        targets=np.array([f.target for f in frames], dtype=float).reshape(n, 2),
        base_poses=np.array([f.base_pose for f in frames], dtype=float).reshape(n, 3),
        steps=steps,
        events=events,
        truncated=not scan.complete,
        path=scan.path,
    )


def recover(src: str | Path, dst: str | Path) -> int:
    """Rewrite the readable part of ``src`` as a finished, indexed MCAP file ``dst``.

    Schemas, channels, messages, metadata and attachments are copied; ``dst`` appears
    atomically (temp file in its folder, then rename). Returns the messages recovered.
    """
    scan = _scan(src)
    dst = Path(dst)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".tmp", dir=dst.parent)
    except OSError as e:
        raise OmniqError(f"cannot write {dst}: {e.strerror or e}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            w = Writer(f, compression=CompressionType.ZSTD)
            header = scan.header or Header(profile="", library="")
            w.start(profile=header.profile, library=header.library)
            for a in scan.attachments:
                w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
            for m in scan.metadata:
                w.add_metadata(m.name, m.metadata)
            schema_ids = {0: 0}
            for s in scan.schemas.values():
                schema_ids[s.id] = w.register_schema(s.name, s.encoding, s.data)
            channel_ids = {}
            for c in scan.channels.values():
                channel_ids[c.id] = w.register_channel(
                    c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
                )
            count = 0
            for m in scan.messages:
                if m.channel_id in channel_ids:
                    w.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
                    count += 1
            w.finish()
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp_name, dst)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    return count


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB"):
        if n < 1024 or unit == "MiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GiB"  # pragma: no cover


def describe(path: str | Path) -> str:
    """A human-readable summary of a log (``omniq logs info``); works on truncated files."""
    scan = _scan(path)
    lines = [f"file: {scan.path} ({_size(scan.size)})"]
    if scan.complete:
        lines.append("status: complete (indexed)")
    else:
        lines.append(f"status: TRUNCATED ({scan.error}); the complete chunks are listed below, "
                     "recover() rewrites them as an indexed file")
    if scan.header is not None and scan.header.library:
        lines.append(f"written by: {scan.header.library}")
    times = [m.log_time for m in scan.messages]
    if times:
        t0, t1 = min(times) / _NS, max(times) / _NS
        lines.append(f"duration: {t1 - t0:.3f} s of sim time ({t0:.3f} .. {t1:.3f} s), {len(times)} messages")
    else:
        lines.append("duration: no messages")
    counts = Counter(m.channel_id for m in scan.messages)
    lines.append("channels:")
    width = max((len(c.topic) for c in scan.channels.values()), default=0)
    for c in scan.channels.values():
        schema = scan.schemas.get(c.schema_id)
        kind = f"{schema.name} ({schema.encoding})" if schema else "no schema"
        lines.append(f"  {c.topic:<{width}}  {counts[c.id]:>7} msgs  {kind}, encoding {c.message_encoding}")
    if not scan.channels:
        lines.append("  (none)")
    for record in scan.metadata:
        lines.append(f"metadata '{record.name}':")
        for key, value in _metadata_values(record.metadata).items():
            text = value if isinstance(value, str) else json.dumps(value)
            lines.append(f"  {key}: {text}")
    lines.append("attachments:")
    for a in scan.attachments:
        lines.append(f"  {a.name}  {a.media_type}  {_size(len(a.data))}")
    if not scan.attachments:
        lines.append("  (none)")
    return "\n".join(lines)
