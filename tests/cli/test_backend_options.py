"""--backend and --device on drive, bench, train, evaluate, reproduce, sweep and tune: what cannot run
here is refused in one line, exit 2, before any work; omniq runs without the warp extra; a command's
backend is its own; a study's Warp jobs are listed as such, under keys of their own."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from omniq.cli import main
from omniq.cli.study import WARP_ESTIMATE
from omniq.sim import backends
from omniq.sim.backends import Backend
from omniq.sim.driving import CHECK_DRIVES, check_drive_displacements, check_drives_together
from omniq.sim.physics import OmniPhysics

SRC = str(Path(__file__).resolve().parents[2] / "src")
COMMANDS = {
    "drive": ["drive", "--seconds", "0.1"],
    "bench": ["bench", "--worlds", "1"],
    "train": ["train", "--method", "conventional", "--episodes", "1", "--continuation", "0", "--quiet"],
    "evaluate": ["evaluate", "oracle", "--test-set", "1", "--quiet"],
    "reproduce": ["reproduce", "--quick", "--out", "study"],
    "sweep": ["sweep", "sweep.json", "--out", "sweep"],  # (no spec file: the refusal comes first)
    "tune": ["tune", "tune.json", "--out", "tune"],
}


def run(argv: list[str]) -> int:
    """`omniq ARGV` in this process: its exit code, returned or raised."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.fixture
def no_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Runs in an empty folder with no robot loadable: a command that got past its checks fails
    differently (and leaves files behind), so the refusal is seen to come first."""
    monkeypatch.chdir(tmp_path)

    def no_load(*args: object, **kwargs: object) -> None:
        raise AssertionError("a robot was loaded before the backend was refused")

    monkeypatch.setattr(OmniPhysics, "load", no_load)
    return tmp_path


def _refused(argv: list[str], out: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """The one line a refused command printed (after checking exit 2, empty stdout, no files)."""
    code = run([*argv, "--out", str(out / "policy")] if argv[0] == "train" else argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and captured.out == "", (code, captured)
    assert list(out.iterdir()) == []
    return lines[0]


@pytest.mark.parametrize("command", COMMANDS)
def test_cuda_with_the_c_backend_is_refused(command, no_work, capsys) -> None:
    for extra in (["--device", "cuda"], ["--backend", "c", "--device", "cuda"]):
        line = _refused(COMMANDS[command] + extra, no_work, capsys)
        assert "--device cuda needs --backend warp" in line


@pytest.mark.parametrize("command", COMMANDS)
def test_warp_without_the_extra_is_refused_naming_it(command, no_work, capsys, monkeypatch) -> None:
    monkeypatch.setattr(backends, "warp_installed", lambda: False)
    for extra in (["--backend", "warp"], ["--backend", "warp", "--device", "cuda"]):
        line = _refused(COMMANDS[command] + extra, no_work, capsys)
        assert "warp extra" in line and 'pip install "omniq[warp]"' in line


@pytest.mark.parametrize("command", COMMANDS)
def test_cuda_without_a_gpu_is_refused(command, no_work, capsys, monkeypatch) -> None:
    monkeypatch.setattr(backends, "warp_installed", lambda: True)
    monkeypatch.setattr(backends, "cuda_devices", lambda: 0)
    line = _refused(COMMANDS[command] + ["--backend", "warp", "--device", "cuda"], no_work, capsys)
    assert "no CUDA GPU" in line


def test_bad_backend_and_device_names_are_usage_errors(no_work, capsys) -> None:
    for extra in (["--backend", "mjx"], ["--device", "tpu"]):
        assert run(["drive", *extra]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_each_command_selects_its_own_backend_and_gives_the_callers_back(monkeypatch) -> None:
    """A command without --backend runs on MuJoCo C whatever the process had selected, and leaves that
    selection as it found it (a library user's `omniq.cli.main` changes nothing of theirs)."""
    monkeypatch.setattr(backends, "warp_installed", lambda: True)
    taken: list[Backend] = []
    use = OmniPhysics.use_backend
    monkeypatch.setattr(OmniPhysics, "use_backend", lambda self, b: (taken.append(b), use(self, b))[1])
    backends.select(Backend("warp"))
    try:
        assert run(["drive", "--seconds", "0.1", "--no-log", "--json"]) == 0
        assert taken and set(taken) == {Backend()}  # every robot of the command on MuJoCo C
        assert backends.selected() == Backend("warp")  # the caller's, back
        assert run(["drive", "--backend", "mjx"]) == 2  # refused: the caller's still
        assert backends.selected() == Backend("warp")
    finally:
        backends.select(Backend())


def test_omniq_runs_without_warp(tmp_path) -> None:
    """With warp and mujoco_warp unimportable: a drive runs, and --backend warp names the extra."""
    script = (
        "import sys; sys.modules['warp'] = sys.modules['mujoco_warp'] = None\n"
        "from omniq.cli import main\n"
        "code = main(['drive', '--seconds', '0.1', '--no-log', '--json'])\n"
        "assert 'warp' not in [m.split('.')[0] for m in sys.modules if sys.modules[m] is not None], 'imported'\n"
        "sys.exit(code * 10 + main(['drive', '--backend', 'warp', '--no-log']))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": SRC},
    )
    assert done.returncode == 2, done.stderr  # the drive 0, the refusal 2
    assert '"displacement"' in done.stdout
    assert done.stderr.strip().splitlines() == [
        "omniq: error: --backend warp needs the warp extra (mujoco-warp and warp-lang), which is not "
        'installed: pip install "omniq[warp]"'
    ]


