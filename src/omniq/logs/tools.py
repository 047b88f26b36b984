"""Log tools: `recover` (rewrite a crashed log as an indexed file) and `describe` (`omniq logs info`)."""

from __future__ import annotations

import json
import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Header
from mcap.writer import CompressionType, Writer

from omniq.files import atomic_path
from omniq.logs.reader import cut_short, scan_file
from omniq.logs.schema import NS, metadata_values


@dataclass(frozen=True)
class Recovery:
    """What `salvage` kept and what it could not: ``lost`` holds the simulated time ranges (s) of the
    damaged chunks (None where unknown), ``tail_after`` the sim time after which a cut-off file ended."""

    messages: int
    lost: tuple[tuple[float | None, float | None], ...]
    tail_after: float | None
    error: str | None

    @property
    def complete(self) -> bool:
        return self.error is None

    def loss(self) -> str:
        """One line on what was lost ("" when nothing was)."""
        if self.complete:
            return ""

        def t(x: float | None) -> str:
            return "?" if x is None else f"{x:.3f}"

        parts = [f"{t(a)}..{t(b)} s" for a, b in self.lost]
        if self.tail_after is not None:
            parts.append(f"everything after {self.tail_after:.3f} s (the file was cut off)")
        what = ", ".join(parts) if parts else "unreadable records"
        return f"lost sim time {what}; {self.error}"


def recover(src: str | Path, dst: str | Path) -> int:
    """`salvage`, returning the number of messages recovered."""
    return salvage(src, dst).messages


def salvage(src: str | Path, dst: str | Path) -> Recovery:
    """Rewrite every intact chunk of ``src`` as a finished, indexed MCAP file ``dst``.

    A damaged chunk is skipped (the rest of the file is still read); schemas, channels, messages,
    metadata and attachments are copied; ``dst`` appears atomically (temp file in its folder, then
    rename). Returns what was kept and what was lost.
    """
    scan = scan_file(src)
    dst = Path(dst)
    with atomic_path(dst) as tmp, open(tmp, "wb") as f:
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
        for m in sorted(scan.messages, key=lambda m: m.log_time):
            if m.channel_id in channel_ids:
                w.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
                count += 1
        w.finish()
        f.flush()
        os.fsync(f.fileno())
    tail = None
    if scan.error and not scan.footer:
        tail = max((m.log_time for m in scan.messages), default=0) / NS
    return Recovery(count, tuple(scan.lost), tail, scan.error)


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
    cut = cut_short(scan)
    if scan.complete and cut is not None:
        lines.append(f"status: CUT SHORT at t={cut[0]} s ({cut[1]}); the file itself is complete (indexed)")
    elif scan.complete:
        lines.append("status: complete (indexed)")
    else:
        lines.append(
            f"status: TRUNCATED ({scan.error}); the complete chunks are listed below, "
            f"`omniq logs recover {scan.path} FIXED.mcap` rewrites them as an indexed file"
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
