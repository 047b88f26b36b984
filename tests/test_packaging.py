"""A non-editable install carries the robot model: built as a wheel, run from another folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_ships_the_model_and_drives_from_elsewhere(tmp_path: Path) -> None:
    built = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp_path / "dist"),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert built.returncode == 0, built.stderr[-2000:]
    wheel = next((tmp_path / "dist").glob("omniq-*.whl"))
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as archive:
        assert "omniq/models/omni_robot.xml" in archive.namelist()
        archive.extractall(site)
    env = {k: v for k, v in os.environ.items() if k != "OMNIQ_MODEL"}
    env["PYTHONPATH"] = str(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = (
        "import json, omniq; from omniq.sim.model import model_path; "
        "print(json.dumps({'package': omniq.__file__, 'model': str(model_path())}))"
    )
    where = subprocess.run(
        [sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True, timeout=120
    )
    assert where.returncode == 0, where.stderr
    paths = json.loads(where.stdout)
    assert paths["package"].startswith(str(site)) and paths["model"].startswith(str(site))
    drove = subprocess.run(
        [sys.executable, "-m", "omniq", "drive", "--vx", "0.5", "--seconds", "1", "--no-log", "--json"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert drove.returncode == 0, drove.stderr
    assert json.loads(drove.stdout)["displacement"]["x"] > 0.3
