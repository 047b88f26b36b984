"""Faults and bad outputs (issue 12): each row is the bad input itself, run through the omniq command;
each ends in one line on stderr and exit 2 (or as the row says), and destroys nothing."""

from __future__ import annotations

import contextlib
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from omniq.cli import main
from omniq.files import OUTPUT_MARKER, replace_dir
from omniq.study.reproduce import STUDY_OUTPUT
from omniq.task.training import POLICY_FORMAT_VERSION

TRAIN = ["train", "--method", "conventional", "--episodes", "1", "--continuation", "0", "--no-log", "--quiet"]
SRC = str(Path(__file__).resolve().parents[2] / "src")
MODEL = Path(__file__).resolve().parents[2] / "models" / "omni_robot.xml"


def omniq(*args: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    full = {**os.environ, "PYTHONPATH": SRC, **(env or {})}
    kw.setdefault("capture_output", "stdout" not in kw)
    return subprocess.run([sys.executable, "-m", "omniq", *args], text=True, timeout=180, env=full, **kw)


def run(args: list[str]) -> int:
    """`omniq ARGS` in this process: its exit code, whether returned or raised (argparse's usage errors)."""
    try:
        return main(args)
    except SystemExit as exc:
        return int(exc.code)


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def setup_thesis(tmp: Path) -> str:
    (tmp / "thesis").mkdir()
    (tmp / "thesis" / "ch1.tex").write_text("years of work")
    return str(tmp / "thesis")


def setup_file(tmp: Path) -> str:
    (tmp / "afile").write_text("not a folder")
    return str(tmp / "afile")


def bad_model(tmp: Path, old: str, new: str, *, regex: bool = False) -> str:
    """The shipped MJCF with `old` (a regular expression with `regex`) replaced by `new`."""
    text = MODEL.read_text()
    changed = re.sub(old, new, text, flags=re.S) if regex else text.replace(old, new)
    assert changed != text
    (tmp / "bad.xml").write_text(changed)
    return str(tmp / "bad.xml")


def targets_file(tmp: Path, data: object) -> str:
    (tmp / "t.json").write_text(data if isinstance(data, str) else json.dumps(data))
    return str(tmp / "t.json")


_POLICY: dict[str, Path] = {}


def policy(tmp: Path, edit=None) -> str:
    """A copy of one small trained policy (trained once per session), `edit`ed: edit(meta, q) -> q."""
    if "p" not in _POLICY:
        out = Path(os.environ.get("PYTEST_TMP", "/tmp")) / f"omniq-faults-policy-{os.getpid()}"
        shutil.rmtree(out, ignore_errors=True)
        assert omniq(*TRAIN, "--out", str(out)).returncode == 0
        _POLICY["p"] = out
    shutil.copytree(_POLICY["p"], tmp / "pol")
    if edit is not None:
        import numpy as np

        meta = json.loads((tmp / "pol" / "policy.json").read_text())
        q = edit(meta, np.load(tmp / "pol" / "q_table.npz")["q"])
        (tmp / "pol" / "policy.json").write_text(json.dumps(meta))
        np.savez(tmp / "pol" / "q_table.npz", q=q)
    return str(tmp / "pol")


def _nan_q(meta: dict, q):
    q[0, :3] = float("nan")
    return q


def _string_field(meta: dict, q):
    meta["config"]["n_distance"] = "2"
    return q


def nested(depth: int) -> str:
    return "[" * depth + "]" * depth


EVAL = ["evaluate", "oracle", "--no-log", "--targets"]


# (case, argv built from tmp_path, expected text in the one line); every row exits 2 before any work.
ROWS = [
    (
        "reproduce wipes a foreign folder",
        lambda t: ["reproduce", "--quick", "--out", setup_thesis(t)],
        "it holds ch1.tex, not part of a study output",
    ),
    ("reproduce --out a file", lambda t: ["reproduce", "--quick", "--out", setup_file(t)], "is a file"),
    ("reproduce --out .", lambda t: ["reproduce", "--quick", "--out", "."], "working folder"),
    ("reproduce --out ..", lambda t: ["reproduce", "--quick", "--out", ".."], "working folder"),
    ("train --out a file", lambda t: [*TRAIN, "--out", setup_file(t)], "is a file"),
    (
        "train --out a foreign folder",
        lambda t: [*TRAIN, "--out", setup_thesis(t)],
        "it holds ch1.tex, not part of a policy folder",
    ),
    ("train --out under /proc", lambda t: [*TRAIN, "--out", "/proc/omniq/p"], "cannot write"),
    (
        "drive --logdir a file",
        lambda t: ["drive", "--seconds", "0.2", "--logdir", setup_file(t)],
        "is a file",
    ),
    (
        "evaluate --logdir under a file",
        lambda t: ["evaluate", "oracle", "--logdir", setup_file(t) + "/logs"],
        "is a file",
    ),
    (
        "train --logdir under /proc",
        lambda t: ["train", "--method", "fuzzy", "--out", str(t / "p"), "--logdir", "/proc/x"],
        "cannot write",
    ),
    ("replay --plot a folder", lambda t: ["replay", "x.mcap", "--plot", str(t)], "is a folder"),
    (
        "replay --video under a file",
        lambda t: ["replay", "x.mcap", "--video", setup_file(t) + "/v.mp4"],
        "is a file",
    ),
    (
        "snapshot --out under /proc",
        lambda t: ["snapshot", "--out", "/proc/x.png"],
        "cannot write /proc/x.png",
    ),
    ("logs recover into a folder", lambda t: ["logs", "recover", "x.mcap", str(t)], "is a folder"),
    ("logs info on a folder", lambda t: ["logs", "info", str(t)], "it is a folder"),
    # -- the model: what omniq needs, gravity that points down
    (
        "model without the target",
        lambda t: [
            "evaluate",
            "oracle",
            "--no-log",
            "--model",
            bad_model(t, r'<body name="target".*?</body>', "", regex=True),
        ],
        "the model has no mocap body named 'target'",
    ),
    (
        "model without a wheel actuator",
        lambda t: [
            *TRAIN,
            "--out",
            str(t / "p"),
            "--model",
            bad_model(t, '<velocity name="wheel_3"', '<velocity name="w3"'),
        ],
        "no wheel actuator named 'wheel_3'",
    ),
    (
        "model without the chassis",
        lambda t: ["drive", "--no-log", "--model", bad_model(t, '<body name="base"', '<body name="chassis"')],
        "no body named 'base'",
    ),
    (
        "gravity pointing up",
        lambda t: [
            "drive",
            "--no-log",
            "--model",
            bad_model(t, "<option timestep", '<option gravity="0 0 9.81" timestep'),
        ],
        "gravity (0 0 9.81) m/s^2 does not point down",
    ),
    (
        "timestep 0",
        lambda t: ["drive", "--no-log", "--model", bad_model(t, 'timestep="0.004"', 'timestep="0"')],
        "the model's timestep must be positive, got 0",
    ),
    # -- bounds of the numeric options
    ("drive --seconds 0", lambda t: ["drive", "--seconds", "0"], "--seconds: must lie in (0, 600]"),
    ("drive --seconds 1e9", lambda t: ["drive", "--seconds", "1e9"], "--seconds: must lie in (0, 600]"),
    ("drive --vx inf", lambda t: ["drive", "--vx", "inf"], "--vx: must be finite"),
    ("replay --fps 1000", lambda t: ["replay", "x.mcap", "--plot", "p.png", "--fps", "1000"], "[1, 240]"),
    (
        "replay --speed 0.001",
        lambda t: ["replay", "x.mcap", "--plot", "p.png", "--speed", "1e-3"],
        "[0.01, 100]",
    ),
    ("snapshot --width 100000", lambda t: ["snapshot", "--out", "x.png", "--width", "100000"], "[16, 4096]"),
    ("train --episodes 10**7", lambda t: [*TRAIN, "--out", "p", "--episodes", "10000000"], "[1, 100000]"),
    ("train --continuation -1", lambda t: [*TRAIN, "--out", "p", "--continuation", "-1"], "[0, 100000]"),
    ("reproduce --seeds 1000", lambda t: ["reproduce", "--seeds", "1000"], "--seeds: must lie in [1, 100]"),
    ("reproduce --workers 10**6", lambda t: ["reproduce", "--workers", "1000000"], "[1, 256]"),
    ("reproduce --worlds 0", lambda t: ["reproduce", "--worlds", "0"], "--worlds: must lie in [1, 256]"),
    ("sweep --worlds -1", lambda t: ["sweep", "s.json", "--worlds", "-1"], "--worlds: must lie in [1, 256]"),
    ("tune --worlds 0", lambda t: ["tune", "t.json", "--worlds", "0"], "--worlds: must lie in [1, 256]"),
    ("reproduce --generated-sets 17", lambda t: ["reproduce", "--generated-sets", "17"], "[0, 16]"),
    (
        "reproduce --target-time-limit 0",
        lambda t: ["reproduce", "--target-time-limit", "0"],
        "--target-time-limit: must lie in (0, 3600]",
    ),
    (
        "reproduce --long-target-time-limit nan",
        lambda t: ["reproduce", "--long-target-time-limit", "nan"],
        "--long-target-time-limit: must",
    ),
    # -- malformed inputs, named
    (
        "targets file of 1001 targets",
        lambda t: [*EVAL, targets_file(t, {"targets": [[1, 0]] * 1001})],
        "1001 targets, more than 1000",
    ),
    (
        "targets file with targets and sets",
        lambda t: [*EVAL, targets_file(t, {"targets": [[1, 0]], "sets": []})],
        "ambiguous: both sets and targets",
    ),
    (
        "a boolean coordinate",
        lambda t: [*EVAL, targets_file(t, {"targets": [[1, 0], [True, 0]]})],
        "target 2: x must be a number, got True",
    ),
    (
        "a string coordinate",
        lambda t: [*EVAL, targets_file(t, {"sets": [{"name": "a", "targets": [[1, "0"]]}]})],
        "set 1: targets: target 1: y must be a number, got '0'",
    ),
    ("targets nested 100000 deep", lambda t: [*EVAL, targets_file(t, nested(100_000))], "too deeply nested"),
    (
        "plan nested 100000 deep",
        lambda t: ["drive", "--no-log", "--plan", targets_file(t, nested(100_000))],
        "too deeply nested",
    ),
    (
        "Q table with NaN",
        lambda t: ["evaluate", policy(t, _nan_q), "--no-log"],
        "q_table.npz: Q table holds 3 non-finite values",
    ),
    (
        "policy.json field of the wrong type",
        lambda t: ["evaluate", policy(t, _string_field), "--no-log"],
        "policy.json: config.n_distance must be a whole number, got '2'",
    ),
]


@pytest.mark.parametrize("case, argv, message", ROWS, ids=[r[0] for r in ROWS])
def test_refused_before_work(case, argv, message, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    args = argv(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert run(args) == 2
    assert message in one_line(capsys.readouterr().err)
    assert (
        sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    )  # nothing written, nothing lost


def test_replacing_an_omniq_output_swaps_it(tmp_path) -> None:
    final, new = tmp_path / "results", tmp_path / "new"
    final.mkdir()
    (final / "results.json").write_text("{}")
    (final / "report.md").write_text("old")  # an output from before the marker
    new.mkdir()
    (new / "report.md").write_text("new")
    replace_dir(new, final, STUDY_OUTPUT)
    assert (final / "report.md").read_text() == "new" and (final / OUTPUT_MARKER).is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]  # the old one is gone, nothing aside


def test_policy_is_written_as_a_pair_and_versioned(tmp_path, capsys) -> None:
    out = tmp_path / "p"
    assert main([*TRAIN, "--seed", "1", "--out", str(out)]) == 0
    assert main([*TRAIN, "--seed", "2", "--out", str(out)]) == 0  # replaces its own output whole
    meta = json.loads((out / "policy.json").read_text())
    assert (
        meta["seed"] == 2
        and meta["format_version"] == POLICY_FORMAT_VERSION
        and (out / OUTPUT_MARKER).is_file()
    )
    assert oct((out / "q_table.npz").stat().st_mode & 0o777) == oct(0o666 & ~_umask())
    assert [p.name for p in tmp_path.iterdir() if p.name != ".p.lock"] == ["p"]  # no temp folder left
    meta["format_version"] = 99
    (out / "policy.json").write_text(json.dumps(meta))
    capsys.readouterr()
    assert main(["evaluate", str(out), "--test-set", "1", "--no-log"]) == 2
    assert "newer than this omniq reads" in one_line(capsys.readouterr().err)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.slow
def test_full_disk_is_one_line_and_leaves_no_half_pair(tmp_path) -> None:
    limit = 512  # bytes per file: neither the Q table nor policy.json fits
    out = omniq(
        *TRAIN, "--out", str(tmp_path / "p"),
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)),
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert "File too large" in one_line(out.stderr)
    assert not (tmp_path / "p").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.slow
def test_full_disk_during_a_video_is_one_line_and_leaves_no_video(tmp_path) -> None:
    drive = omniq("drive", "--seconds", "1", "--logdir", str(tmp_path / "logs"))
    assert drive.returncode == 0, drive.stderr
    (log,) = tmp_path.glob("logs/drive-*/drive.mcap")
    limit = 20_000  # bytes per file: the video does not fit, ffmpeg itself says nothing
    out = omniq(
        "replay", str(log), "--video", str(tmp_path / "v.mp4"), "--quiet",
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)),
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert "cannot write the video" in one_line(out.stderr) and "is the disk full?" in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["logs"]  # no video, no temporary file


