"""The job record's physics backend: written, read back, and MuJoCo C's where an older record lacks it."""

from __future__ import annotations

from omniq.study.base.records import JobRecord


def test_a_record_says_its_backend_and_older_records_read_as_mujoco_c() -> None:
    warp = JobRecord("fuzzy", 3, [], backend="warp", device="cuda")
    data = warp.to_dict()
    assert (data["backend"], data["device"]) == ("warp", "cuda")
    assert JobRecord.from_dict(data) == warp
    older = {k: v for k, v in data.items() if k not in ("backend", "device")}
    assert (JobRecord.from_dict(older).backend, JobRecord.from_dict(older).device) == ("c", "cpu")
