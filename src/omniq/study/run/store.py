"""The job store: a folder of finished jobs, each in `<store>/jobs/<name>/`, only ever added to.

A job is computed in `<store>/tmp/<name>.<pid>/` and renamed to `<store>/jobs/<name>/` in one step
when complete, so the store never holds a half-written job: a job folder with a `job.json` is
finished. Its `job.json` holds the job's identity (what its key hashes) and its record, with paths
relative to the job folder (an evaluation job's policies as `../<policy job>/policy`), so a store
can be moved or shared between machines. A job that failed (unstable physics, say) leaves `<store>/failed/<name>.json` with its reason; it is not a result, and
the next run computes it again. Nothing in a store is ever rewritten or removed by omniq, except
temporary folders of its own that a killed run left behind.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import replace
from pathlib import Path

from omniq.errors import OmniqError
from omniq.files import check_format_version, check_writable_dir, write_text
from omniq.study.base.jobspec import JobSpec
from omniq.study.base.records import JobRecord

STORE_FORMAT_VERSION = 1
JOB_FILE = "job.json"
STORE_MARKER = ".omniq-store"  # written into every store; a non-empty folder without it is not one


def _relative(path: str, work: Path, final: Path, root: Path) -> str:
    """`path` as job.json keeps it: relative to the job's folder if it lies in `work` (the folder
    the job is computed in, renamed to `final`), relative to `final` if it lies elsewhere in the
    store (an evaluation job's policies, in their policy job's folder), else unchanged."""
    if not path:
        return path
    where = Path(os.path.abspath(path))
    if where.is_relative_to(os.path.abspath(work)):
        return str(where.relative_to(os.path.abspath(work)))
    if where.is_relative_to(os.path.abspath(root)):
        return os.path.relpath(where, os.path.abspath(final))
    return path


def _absolute(path: str, folder: Path) -> str:
    return path if not path or Path(path).is_absolute() else os.path.normpath(folder / path)


def _map_paths(record: JobRecord, convert) -> JobRecord:
    """`record` with its policy and log paths passed through `convert`."""
    sets = [replace(s, log=convert(s.log)) for s in record.sets]
    curriculum = [replace(s, log=convert(s.log)) for s in record.curriculum_sets]
    training = record.training
    if training is not None:
        training = replace(
            training,
            policy=convert(training.policy),
            curriculum_policy=convert(training.curriculum_policy),
        )
    return replace(record, sets=sets, curriculum_sets=curriculum, training=training)


STORE_FOLDER = "store"  # the job store's folder inside a study or sweep output


class JobStore:
    """Finished jobs under one folder, looked up by their spec's name (label, seed and key)."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        if self.root.is_dir() and not (self.root / STORE_MARKER).exists():
            # another omniq process's writability probe (.omniq-probe.*) is not content
            if any(not p.name.startswith(".omniq-probe.") for p in self.root.iterdir()):
                raise OmniqError(
                    f"{self.root} is not an omniq job store (no {STORE_MARKER}); choose another folder"
                )
        check_writable_dir(self.root)
        self.jobs_dir = self.root / "jobs"
        self.tmp_dir = self.root / "tmp"
        self.failed_dir = self.root / "failed"

    def folder(self, spec: JobSpec) -> Path:
        """Where the finished job lives (whether or not it exists yet)."""
        return self.jobs_dir / spec.name

    def has(self, spec: JobSpec) -> bool:
        """Whether the store holds `spec`'s finished result."""
        return (self.folder(spec) / JOB_FILE).is_file()

    def load(self, spec: JobSpec) -> JobRecord:
        """The finished record of `spec`, with absolute paths and `spec`'s label as its variant."""
        folder = self.folder(spec)
        path = folder / JOB_FILE
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise OmniqError(f"cannot read {path}: {exc}") from exc
        check_format_version(data, STORE_FORMAT_VERSION, path)
        if data.get("identity") != json.loads(json.dumps(spec.identity())):  # as JSON: tuples read as lists
            raise OmniqError(f"{path} holds another job than its name says; move it out of the store")
        record = JobRecord.from_dict(data["record"])
        record = _map_paths(record, lambda p: _absolute(p, folder))
        return replace(record, variant="oracle" if spec.kind == "oracle" else spec.label)

    def new_work_folder(self, spec: JobSpec) -> Path:
        """An empty private folder to compute `spec` in (see `commit`)."""
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / STORE_MARKER).touch()
        work = self.tmp_dir / f"{spec.name}.{os.getpid()}"
        if work.exists():
            shutil.rmtree(work)  # a killed run of this process id left it: ours to clear
        work.mkdir(parents=True)
        return work

    def commit(self, spec: JobSpec, work: Path, record: JobRecord) -> Path:
        """Write `record` into `work` and rename `work` to the job's folder in one step.

        If another worker finished the same job first, its result stays and `work` is removed."""
        final = self.folder(spec)
        relative = _map_paths(record, lambda p: _relative(p, work, final, self.root))
        data = {
            "format_version": STORE_FORMAT_VERSION,
            "identity": spec.identity(),
            "record": relative.to_dict(),
        }
        write_text(work / JOB_FILE, json.dumps(data, indent=1))
        final.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.rename(work, final)
        except OSError:
            if not self.has(spec):
                raise
            shutil.rmtree(work)
        (self.failed_dir / f"{spec.name}.json").unlink(missing_ok=True)
        return final

    def record_failure(self, spec: JobSpec, work: Path, reason: str) -> None:
        """Note that `spec` failed (kept out of the results, tried again on the next run)."""
        shutil.rmtree(work, ignore_errors=True)
        write_text(
            self.failed_dir / f"{spec.name}.json",
            json.dumps({"identity": spec.identity(), "label": spec.label, "reason": reason}, indent=1),
        )

    def failure(self, spec: JobSpec) -> str | None:
        """The reason `spec` failed on its last try, if it did."""
        path = self.failed_dir / f"{spec.name}.json"
        if not path.is_file():
            return None
        try:
            return str(json.loads(path.read_text())["reason"])
        except (OSError, ValueError, KeyError):
            return "unknown"

    def clear_own_temporaries(self) -> None:
        """Remove work folders that killed runs left in `tmp/` (only omniq writes there)."""
        if self.tmp_dir.is_dir():
            for folder in self.tmp_dir.iterdir():
                shutil.rmtree(folder, ignore_errors=True)