@pytest.mark.slow
def test_broken_pipe_is_quiet() -> None:
    read, write = os.pipe()
    os.close(read)  # the reader is gone before omniq writes (as `omniq ... | head` after head exits)
    try:
        out = omniq("drive", "--seconds", "0.1", "--no-log", stdout=write, stderr=subprocess.PIPE)
    finally:
        os.close(write)
    assert out.returncode == 141 and out.stderr == ""


@pytest.mark.slow
def test_traceback_only_with_omniq_debug(tmp_path) -> None:
    plain = omniq("logs", "info", str(tmp_path))
    assert plain.returncode == 2 and "Traceback" not in plain.stderr
    debug = omniq("logs", "info", str(tmp_path), env={"OMNIQ_DEBUG": "1"})
    assert "Traceback" in debug.stderr


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["glx", "osmesa"])
def test_commands_that_do_not_render_ignore_mujoco_gl(backend) -> None:
    env = {"MUJOCO_GL": backend}
    assert omniq("--help", env=env).returncode == 0
    drive = omniq("drive", "--seconds", "0.2", "--no-log", env=env)
    assert drive.returncode == 0, drive.stderr
    snap = omniq("snapshot", "--out", "/tmp/omniq-never.png", env=env)
    assert snap.returncode == 2 and "apt-get install libegl1" in one_line(snap.stderr)


