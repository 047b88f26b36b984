"""Reading episode logs back: every readable record of an MCAP file, and an `EpisodeLog` of arrays.

A file cut short by a crash is read up to its last complete chunk (with a
`TruncatedLogWarning`); `omniq.logs.tools.recover` rewrites such a file as an indexed one.
"""

from __future__ import annotations

import dataclasses
import os
import struct
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import zstandard
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from omniq.errors import OmniqError
from omniq.logs.schema import (
    EVENTS_TOPIC,
    METADATA_NAME,
    MODEL_ATTACHMENT,
    NS,
    PHYSICS_MESSAGE,
    PHYSICS_TOPIC,
    SCHEMA,
    STATE_MESSAGE,
    STATE_TOPIC,
    STEP_FIELDS,
    StepRecord,
    metadata_values,
)


class TruncatedLogWarning(UserWarning):
    """A log ended before its footer (the writer crashed); only complete chunks were read."""


# What a damaged or truncated MCAP raises while it is parsed (struct.error: short reads;
# ValueError: CRC mismatch, bad UTF-8; ZstdError/RuntimeError: a cut compressed chunk).
_PARSE_ERRORS = (
    McapError,
    struct.error,
    EOFError,
    ValueError,
    KeyError,
    IndexError,
    OverflowError,
    MemoryError,
    RuntimeError,
    zstandard.ZstdError,
)


@dataclass
class FileScan:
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


def scan_file(path: str | Path) -> FileScan:
    """Read all records; a truncated or damaged tail ends the scan with ``error`` set."""
    p, f, size = _open(path)
    scan = FileScan(path=p, size=size)
    with f:
        reader = StreamReader(f, validate_crcs=True, record_size_limit=max(size, 64))
        records = reader.records
        try:
            first = next(records)
        except (InvalidMagic, EndOfFile, struct.error):  # wrong or missing magic bytes
            raise OmniqError(f"{p} is not an MCAP file") from None
        except _PARSE_ERRORS as e:
            raise OmniqError(
                f"{p} is a damaged MCAP file: its header does not read ({type(e).__name__})"
            ) from None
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


def _decoder(scan: FileScan, topic: str, expected: str) -> Callable[[bytes], Any] | None:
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
    present = msg.DESCRIPTOR.fields_by_name
    for name, kind in STEP_FIELDS:
        if name not in present:  # a log written before the field existed: its default
            continue
        v = getattr(msg, name)
        values[name] = np.array(v, dtype=float) if kind == "doubles" else v
    return StepRecord(**values)


def _truncation_note(scan: FileScan) -> str:
    return f"{scan.path} is truncated ({scan.error}); read {len(scan.messages)} messages from its complete chunks"


def read_episode(path: str | Path) -> EpisodeLog:
    """Read an episode log; a truncated file is read up to its last complete chunk.

    Raises :class:`OmniqError` for a missing file, a file that is not MCAP or not an omniq
    episode (no ``model.xml``), or one too damaged to read. Warns
    :class:`TruncatedLogWarning` (and sets ``truncated``) for a file cut short.
    """
    scan = scan_file(path)
    model = next((a for a in scan.attachments if a.name == MODEL_ATTACHMENT), None)
    if model is None:
        why = f" (the file is damaged: {scan.error})" if scan.error else ""
        raise OmniqError(f"{scan.path} is not an omniq episode log: no {MODEL_ATTACHMENT} attachment{why}")
    if not scan.complete:
        warnings.warn(_truncation_note(scan), TruncatedLogWarning, stacklevel=2)
    metadata: dict[str, object] = {}
    for record in scan.metadata:
        if record.name == METADATA_NAME:
            metadata.update(metadata_values(record.metadata))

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
            events = [(m.log_time / NS, decode(m.data).message) for m in scan.topic_messages(EVENTS_TOPIC)]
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
