"""A study on MuJoCo Warp, end to end through the command line: `omniq reproduce --backend warp
--device cpu`, its policy jobs trained in one lockstep batch of Warp worlds, its records saying
Warp, its keys other than the same study's on MuJoCo C, and a rerun that reuses them all.

Skipped without the warp extra; slow (Warp's CPU device steps tens to a hundred world-steps a second
here, and a process's first step loads MJWarp's kernels, about 60 s into an empty ~/.cache/warp), so
the study is as small as a study gets: two seeds of one method on Test1 for 4 control steps, every
target at most half a second, no generated sets, no second run, no logs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco_warp")  # the warp extra

pytestmark = pytest.mark.slow

SRC = str(Path(__file__).resolve().parents[2] / "src")
TINY = [
    *("reproduce", "--quick", "--variants", "main", "--only", "conventional", "--seeds", "2"),
    *("--generated-sets", "0", "--target-time-limit", "0.5", "--long-target-time-limit", "0.5"),
    *("--budget-steps", "4", "--no-log", "--workers", "1", "--worlds", "2", "--quiet"),
]


def omniq(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC}
    done = subprocess.run(
        [sys.executable, "-m", "omniq", *argv], capture_output=True, text=True, env=env, timeout=1200
    )
    assert done.returncode == 0, done.stderr
    return done


def test_a_tiny_study_on_warp_records_warp_under_keys_of_its_own(tmp_path) -> None:
    out = str(tmp_path / "out")
    omniq(*TINY, "--backend", "warp", "--device", "cpu", "--out", out)
    stored = {p.name: json.loads((p / "job.json").read_text()) for p in Path(out, "store", "jobs").iterdir()}
    assert len(stored) == 3  # two seeds and the oracle
    for name, job in stored.items():
        assert job["identity"]["backend"] == {"name": "warp", "device": "cpu"}, name
        assert (job["record"]["backend"], job["record"]["device"]) == ("warp", "cpu"), name
    results = json.loads(Path(out, "results.json").read_text())
    runs = results["study"]["runs"]
    assert [(r["backend"], r["device"], r["batch_size"]) for r in runs] == [("warp", "cpu", 2)] * 2
    assert results["study"]["config"]["backend"] == {"name": "warp", "device": "cpu"}
    plain = omniq(*TINY, "--out", out, "--dry-run").stdout  # the same study on MuJoCo C
    c_jobs = {line.split()[0] for line in plain.splitlines() if "-seed" in line or line.startswith("oracle-")}
    assert len(c_jobs) == 3 and not c_jobs & set(stored)
    assert {n.rsplit("-", 1)[0] for n in c_jobs} == {n.rsplit("-", 1)[0] for n in stored}
    again = omniq(*TINY, "--backend", "warp", "--out", out, "--json").stdout  # resumes: nothing to compute
    assert json.loads(again)["computed"] == 0 and json.loads(again)["reused"] == 3
