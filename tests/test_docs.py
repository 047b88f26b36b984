"""The documentation site builds with warnings as errors (the docs extra; about 1 minute of CPU, 2-3.5 minutes
wall on 2 shared cores: BENCHMARKS.md, "Tests")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

for extra in ("sphinx", "myst_parser", "furo", "autodoc2"):
    pytest.importorskip(extra, reason=f"{extra} is not installed (pip install -e '.[docs]')")

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_site_builds_without_a_warning(tmp_path: Path) -> None:
    out = tmp_path / "html"
    run = [
        sys.executable,
        "-m",
        "sphinx",
        "-W",
        "--keep-going",
        "-q",
        "-b",
        "html",
        "-d",
        str(tmp_path / "doctrees"),
    ]
    done = subprocess.run([*run, str(REPO / "docs"), str(out)], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-4000:]
    index = (out / "index.html").read_text()
    assert "getting-started.html" in index and "findings/index.html" in index
    silences = (out / "findings/paper-silences.html").read_text()  # its results are not shipped
    assert "Not regenerated" in silences
    resolution = (out / "findings/resolution.html").read_text()  # generated from findings/factorial/
    assert "Not regenerated" not in resolution and "factorial_measures.png" in resolution
    assert "Not regenerated" not in (out / "findings/seeds-30.html").read_text()  # generated from findings/
    robot = (out / "robot.html").read_text()
    assert "effective rolling radius" in robot  # models/README.md, included
    api = (out / "_api/omniq/omniq.study.report.findings.html").read_text()
    assert "Finding" in api and "regenerate" in api  # from the docstrings
    assert (out / "_api/omniq/omniq.gym.html").exists()  # the optional extras' modules too
