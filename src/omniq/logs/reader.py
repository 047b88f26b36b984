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
from io import BytesIO
from pathlib import Path
from typing import IO, Any

import numpy as np
import zstandard
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Chunk, ChunkIndex, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory

from omniq.errors import OmniqError
from omniq.files import check_format_version
from omniq.inputs import open_regular
from omniq.logs.schema import (
    CUT_SHORT_METADATA,
    EVENTS_TOPIC,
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
    complete: bool = False  # the footer was reached and every record read
    footer: bool = False  # the footer was reached
    error: str | None = None  # what was not readable
    lost: list[tuple[float | None, float | None]] = field(default_factory=list)  # sim time of lost chunks

    def topic_messages(self, topic: str) -> list[Message]:
        ids = {c.id for c in self.channels.values() if c.topic == topic}
        return [m for m in self.messages if m.channel_id in ids]


def _open(path: str | Path) -> tuple[Path, IO[bytes], int]:
    p = Path(path)
    f = open_regular(
        p, "log file", missing=f"no such log file: {p}"
    )  # a named pipe is refused, not waited on
    return p, f, os.fstat(f.fileno()).st_size


_MAGIC = b"\x89MCAP0\r\n"
_CHUNK, _FOOTER, _CHUNK_INDEX = 0x06, 0x02, 0x08


def _chunk_index(data: bytes) -> list[ChunkIndex]:
    """The ChunkIndex records of the summary section, if the footer and summary are intact."""
    end = len(data) - len(_MAGIC) - 29  # footer: opcode, length, summary start, offset start, crc
    if end < len(_MAGIC) or data[-len(_MAGIC) :] != _MAGIC or data[end] != _FOOTER:
        return []
    summary_start = struct.unpack_from("<Q", data, end + 9)[0]
    if not len(_MAGIC) <= summary_start < end:
        return []
    found = []
    try:
        stream = ReadDataStream(BytesIO(data[summary_start:end]))
        while stream.count < end - summary_start:
            opcode, length = stream.read1(), stream.read8()
            body = stream.read(length)
            if opcode == _CHUNK_INDEX:
                found.append(ChunkIndex.read(ReadDataStream(BytesIO(body))))
    except _PARSE_ERRORS:
        pass  # a damaged summary: the chunks found so far still help
    return found


def _chunk_times(body: bytes, pos: int, index: dict[int, ChunkIndex]) -> tuple[float | None, float | None]:
    """The simulated time range (s) of the chunk at `pos`: from the index, else from its own header."""
    if pos in index:
        return index[pos].message_start_time / NS, index[pos].message_end_time / NS
    if len(body) >= 16:
        t0, t1 = struct.unpack_from("<QQ", body)
        if t0 <= t1 < 2**62:
            return t0 / NS, t1 / NS
    return None, None


def _keep(scan: FileScan, record: Any) -> None:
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


def _read_one(opcode: int, body: bytes) -> list[Any]:
    """The records in one top-level record: a chunk's contents (CRC checked), or the record itself."""
    stream = ReadDataStream(BytesIO(body))
    if opcode == _CHUNK:
        return list(breakup_chunk(Chunk.read(stream), validate_crc=True))
    reader = StreamReader(BytesIO(body), skip_magic=True)
    return [reader._read_record(opcode, len(body))]  # noqa: SLF001 - mcap's parser for one record


def scan_file(path: str | Path) -> FileScan:
    """Read every readable record, record by record: a damaged chunk is skipped by its length (or, if
    its length is damaged too, to the next chunk the summary's index knows) and its simulated time
    range noted in ``lost``; a truncated tail ends the scan. ``error`` says what was not readable."""
    p, f, size = _open(path)
    scan = FileScan(path=p, size=size)
    with f:
        data = f.read()
    if data[: len(_MAGIC)] != _MAGIC:
        raise OmniqError(f"{p} is not an MCAP file")
    index = {c.chunk_start_offset: c for c in _chunk_index(data)}
    problems: list[str] = []
    pos = len(_MAGIC)
    while pos < size:
        if pos + 9 > size:
            problems.append(f"the file ends inside a record at byte {pos}")
            break
        opcode, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        end = pos + 9 + length
        body = data[pos + 9 : end]
        try:
            if end > size:
                raise EOFError("record runs past the end of the file")
            records = _read_one(opcode, body)
        except _PARSE_ERRORS as e:
            if scan.header is None:
                raise OmniqError(
                    f"{p} is a damaged MCAP file: its header does not read ({type(e).__name__})"
                ) from None
            why = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
            later = sorted(o for o in index if o > pos)
            if opcode == _CHUNK or pos in index:
                scan.lost.append(_chunk_times(body, pos, index))
            if end <= size and opcode == _CHUNK and length >= 16:
                problems.append(f"a damaged chunk at byte {pos} ({why})")
                pos = end
                continue
            if later:  # the length itself is damaged: resume at the next indexed chunk
                problems.append(f"a damaged record at byte {pos} ({why})")
                pos = later[0]
                continue
            problems.append(f"the file ends in an incomplete record at byte {pos} ({why})")
            break
        for record in records:
            if isinstance(record, Header) and scan.header is None:
                scan.header = record
            elif isinstance(record, Footer):
                scan.footer = True
            else:
                _keep(scan, record)
        if scan.header is None:
            raise OmniqError(f"{p} is a damaged MCAP file: it does not start with a header record")
        if opcode == _FOOTER:
            break
        pos = end
    scan.complete = scan.footer and not problems
    if not problems and not scan.footer:  # every record reads, but the writer never finished the file
        problems.append("no footer after the last complete record: the writer was stopped (killed) mid-file")
    scan.error = "; ".join(problems) or None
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
    cut = cut_short(scan)
    if cut is not None:
        note = f"{scan.path}: the episode was cut short at t={cut[0]} s ({cut[1]})"
        warnings.warn(note, TruncatedLogWarning, stacklevel=2)
    metadata: dict[str, object] = {}
    for record in scan.metadata:
        if record.name == METADATA_NAME:
            metadata.update(metadata_values(record.metadata))
    check_format_version(metadata, LOG_FORMAT_VERSION, scan.path)
    metadata.pop("format_version", None)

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
        truncated=not scan.complete or cut is not None,
        path=scan.path,
    )


def cut_short(scan: FileScan) -> tuple[str, str] | None:
    """The simulated time (s, as text) and the reason where an exception ended the episode the file
    holds (`CUT_SHORT_METADATA`), None otherwise."""
    for record in scan.metadata:
        if record.name == CUT_SHORT_METADATA:
            values = record.metadata
            return values.get("sim_time", "?"), values.get("reason") or "no reason recorded"
    return None
