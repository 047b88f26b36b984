"""experiments/cleanrl_dqn.py trains on omniq/TargetReaching-v1 and prints the study's scores (torch only
where installed: it is in no extra CI installs)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("torch")

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "cleanrl_dqn.py"


def test_300_steps_train_and_print_the_study_scores() -> None:
    # its own process: torch never meets a process that rendered (design notes: EGL and triton)
    args = ["--total-timesteps", "300", "--learning-starts", "100", "--target-network-frequency", "50"]
    out = subprocess.run(
        [sys.executable, str(SCRIPT), *args, "--quick-eval"],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.splitlines()
    assert any(line.startswith("trained 300 steps in ") for line in lines)
    (scores,) = [line for line in lines if line.startswith("test sets: normalised IQM ")]
    assert "complete runs" in scores and "SCT per set [" in scores and scores.count(",") >= 6  # 4 sets
