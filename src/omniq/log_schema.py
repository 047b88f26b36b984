"""Protobuf schemas of omniq's own MCAP channels, built in Python (no ``protoc``).

The messages are flat: scalars (``double``/``int64``) and packed ``repeated double``
arrays. Both live in one proto file, ``omniq/log.proto`` (package ``omniq``); an MCAP
schema record stores that file as a serialised ``FileDescriptorSet``, so generic tools
(Foxglove, ``mcap`` CLI, ``mcap_protobuf``) decode the messages without omniq.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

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
