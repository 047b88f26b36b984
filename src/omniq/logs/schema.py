"""Protobuf schemas of omniq's own MCAP channels, built in Python (no ``protoc``).

The messages are flat: scalars (``double``/``int64``) and packed ``repeated double``
arrays. Both live in one proto file, ``omniq/log.proto`` (package ``omniq``); an MCAP
schema record stores that file as a serialised ``FileDescriptorSet``, so generic tools
(Foxglove, ``mcap`` CLI, ``mcap_protobuf``) decode the messages without omniq.
"""

from __future__ import annotations

import dataclasses
import json
import struct
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

FieldKind = Literal["double", "int64", "doubles"]
"""``double`` and ``int64`` are scalars, ``doubles`` a packed ``repeated double``."""

PACKAGE = "omniq"
PROTO_FILE = "omniq/log.proto"

PHYSICS_MESSAGE = "PhysicsFrame"
PHYSICS_FIELDS: tuple[tuple[str, FieldKind], ...] = (
    ("time", "double"),  # simulated time, s
    ("qpos", "doubles"),  # the whole MuJoCo qpos
    ("target", "doubles"),  # target x, y in the world, m
    ("base_pose", "doubles"),  # chassis x, y (m), yaw (rad) in the world
)

STATE_MESSAGE = "StepState"

_F = descriptor_pb2.FieldDescriptorProto
_TYPES = {"double": _F.TYPE_DOUBLE, "int64": _F.TYPE_INT64, "doubles": _F.TYPE_DOUBLE}


def build_file(messages: dict[str, Sequence[tuple[str, FieldKind]]]) -> descriptor_pb2.FileDescriptorProto:
    """A proto3 file holding one flat message per entry of ``messages`` (fields numbered 1, 2, ...)."""
    fdp = descriptor_pb2.FileDescriptorProto(name=PROTO_FILE, package=PACKAGE, syntax="proto3")
    for name, fields in messages.items():
        msg = fdp.message_type.add(name=name)
        for number, (field_name, kind) in enumerate(fields, start=1):
            label = _F.LABEL_REPEATED if kind == "doubles" else _F.LABEL_OPTIONAL
            msg.field.add(name=field_name, number=number, type=_TYPES[kind], label=label)
    return fdp


class LogSchema:
    """Message classes and MCAP schema bytes for a set of flat messages, in a private pool."""

    def __init__(self, messages: dict[str, Sequence[tuple[str, FieldKind]]]) -> None:
        self.file = build_file(messages)
        pool = descriptor_pool.DescriptorPool()
        pool.Add(self.file)
        self.classes: dict[str, type[Any]] = {
            name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{PACKAGE}.{name}"))
            for name in messages
        }
        fds = descriptor_pb2.FileDescriptorSet()
        fds.file.append(self.file)
        self.schema_data: bytes = fds.SerializeToString()
        """The MCAP schema data (encoding ``protobuf``) shared by every message of this file."""

    @staticmethod
    def full_name(name: str) -> str:
        """The protobuf full name (the MCAP schema name) of a message."""
        return f"{PACKAGE}.{name}"


# --------------------------------------------------------------------------- wire format
# The physics frame is written ~50 times per simulated second; encoding it by hand from
# the raw qpos bytes (a packed ``repeated double`` is exactly little-endian float64) costs
# ~0.6 µs instead of ~2 µs through upb setters. Tests check it parses to the same message.

_WIRE_I64, _WIRE_LEN = 1, 2


def varint(value: int) -> bytes:
    """Protobuf base-128 varint of a non-negative integer."""
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _physics_key(name: str, wire_type: int) -> bytes:
    """The tag of a ``PhysicsFrame`` field (fields are numbered in PHYSICS_FIELDS order)."""
    number = 1 + [f for f, _ in PHYSICS_FIELDS].index(name)
    return varint(number << 3 | wire_type)


class PhysicsEncoder:
    """Encodes ``omniq.PhysicsFrame`` for a model with ``nq`` position coordinates."""

    def __init__(self, nq: int) -> None:
        def packed(name: str, n: int) -> bytes:
            return _physics_key(name, _WIRE_LEN) + varint(8 * n)

        time_key = _physics_key("time", _WIRE_I64)
        self._head = struct.Struct(f"<{len(time_key)}sd")
        self._time_key = time_key
        self._qpos_key = packed("qpos", nq)
        target_key, pose_key = packed("target", 2), packed("base_pose", 3)
        self._tail = struct.Struct(f"<{len(target_key)}s2d{len(pose_key)}s3d")
        self._target_key, self._pose_key = target_key, pose_key
        self.nq = nq

    def encode(
        self, time: float, qpos: bytes, target: tuple[float, float], pose: tuple[float, float, float]
    ) -> bytes:
        """``qpos`` is the raw float64 buffer (``data.qpos.tobytes()``) of length 8·nq."""
        return b"".join(
            (
                self._head.pack(self._time_key, time),
                self._qpos_key,
                qpos,
                self._tail.pack(self._target_key, target[0], target[1], self._pose_key, *pose),
            )
        )


# --------------------------------------------------------------------------- omniq episode logs

PHYSICS_TOPIC = "/physics"
TF_TOPIC = "/tf"
STATE_TOPIC = "/state"
EVENTS_TOPIC = "/events"
MODEL_ATTACHMENT = "model.xml"
METADATA_NAME = "omniq"
CUT_SHORT_METADATA = "omniq.cut_short"
"""The metadata record (`reason`, `sim_time`) of an episode an exception ended: the file is complete,
the episode is not."""
LOG_FORMAT_VERSION = 1
"""`format_version` in the `omniq` metadata record; a reader refuses a newer one."""
_JSON_KEYS = "_json_keys"  # metadata key listing the keys whose values are JSON
NS = 1_000_000_000
F8 = np.dtype("<f8")  # a packed ``repeated double`` is little-endian float64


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
    # (3,) measured body twist at `time`: vx m/s, vy m/s, wz rad/s (empty in logs written before it existed)
    base_twist: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))


def _step_fields() -> tuple[tuple[str, FieldKind], ...]:
    """The ``omniq.StepState`` fields, derived from :class:`StepRecord`'s annotations."""
    kinds: dict[object, FieldKind] = {float: "double", int: "int64", np.ndarray: "doubles"}
    hints = typing.get_type_hints(StepRecord)
    return tuple((f.name, kinds[hints[f.name]]) for f in dataclasses.fields(StepRecord))


STEP_FIELDS = _step_fields()
SCHEMA = LogSchema({PHYSICS_MESSAGE: PHYSICS_FIELDS, STATE_MESSAGE: STEP_FIELDS})
PhysicsFrame = SCHEMA.classes[PHYSICS_MESSAGE]
StepState = SCHEMA.classes[STATE_MESSAGE]


def metadata_strings(metadata: dict[str, object]) -> dict[str, str]:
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


def metadata_values(data: dict[str, str]) -> dict[str, object]:
    """Inverse of :func:`metadata_strings`."""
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