def test_check_drives_together_are_drive_plans_bits_on_mujoco_c() -> None:
    """One world a check drive in one batch steps exactly what `drive_plan` steps (the Warp tests
    compare Warp's batch with MuJoCo C's drives through it)."""
    together = check_drives_together([OmniPhysics.load() for _ in CHECK_DRIVES])
    alone = check_drive_displacements(OmniPhysics.load())
    assert list(together) == list(alone)
    for name in alone:
        np.testing.assert_array_equal(together[name], alone[name], err_msg=name)


def test_bench_with_a_backend_prints_world_steps_per_second(capsys) -> None:
    assert run(["bench", "--backend", "c", "--worlds", "1,2", "--json"]) == 0
    rates = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(r["backend"], r["worlds"], r["steps"]) for r in rates] == [("c", 1, 250), ("c", 2, 250)]
    for r in rates:
        assert r["world_steps_per_s"] == pytest.approx(r["worlds"] * r["steps"] / r["seconds"])


def test_bench_refuses_cost_with_a_backend(no_work, capsys) -> None:
    line = _refused(["bench", "--backend", "c", "--cost", "batch"], no_work, capsys)
    assert "--cost measures MuJoCo C's trainings" in line


@pytest.fixture
def warp_here(monkeypatch: pytest.MonkeyPatch) -> None:
    """The warp extra taken as installed, the backend a command selects undone after the test (no later
    test of this process loads a robot onto Warp), and the dry run's cost estimate at a made-up rate."""
    import omniq.cli.study

    monkeypatch.setattr(backends, "warp_installed", lambda: True)
    monkeypatch.setattr(backends, "_SELECTED", [Backend()])  # what the commands select, undone after
    monkeypatch.setattr(omniq.cli.study, "_bare_rate", lambda model: 10_000.0)


def _dry_run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> list[str]:
    assert run([*argv, "--dry-run"]) == 0
    return capsys.readouterr().out.splitlines()


def test_a_studys_warp_jobs_are_listed_with_their_backend_under_other_keys(
    tmp_path, capsys, warp_here
) -> None:
    argv = ["reproduce", "--quick", "--seeds", "1", "--out", str(tmp_path / "out")]
    rows = {"c": _dry_run(argv, capsys), "warp (cpu)": _dry_run([*argv, "--backend", "warp"], capsys)}
    jobs = {}
    for backend, lines in rows.items():
        listed = [line.split() for line in lines if "-seed" in line or line.startswith("oracle-")]
        assert len(listed) == 6 and {" ".join(row[3:]) for row in listed} == {backend}, lines
        jobs[backend] = {row[0] for row in listed}
    assert not jobs["c"] & jobs["warp (cpu)"]
    assert {name.rsplit("-", 1)[0] for name in jobs["c"]} == {n.rsplit("-", 1)[0] for n in jobs["warp (cpu)"]}
    assert not (tmp_path / "out").exists()


def test_sweep_and_tune_jobs_take_the_backend(tmp_path, capsys, warp_here) -> None:
    sweep = tmp_path / "sweep.json"
    sweep.write_text(json.dumps({"methods": ["conventional"], "seeds": 1, "test_sets": ["Test1"]}))
    tune = tmp_path / "tune.json"
    spec = {"methods": ["fuzzy"], "seeds": 3, "space": {"learning_rate": [0.3]}, "validation_sets": 1}
    tune.write_text(json.dumps(spec))
    for command, spec_file in (("sweep", sweep), ("tune", tune)):
        argv = [command, str(spec_file), "--out", str(tmp_path / command)]
        plain, warp = _dry_run(argv, capsys), _dry_run([*argv, "--backend", "warp"], capsys)
        assert any("warp (cpu)" in line for line in warp) and not any("warp" in line for line in plain)
        assert warp[-1] == WARP_ESTIMATE  # the estimate's rate is MuJoCo C's, and says so
        keyed = [[line for line in lines if re.search(r"[0-9a-f]{16}", line)] for lines in (plain, warp)]
        assert len(keyed[0]) == len(keyed[1]) == 2 and not set(keyed[0]) & set(keyed[1])  # other keys


def test_a_study_on_a_gpu_defaults_to_one_worker() -> None:
    """--device cuda: one worker (one CUDA context) unless --workers says otherwise; on the CPU the
    CPU count."""
    import argparse

    from omniq.cli.study import default_workers

    def args(**given) -> argparse.Namespace:
        return argparse.Namespace(**{"workers": None, "backend": None, "device": None, **given})

    assert default_workers(args(backend="warp", device="cuda")) == 1
    assert default_workers(args(backend="warp", device="cuda", workers=3)) == 3
    assert default_workers(args(backend="warp", device="cpu")) == (os.cpu_count() or 1)
    assert default_workers(args()) == (os.cpu_count() or 1)
    assert default_workers(args(workers=5)) == 5
