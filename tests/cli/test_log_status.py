"""Issue 33, honest log status: a log an exception in the policy or the physics cut short says so in
`logs info` (the reason, never "None"), `smoothness` refuses it unless --partial, and a log whose
writer was killed names what is missing instead of "TRUNCATED (None)"."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from test_bad_input import bad_model, one_line, run

from omniq.logs import describe
from omniq.logs.writer import EpisodeLogWriter
from omniq.sim.physics import OmniPhysics
from omniq.task.evaluation import TestSet as SetOfTargets

FAR = [SetOfTargets("A", ((1.5, 0.0),))]  # beyond the goal radius: some steps before it is reached


def _status(log) -> str:
    (line,) = [line for line in describe(log).splitlines() if line.startswith("status:")]
    assert "None" not in line
    return line


def _policy(fail_at: int, output):
    calls = []

    def policy(observation):
        calls.append(1)
        if len(calls) < fail_at:
            return np.zeros(3)
        if isinstance(output, Exception):
            raise output
        return output

    return policy


POLICIES = [
    ("the policy raises", RuntimeError("my policy broke"), "RuntimeError: my policy broke"),
    ("the policy gives NaN", [float("nan"), 0.0, 0.0], "the policy's action at step 4 must give 3 finite"),
]


@pytest.mark.parametrize("case, output, reason", POLICIES, ids=[r[0] for r in POLICIES])
def test_a_log_the_policy_cut_short_says_so(case, output, reason, tmp_path, capsys) -> None:
    import omniq

    pytest.importorskip("gymnasium")
    with pytest.raises(Exception, match="my policy broke|step 4"):
        omniq.evaluate_policy(_policy(4, output), test_sets=FAR, log_dir=tmp_path)
    (log,) = tmp_path.glob("evaluate-policy-*/A.mcap")
    status = _status(log)
    assert status.startswith("status: CUT SHORT at t=1.500 s (") and reason in status
    assert run(["smoothness", str(log)]) == 2
    line = one_line(capsys.readouterr().err)
    assert "the episode was cut short at t=1.500 s" in line and reason in line and "--partial" in line
    assert run(["smoothness", "--partial", str(log)]) == 0
    assert "cut short" in capsys.readouterr().err


def test_a_log_the_physics_cut_short_says_so(tmp_path, capsys) -> None:
    tipping = bad_model(tmp_path, 'timestep="0.004"', 'timestep="0.05"')
    argv = ["evaluate", "oracle", "--quiet", "--test-set", "1", "--model", tipping, "--logdir", str(tmp_path)]
    assert run(argv) == 2
    assert "physics unstable" in one_line(capsys.readouterr().err)
    (log,) = tmp_path.glob("evaluate-oracle-*/*.mcap")
    status = _status(log)
    assert status.startswith("status: CUT SHORT at t=") and "(physics unstable at t=" in status
    assert run(["smoothness", str(log)]) == 2


def test_a_drive_the_physics_cut_short_says_so(tmp_path, capsys) -> None:
    tipping = bad_model(tmp_path, 'timestep="0.004"', 'timestep="0.05"')
    assert run(["drive", "--vx", "0.5", "--seconds", "1", "--model", tipping, "--logdir", str(tmp_path)]) == 2
    capsys.readouterr()
    (log,) = tmp_path.glob("drive-*/drive.mcap")
    assert "(physics unstable at t=" in _status(log)


def test_a_complete_episode_reads_complete(tmp_path, capsys) -> None:
    assert run(["drive", "--vx", "0.3", "--seconds", "0.5", "--logdir", str(tmp_path)]) == 0
    capsys.readouterr()
    (log,) = tmp_path.glob("drive-*/drive.mcap")
    assert _status(log) == "status: complete (indexed)"


def test_a_log_whose_writer_was_killed_names_what_is_missing(tmp_path) -> None:
    physics = OmniPhysics.load()
    writer = EpisodeLogWriter(tmp_path / "live.mcap", physics.model.ptr, physics.model_xml(), {"method": "x"})
    writer.frame(physics.data.ptr)
    writer.flush()  # every record so far on disk, as when a training is killed between two chunks
    shutil.copy(tmp_path / "live.mcap", tmp_path / "killed.mcap")
    writer.close()
    status = _status(tmp_path / "killed.mcap")
    assert status.startswith("status: TRUNCATED (no footer after the last complete record: the writer was")
    assert "logs recover" in status
