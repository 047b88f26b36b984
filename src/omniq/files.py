"""Atomic output: a file or folder appears whole under its final name, or not at all; outputs are
checked before work starts, and nothing omniq did not write is ever replaced: an output folder is
written only when it is empty or the same kind of output (`OutputKind`, recognised by its content)
holding nothing but the files that kind owns.

Every writer in omniq goes through `atomic_path`: the content is written to a temporary file
beside the final one (same folder, so the rename is atomic on one filesystem), which then
replaces the final name. An exception removes the temporary file and leaves any previous file
untouched. Files get the usual permissions (0666 less the umask), not mkstemp's 0600.
"""

from __future__ import annotations

import fnmatch
import json
import logging
import math
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from omniq.errors import OmniqError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(final: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside `final` (same suffix) that replaces `final` when the block succeeds."""
    final = Path(final)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{final.stem}.", suffix=f".tmp{final.suffix}", dir=final.parent)
    except OSError as exc:
        raise OmniqError(f"cannot write {final}: {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


_NOTED: set[str] = set()  # names `file_name` has warned of


def file_name(name: str, what: str = "name") -> str:
    """`name` (a `what`, e.g. "set name") as it goes into a path: itself where the file system's
    encoding (the locale's; ASCII in the C locale with Python's UTF-8 mode off) encodes it, else the
    path text whose bytes are the name's UTF-8, the same for every name and every run (what a UTF-8
    system shows as the name itself), with one warning per name on the "omniq" logger."""
    encoding = sys.getfilesystemencoding()
    try:
        name.encode(encoding)
        return name
    except UnicodeEncodeError:
        escaped = os.fsdecode(name.encode("utf-8"))
    if name not in _NOTED:
        _NOTED.add(name)
        logging.getLogger("omniq").warning(
            f"{what} {ascii(name)} cannot be encoded in this locale's file names ({encoding}); "
            f"its file is named by its UTF-8 bytes, {os.fsencode(escaped)!r}"
        )
    return escaped


def _finite_or_none(value: object) -> object:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def strict_json(data: object, indent: int | None = 1) -> str:
    """`data` as standard JSON: NaN and infinities (undefined measures) written as null, which
    every JSON reader accepts (Python's own NaN is not JSON)."""
    return json.dumps(_finite_or_none(data), indent=indent, allow_nan=False)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` to `path` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


# -- output folders ---------------------------------------------------------------------------
OUTPUT_MARKER = ".omniq-output"
"""The file omniq writes into every folder it creates as a whole (policies, study outputs). It
proves nothing (it can be copied): an output is recognised by its content (`OutputKind`)."""

LOCKS = ".*.lock"  # `output_lock`'s files, beside the output they hold (so inside a parent output)
TEMPORARIES = (".*.tmp", ".*.tmp.*")  # `atomic_path`'s and `atomic_dir`'s, left by a writer killed mid-way


@dataclass(frozen=True)
class OutputKind:
    """One kind of output folder, recognised by its content: `owns` the names (fnmatch patterns) of
    the files and folders it writes, `proof` the names any one of which makes a folder this kind."""

    name: str  # e.g. "a policy folder", in messages
    owns: tuple[str, ...]
    proof: tuple[str, ...]

    def owned(self, name: str) -> bool:
        """Whether a folder of this kind may hold an entry called `name`."""
        return any(fnmatch.fnmatchcase(name, p) for p in (OUTPUT_MARKER, LOCKS, *self.owns))


def _listing(names: list[str]) -> str:
    shown = ", ".join(names[:4])
    return shown + (f" and {len(names) - 4} more" if len(names) > 4 else "")


def _probe(folder: Path, what: Path) -> None:
    """Create and remove a file in the existing `folder`: the one test of writability that holds for root."""
    try:
        fd, name = tempfile.mkstemp(prefix=".omniq-probe.", dir=folder)
    except OSError as exc:
        raise OmniqError(f"cannot write {what}: {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(name)


def _nearest_existing(path: Path) -> Path:
    """`path` or its closest ancestor that exists (symlinks followed)."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_writable_dir(path: str | os.PathLike[str], what: str | os.PathLike[str] | None = None) -> Path:
    """Refuse, before any work, a folder output that cannot be written: an existing file in its place (or
    in place of one of its parents), or a place where nothing can be created. Creates nothing.
    `what`: the output named in the message (default `path`)."""
    path = Path(path)
    what = path if what is None else what
    if path.exists() and not path.is_dir():
        raise OmniqError(f"cannot write {what}: {path} is a file, not a folder")
    base = _nearest_existing(path)
    if not base.is_dir():
        raise OmniqError(f"cannot write {what}: {base} is a file, not a folder")
    _probe(base, Path(what))
    return path


def check_writable_file(path: str | os.PathLike[str]) -> Path:
    """Refuse, before any work, a file output that cannot be written: a name ending in a slash (a folder
    was meant), a folder or anything but a regular file (a named pipe, a device such as /dev/stdout:
    never read, never replaced) in its place, or a parent that cannot be created or written."""
    text = os.fspath(path)
    if text.endswith(("/", os.sep)):
        raise OmniqError(f"cannot write {text}: it ends in a slash (a folder); give a file name")
    path = Path(text)
    try:
        mode = os.stat(path).st_mode  # never opened: a pipe's stat does not block
    except (FileNotFoundError, NotADirectoryError):  # not there yet; check_writable_dir names a parent
        mode = None
    except OSError as exc:
        raise OmniqError(f"cannot write {path}: {exc.strerror or exc}") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise OmniqError(f"cannot write {path}: it is a folder, not a file")
    if mode is not None and not stat.S_ISREG(mode):
        raise OmniqError(
            f"cannot write {path}: it is not a regular file (a pipe or a device); give a file name"
        )
    check_writable_dir(path.parent, path)
    return path


def check_not_input(
    output: str | os.PathLike[str], source: str | os.PathLike[str], flags: tuple[str, str]
) -> None:
    """Refuse, before any work, an output file `output` (given as `flags[0]`) that is the input `source`
    (`flags[1]`): the same file by `os.path.samefile`, through links too; writing it would lose the input."""
    try:
        same = os.path.samefile(output, source)
    except OSError:  # one of them does not exist (yet): not the same file
        return
    if same:
        raise OmniqError(
            f"{flags[0]} {output} is the same file as {flags[1]} {source}; writing it would lose {flags[1]}: "
            f"choose another {flags[0]}"
        )


def check_output_dir(path: str | os.PathLike[str], kind: OutputKind) -> Path:
    """Refuse, before any work, an output folder that an output of `kind` may not be written into: an
    existing file, the working folder or one of its parents, or a non-empty folder that is not an
    output of `kind` holding nothing but what `kind` owns (naming what is in the way). Creates nothing."""
    path = Path(path)
    check_writable_dir(path)
    if not path.is_dir():
        return path
    here, target = Path.cwd().resolve(), path.resolve()
    if target == here or target in here.parents:
        raise OmniqError(f"refusing to write {path}: it holds the working folder; choose another folder")
    names = sorted(entry.name + ("/" if entry.is_dir() else "") for entry in path.iterdir())
    foreign = [n for n in names if not kind.owned(n.rstrip("/"))]
    if foreign:
        raise OmniqError(
            f"refusing to write {path}: it holds {_listing(foreign)}, not part of {kind.name} "
            f"({', '.join(kind.proof)}, ...); choose an empty or new folder"
        )
    bare = [
        n for n in names if not fnmatch.fnmatchcase(n, OUTPUT_MARKER) and not fnmatch.fnmatchcase(n, LOCKS)
    ]
    if bare and not any(n.rstrip("/") in kind.proof for n in bare):
        raise OmniqError(
            f"refusing to write {path}: it holds {_listing(bare)} but no {' or '.join(kind.proof)}, so it is "
            f"not {kind.name}; choose an empty or new folder"
        )
    return path


def check_outside(
    inner: str | os.PathLike[str], outer: str | os.PathLike[str], flags: tuple[str, str]
) -> None:
    """Refuse, before any work, an output `inner` (given by flag `flags[0]`) that is `outer` (given by
    `flags[1]`) or inside it: writing `outer` would swallow it."""
    a, b = Path(inner).resolve(), Path(outer).resolve()
    if a == b or b in a.parents:
        raise OmniqError(
            f"{flags[0]} {inner} is {'the same folder as' if a == b else 'inside'} {flags[1]} {outer}: "
            f"{flags[1]} is written whole; choose a {flags[0]} outside it"
        )


def _mode_dir(path: Path) -> None:
    os.chmod(path, 0o777 & ~_umask())


def replace_dir(new: str | os.PathLike[str], final: str | os.PathLike[str], kind: OutputKind) -> Path:
    """Move the complete folder `new` to `final`, replacing an output of `kind` there (`check_output_dir`).
    The old one is renamed aside first and removed last, so at every moment the old or the new folder
    exists whole."""
    new, final = Path(new), Path(final)
    check_output_dir(final, kind)
    (new / OUTPUT_MARKER).touch()
    _mode_dir(new)
    if not final.exists():
        os.rename(new, final)
        return final
    aside = Path(tempfile.mkdtemp(prefix=f".{final.name}.old.", dir=final.parent))
    os.rename(final, aside / final.name)
    try:
        os.rename(new, final)
    except BaseException:
        os.rename(aside / final.name, final)
        shutil.rmtree(aside, ignore_errors=True)
        raise
    shutil.rmtree(aside, ignore_errors=True)
    return final


@contextmanager
def atomic_dir(final: str | os.PathLike[str], kind: OutputKind) -> Iterator[Path]:
    """A temporary folder beside `final` that replaces `final`, an output of `kind` (see `replace_dir`),
    when the block succeeds; an exception removes it and leaves `final` untouched."""
    final = Path(final)
    check_output_dir(final, kind)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
    except OSError as exc:
        raise OmniqError(f"cannot write {final}: {exc.strerror or exc}") from None
    try:
        yield work
        replace_dir(work, final, kind)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


@contextmanager
def output_lock(final: str | os.PathLike[str]) -> Iterator[None]:
    """Hold `final` for this process: a second omniq process writing the same output is refused."""
    import fcntl

    final = Path(final)
    lock = final.with_name(f".{final.name}.lock")
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise OmniqError(f"cannot write {final}: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OmniqError(
                f"{final} is being written by another omniq process; wait or choose another"
            ) from None
        yield
    finally:
        os.close(fd)


def check_format_version(data: object, supported: int, path: str | os.PathLike[str]) -> int:
    """The `format_version` of a file's JSON object `data` (1 when absent: files older than the field);
    OmniqError for one this omniq cannot read."""
    version = data.get("format_version", 1) if isinstance(data, dict) else 1
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise OmniqError(f"{path}: format_version must be a whole number >= 1, got {version!r}")
    if version > supported:
        raise OmniqError(
            f"{path}: format version {version} is newer than this omniq reads ({supported}); upgrade omniq"
        )
    return version
