"""Faults and bad outputs (issue 12): each row is the bad input itself, run through the omniq command;
each ends in one line on stderr and exit 2 (or as the row says), and destroys nothing."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from omniq.cli import main
from omniq.files import OUTPUT_MARKER, replace_dir

TRAIN = ["train", "--method", "conventional", "--episodes", "1", "--continuation", "0", "--no-log", "--quiet"]
SRC = str(Path(__file__).resolve().parents[1] / "src")


def omniq(*args: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    full = {**os.environ, "PYTHONPATH": SRC, **(env or {})}
    kw.setdefault("capture_output", "stdout" not in kw)
    return subprocess.run([sys.executable, "-m", "omniq", *args], text=True, timeout=180, env=full, **kw)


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


# (case, argv built from tmp_path, expected text in the one line); every row exits 2 before any work.
ROWS = [
    (
        "reproduce wipes a foreign folder",
        lambda t: ["reproduce", "--quick", "--out", setup_thesis(t)],
        "not an omniq output",
    ),
    ("reproduce --out a file", lambda t: ["reproduce", "--quick", "--out", setup_file(t)], "is a file"),
    ("reproduce --out .", lambda t: ["reproduce", "--quick", "--out", "."], "working folder"),
    ("reproduce --out ..", lambda t: ["reproduce", "--quick", "--out", ".."], "working folder"),
    ("train --out a file", lambda t: [*TRAIN, "--out", setup_file(t)], "is a file"),
    ("train --out a foreign folder", lambda t: [*TRAIN, "--out", setup_thesis(t)], "not an omniq output"),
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
    ("OSError with its path", lambda t: ["logs", "info", str(t)], "Is a directory"),
]


@pytest.mark.parametrize("case, argv, message", ROWS, ids=[r[0] for r in ROWS])
def test_refused_before_work(case, argv, message, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    args = argv(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert main(args) == 2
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
    replace_dir(new, final)
    assert (final / "report.md").read_text() == "new" and (final / OUTPUT_MARKER).is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]  # the old one is gone, nothing aside


def test_policy_is_written_as_a_pair_and_versioned(tmp_path, capsys) -> None:
    out = tmp_path / "p"
    assert main([*TRAIN, "--seed", "1", "--out", str(out)]) == 0
    assert main([*TRAIN, "--seed", "2", "--out", str(out)]) == 0  # replaces its own output whole
    meta = json.loads((out / "policy.json").read_text())
    assert meta["seed"] == 2 and meta["format_version"] == 1 and (out / OUTPUT_MARKER).is_file()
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


def test_broken_pipe_is_quiet() -> None:
    read, write = os.pipe()
    os.close(read)  # the reader is gone before omniq writes (as `omniq ... | head` after head exits)
    try:
        out = omniq("drive", "--seconds", "0.1", "--no-log", stdout=write, stderr=subprocess.PIPE)
    finally:
        os.close(write)
    assert out.returncode == 141 and out.stderr == ""


def test_traceback_only_with_omniq_debug(tmp_path) -> None:
    plain = omniq("logs", "info", str(tmp_path))
    assert plain.returncode == 2 and "Traceback" not in plain.stderr
    debug = omniq("logs", "info", str(tmp_path), env={"OMNIQ_DEBUG": "1"})
    assert "Traceback" in debug.stderr


@pytest.mark.parametrize("backend", ["glx", "osmesa"])
def test_commands_that_do_not_render_ignore_mujoco_gl(backend) -> None:
    env = {"MUJOCO_GL": backend}
    assert omniq("--help", env=env).returncode == 0
    drive = omniq("drive", "--seconds", "0.2", "--no-log", env=env)
    assert drive.returncode == 0, drive.stderr
    snap = omniq("snapshot", "--out", "/tmp/omniq-never.png", env=env)
    assert snap.returncode == 2 and "apt-get install libegl1" in one_line(snap.stderr)


def test_recover_keeps_every_intact_chunk(tmp_path, capsys) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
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
