"""Log tools: `recover` (rewrite a crashed log as an indexed file) and `describe` (`omniq logs info`)."""

from __future__ import annotations

import json
import os
import tempfile
from collections import Counter
from pathlib import Path

from mcap.records import Header
from mcap.writer import CompressionType, Writer

from omniq.errors import OmniqError
from omniq.logs.reader import scan_file
from omniq.logs.schema import NS, metadata_values


def recover(src: str | Path, dst: str | Path) -> int:
    """Rewrite the readable part of ``src`` as a finished, indexed MCAP file ``dst``.

    Schemas, channels, messages, metadata and attachments are copied; ``dst`` appears
    atomically (temp file in its folder, then rename). Returns the messages recovered.
    """
    scan = scan_file(src)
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
    scan = scan_file(path)
    lines = [f"file: {scan.path} ({_size(scan.size)})"]
    if scan.complete:
        lines.append("status: complete (indexed)")
    else:
        lines.append(
            f"status: TRUNCATED ({scan.error}); the complete chunks are listed below, "
            "recover() rewrites them as an indexed file"
        )
    if scan.header is not None and scan.header.library:
        lines.append(f"written by: {scan.header.library}")
    times = [m.log_time for m in scan.messages]
    if times:
        t0, t1 = min(times) / NS, max(times) / NS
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
        for key, value in metadata_values(record.metadata).items():
            text = value if isinstance(value, str) else json.dumps(value)
            lines.append(f"  {key}: {text}")
    lines.append("attachments:")
    for a in scan.attachments:
        lines.append(f"  {a.name}  {a.media_type}  {_size(len(a.data))}")
    if not scan.attachments:
        lines.append("  (none)")
    return "\n".join(lines)