def test_recover_keeps_every_intact_chunk(tmp_path, capsys) -> None:
    sys.path.insert(0, str(Path(__file__).parents[1] / "logs"))
    from test_mcaplog import _chunks, _messages, simulate_log

    run = simulate_log(tmp_path / "episode.mcap", seconds=3.0)
    chunks = _chunks(run.path)
    assert len(chunks) >= 5
    bad = chunks[len(chunks) // 2]
    raw = bytearray(run.path.read_bytes())
    raw[bad.chunk_start_offset + bad.chunk_length // 2] ^= 0xFF
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(raw))
    want = [m for m in _messages(run.path) if not bad.message_start_time <= m[1] <= bad.message_end_time]
    fixed = tmp_path / "fixed.mcap"
    assert main(["logs", "recover", str(damaged), str(fixed)]) == 1
    err = one_line(capsys.readouterr().err)
    assert f"lost sim time {bad.message_start_time / 1e9:.3f}..{bad.message_end_time / 1e9:.3f} s" in err
    assert _messages(fixed) == want
    assert oct(fixed.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


UNSTABLE = r"physics unstable at t=\d+\.\d{3} s: "


def drive_with_timestep(tmp: Path, timestep: str) -> list[str]:
    """`omniq drive` for a second at 0.5 m/s on the shipped model with another physics timestep."""
    model = bad_model(tmp, 'timestep="0.004"', f'timestep="{timestep}"')
    return ["drive", "--vx", "0.5", "--seconds", "1", "--no-log", "--model", model]


# (case, argv built from tmp_path, the one line as a regular expression): models that go wrong while running.
PHYSICS_ROWS = [
    (
        "timestep 0.1: the robot takes off",
        lambda t: drive_with_timestep(t, "0.1"),
        UNSTABLE + r"the robot left the floor \(chassis 0\.\d\d m above its start\)",
    ),
    (
        "timestep 0.05: the chassis tips over",
        lambda t: drive_with_timestep(t, "0.05"),
        UNSTABLE + r"chassis tilted \d+ deg \(more than 30\)",
    ),
    (
        "evaluate on a tipping model",
        lambda t: [
            *EVAL[:-1],
            "--quiet",
            "--test-set",
            "1",
            "--model",
            bad_model(t, 'timestep="0.004"', 'timestep="0.05"'),
        ],
        UNSTABLE + "chassis tilted",
    ),
    (
        "train where MuJoCo diverges",
        lambda t: [
            *TRAIN,
            "--out",
            str(t / "p"),
            "--model",
            bad_model(t, "<option ", '<option gravity="0 0 -1e12" '),
        ],
        UNSTABLE + "MuJoCo: Physics state is invalid. Warning.s. raised: mjWARN_BADQACC",
    ),
]


@pytest.mark.slow
@pytest.mark.parametrize("case, argv, pattern", PHYSICS_ROWS, ids=[r[0] for r in PHYSICS_ROWS])
def test_unstable_physics_is_one_line_with_the_time(case, argv, pattern, tmp_path) -> None:
    out = omniq(*argv(tmp_path), cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert re.fullmatch("omniq: error: " + pattern + ".*", one_line(out.stderr)), out.stderr
    assert not (tmp_path / "p").exists()


@pytest.mark.slow
def test_too_many_video_frames_are_refused_before_rendering(tmp_path) -> None:
    drive = omniq("drive", "--seconds", "4", "--logdir", str(tmp_path), "--json")
    assert drive.returncode == 0, drive.stderr
    (log,) = tmp_path.glob("drive-*/drive.mcap")
    video = tmp_path / "v.mp4"
    out = omniq("replay", str(log), "--video", str(video), "--fps", "240", "--speed", "0.01")
    assert out.returncode == 2 and "more than 100000: lower the fps" in one_line(out.stderr)
    assert not video.exists()


def _wait_for(predicate, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


@pytest.mark.slow
def test_ctrl_c_in_training_leaves_no_half_written_output(tmp_path) -> None:
    logs = tmp_path / "logs"
    argv = ["train", "--method", "fuzzy", "--episodes", "500", "--quiet", "--out", str(tmp_path / "p")]
    argv += ["--logdir", str(logs)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "omniq", *argv],
        env={**os.environ, "PYTHONPATH": SRC},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for(lambda: any(logs.rglob("*.mcap")))  # training has begun
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and one_line(err) == "omniq: interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".p.lock", "logs"]  # no policy, no temp folder


@pytest.mark.slow
def test_killed_drive_leaves_a_log_that_recovers(tmp_path) -> None:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "omniq",
            "drive",
            "--vx",
            "0.3",
            "--seconds",
            "120",
            "--logdir",
            str(tmp_path),
        ],
        env={**os.environ, "PYTHONPATH": SRC},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    _wait_for(lambda: any(p.stat().st_size > 200_000 for p in tmp_path.rglob("*.mcap")))  # chunks on disk
    proc.kill()
    proc.wait(timeout=30)
    (log,) = tmp_path.rglob("drive.mcap")
    fixed = tmp_path / "fixed.mcap"
    out = omniq("logs", "recover", str(log), str(fixed))
    assert out.returncode in (0, 1), out.stderr
    assert int(out.stdout.split()[1]) > 100 and fixed.is_file()
    info = omniq("logs", "info", str(fixed))
    assert info.returncode == 0 and "/state" in info.stdout


# -- signals (issue 23): one line of ours, exit 130 or 143, no traceback, no process names, no leak ------
TINY_SWEEP = {
    "methods": ["conventional"],
    "seeds": 1,
    "test_sets": ["Test1"],
    "fixed": {"max_episodes": 2, "continuation_episodes": 0, "target_time_limit": 2.0},
}


def _direct_children(pid: int) -> set[int]:
    """The live children of `pid` (not their own children)."""
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            found |= {int(k) for k in (task / "children").read_text().split()}
    return found


def _children(pid: int) -> set[int]:
    """Every live descendant of `pid`."""
    found: set[int] = set()
    todo = [pid]
    while todo:
        kids = _direct_children(todo.pop())
        todo += sorted(kids - found)
        found |= kids
    return found


def _workers(pid: int) -> set[int]:
    """The spawned multiprocessing workers among the children of `pid` (the resource tracker aside).

    Children only: a worker's own child (the `git` of provenance) shows the worker's command line
    between fork and exec, which under load is long enough to be counted as a worker.
    """
    workers = set()
    for child in _direct_children(pid):
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmdline and b"resource_tracker" not in cmdline:
            workers.add(child)
    return workers


def _start(argv: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "omniq", *argv],
        env={**os.environ, "PYTHONPATH": SRC},
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: a terminal's Ctrl-C reaches every process in it
    )


def _ended_cleanly(proc: subprocess.Popen, code: int, line: str) -> None:
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert one_line(err) == line  # no traceback, no process names, no leaked-semaphore warning
    _wait_for(lambda: not _children(proc.pid), 10)


@pytest.mark.slow
def test_ctrl_c_while_sweep_workers_start_is_one_line(tmp_path) -> None:
    (tmp_path / "spec.json").write_text(json.dumps(TINY_SWEEP))
    proc = _start(["sweep", "spec.json", "--out", "out", "--workers", "2", "--no-log", "--quiet"], tmp_path)
    _wait_for(lambda: len(_workers(proc.pid)) == 2)
    time.sleep(0.5)  # the pool is started, its workers still import (mujoco, mink, dm_control: seconds)
    os.killpg(proc.pid, signal.SIGINT)
    _ended_cleanly(proc, 130, "omniq: interrupted")


@pytest.mark.slow
def test_sigterm_of_a_study_is_one_line(tmp_path) -> None:
    proc = _start(["reproduce", "--quick", "--out", "out", "--workers", "2", "--no-log", "--quiet"], tmp_path)
    _wait_for(lambda: any((tmp_path / "out" / "store" / "tmp").glob("*")))  # jobs are being computed
    proc.send_signal(signal.SIGTERM)
    _ended_cleanly(proc, 143, "omniq: terminated")
    assert not (tmp_path / "out" / "results.json").exists()


@pytest.mark.slow
def test_sigterm_of_training_is_one_line_and_leaves_no_policy(tmp_path) -> None:
    argv = ["train", "--method", "fuzzy", "--episodes", "500", "--quiet", "--out", "p", "--logdir", "logs"]
    proc = _start(argv, tmp_path)
    _wait_for(lambda: any((tmp_path / "logs").rglob("*.mcap")))
    proc.send_signal(signal.SIGTERM)
    _ended_cleanly(proc, 143, "omniq: terminated")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".p.lock", "logs"]


@pytest.mark.slow
def test_local_engine_starts_no_more_workers_than_jobs(tmp_path) -> None:
    (tmp_path / "spec.json").write_text(json.dumps(TINY_SWEEP))  # 2 jobs: one policy, the oracle
    proc = _start(["sweep", "spec.json", "--out", "out", "--workers", "8", "--no-log", "--quiet"], tmp_path)
    most = 0
    while proc.poll() is None:
        most = max(most, len(_workers(proc.pid)))
        time.sleep(0.05)
    _, err = proc.communicate()
    assert proc.returncode == 0, err
    assert most == 2
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["engine"]["workers"] == 2
