"""Every input checked where it enters (issue 23, items 2-4): the one JSON/TOML reader, plans and sweep
grids bounded like the flags they stand for, fault messages that name the real problem, policy fields
of the wrong kind, damaged logs, named pipes, locales. Each row runs the omniq command and ends in one
line and exit 2 (or as the row says) before any work, writing nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from test_bad_input import EVAL, SRC, TRAIN, one_line, policy, run

from omniq.inputs import MAX_INTEGER_DIGITS

HUGE = "1" + "0" * 5000  # past Python's 4300-digit limit on int(str)
SWEEP = {"methods": ["conventional"], "seeds": 1, "test_sets": ["Test1"], "fixed": {"max_episodes": 1}}


def write(tmp: Path, name: str, content: str | bytes | object) -> str:
    path = tmp / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content if isinstance(content, str) else json.dumps(content))
    return str(path)


def sweep(tmp: Path, **changes) -> list[str]:
    return ["sweep", write(tmp, "spec.json", {**SWEEP, **changes}), "--out", str(tmp / "out"), "--dry-run"]


def plan(tmp: Path, segments: list) -> list[str]:
    return ["drive", "--no-log", "--plan", write(tmp, "plan.json", {"segments": segments})]


def _complex_q(meta: dict, q):
    return q.astype(complex) + 1j


def _faults_text(meta: dict, q):
    meta["config"]["task"]["faults"] = "none"
    return q


# (case, argv built from tmp_path, text of the one line)
ROWS = [
    # -- the one reader: JSON and TOML
    (
        "a 5001-digit integer in a targets file",
        lambda t: [*EVAL, write(t, "t.json", '{"targets": [[' + HUGE + ", 0]]}")],
        "an integer of 5001 digits",
    ),
    (
        "a 400-digit coordinate",
        lambda t: [*EVAL, write(t, "t.json", '{"targets": [[' + "9" * 400 + ", 0]]}")],
        f"an integer of 400 digits (at most {MAX_INTEGER_DIGITS})",
    ),
    (
        "a 5001-digit integer in a plan",
        lambda t: [
            "drive",
            "--no-log",
            "--plan",
            write(t, "p.json", '{"segments": [{"seconds": ' + HUGE + "}]}"),
        ],
        "an integer of 5001 digits",
    ),
    (
        "a 5001-digit integer in a sweep spec",
        lambda t: ["sweep", write(t, "s.json", '{"seeds": ' + HUGE + "}"), "--out", str(t / "o")],
        "an integer of 5001 digits",
    ),
    (
        "a 5001-digit integer in a TOML sweep spec",
        lambda t: ["sweep", write(t, "s.toml", "seeds = " + HUGE + "\n"), "--out", str(t / "o")],
        "an integer too long",
    ),
    (
        "a number too large for a float",
        lambda t: [*EVAL, write(t, "t.json", '{"targets": [[1e400, 0]]}')],
        "1e400 is too large",
    ),
    (
        "NaN in JSON",
        lambda t: [*EVAL, write(t, "t.json", '{"targets": [[NaN, 0]]}')],
        "NaN is not a number JSON has",
    ),
    (
        "a duplicate key in a targets file",
        lambda t: [*EVAL, write(t, "t.json", '{"targets": [[1, 0]], "targets": [[0.5, 0]]}')],
        "key 'targets' given twice in one object",
    ),
    (
        "a duplicate key in a plan segment",
        lambda t: [
            "drive",
            "--no-log",
            "--plan",
            write(t, "p.json", '{"segments": [{"vx": 1, "vx": 0, "seconds": 1}]}'),
        ],
        "key 'vx' given twice",
    ),
    (
        "a duplicate key in a TOML sweep spec",
        lambda t: ["sweep", write(t, "s.toml", "seeds = 1\nseeds = 2\n"), "--out", str(t / "o")],
        "not valid TOML",
    ),
    (
        "a non-UTF-8 sweep spec",
        lambda t: ["sweep", write(t, "s.json", b'{"name": "caf\xe9"}'), "--out", str(t / "o")],
        "not UTF-8 text (byte 0xe9 at offset 13)",
    ),
    (
        "a non-UTF-8 targets file",
        lambda t: [*EVAL, write(t, "t.json", b'{"sets": [{"name": "\xff"}]}')],
        "not UTF-8 text",
    ),
    ("a folder given as a plan", lambda t: ["drive", "--no-log", "--plan", str(t)], "it is a folder"),
    # -- plans: the bounds of the flags, an hour at most
    (
        "plan vx -1e308",
        lambda t: plan(t, [{"vx": -1e308, "seconds": 1}]),
        "segment 1: vx must lie in [-10, 10]",
    ),
    ("plan wz 100", lambda t: plan(t, [{"wz": 100, "seconds": 1}]), "segment 1: wz must lie in [-60, 60]"),
    (
        "a plan of 200 segments of 600 s",
        lambda t: plan(t, [{"vx": 0.1, "seconds": 600}] * 200),
        "the plan lasts 120000 s, more than 3600",
    ),
    # -- sweep grids: the rules of the flags, checked before the cells are listed
    (
        "a string where a task setting's number goes",
        lambda t: sweep(t, grids=[{"control_period": ["a"]}]),
        "control_period must be a number, got 'a'",
    ),
    (
        "a list where a number goes",
        lambda t: sweep(t, grids=[{"max_speed": [[0.5]]}]),
        "max_speed must be a number, got [0.5]",
    ),
    (
        "nested lists as distance breakpoints",
        lambda t: sweep(t, grids=[{"distance_breakpoints": [[[2], [6]]]}]),
        "grids[0].distance_breakpoints must be a list of numbers or null, got [[2], [6]]",
    ),
    (
        "max_episodes 2.5",
        lambda t: sweep(t, fixed={"max_episodes": 2.5}),
        "fixed.max_episodes must be a whole number, got 2.5",
    ),
    (
        "max_episodes beyond --episodes' bound",
        lambda t: sweep(t, grids=[{"max_episodes": [10**7]}]),
        "max_episodes must be a whole number in [1, 100000]",
    ),
    (
        "a fault value --fault refuses",
        lambda t: sweep(t, grids=[{"floor_friction": [9]}]),
        "fault floor_friction must be in (0, 5], got 9",
    ),
    (
        "a qualifier without its fault",
        lambda t: sweep(t, grids=[{"weak_wheel": [2]}]),
        "fault qualifier weak_wheel needs wheel_torque_scale too",
    ),
    (
        "an eval qualifier without its fault",
        lambda t: sweep(t, grids=[{"eval.payload_offset_m": [[0.05, 0]]}]),
        "fault qualifier payload_offset_m needs payload_kg too",
    ),
    (
        "a weak wheel that is no wheel",
        lambda t: sweep(t, grids=[{"wheel_torque_scale": [0.5], "weak_wheel": [1.5]}]),
        "grids[0].weak_wheel must be a whole number, got 1.5",
    ),
    # -- flags
    (
        "--store the same folder as --out",
        lambda t: ["reproduce", "--quick", "--out", "o", "--store", "o"],
        "--store o is the --out folder: the job store needs a folder of its own",
    ),
    (
        "--test-set ''",
        lambda t: ["evaluate", "oracle", "--no-log", "--test-set", ""],
        "test set must be 1..4 or all, got ''",
    ),
    (
        "--fault without its value",
        lambda t: [*TRAIN, "--out", "p", "--fault", "floor_friction"],
        "fault floor_friction needs a value",
    ),
    (
        "--fault weak_wheel=1.5",
        lambda t: [*TRAIN, "--out", "p", "--fault", "weak_wheel=1.5"],
        "weak_wheel must be 1, 2 or 3, got '1.5'",
    ),
    # -- policy fields of the wrong kind
    (
        "policy task.faults as text",
        lambda t: ["evaluate", policy(t, _faults_text), "--no-log"],
        "faults must be an object, got 'none'",
    ),
    (
        "a complex-valued Q table",
        lambda t: ["evaluate", policy(t, _complex_q), "--no-log"],
        "Q table must hold real numbers, got complex128",
    ),
]


@pytest.mark.parametrize("case, argv, message", ROWS, ids=[r[0] for r in ROWS])
def test_refused_where_it_enters(case, argv, message, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    args = argv(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert run(args) == 2
    assert message in one_line(capsys.readouterr().err)
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_a_grid_of_10_to_the_8_cells_is_refused_at_once(tmp_path, capsys) -> None:
    values = [round(0.1 + 0.01 * k, 2) for k in range(10)]
    names = ["learning_rate", "discount", "epsilon_start", "epsilon_decay", "epsilon_floor"]
    names += ["sensor_noise_m", "wheel_torque_scale", "reward_angle_weight"]
    start = time.monotonic()
    assert run(sweep(tmp_path, grids=[{n: values for n in names}])) == 2
    assert time.monotonic() - start < 2
    assert "100,000,001 cells, more than 500" in one_line(capsys.readouterr().err)


def test_a_500_cell_sweep_is_checked_in_seconds(tmp_path, monkeypatch) -> None:
    from omniq.sim.physics import OmniPhysics
    from omniq.study.design.sweep import load_sweep

    loads = []
    real = OmniPhysics.load.__func__
    monkeypatch.setattr(
        OmniPhysics, "load", classmethod(lambda cls, *a, **k: loads.append(1) or real(cls, *a, **k))
    )
    radii = [round(0.9 + 0.001 * k, 3) for k in range(499)]  # 499 tasks besides the nominal, one robot
    spec = write(tmp_path, "s.json", {**SWEEP, "grids": [{"goal_radius": radii}]})
    assert len(load_sweep(spec).cells()) == 500
    assert len(loads) == 1  # the model is loaded once per set of faults, not once per cell
    start = time.monotonic()
    specs = load_sweep(spec).all_specs()
    assert len({s.name for s in specs}) == len({s.key for s in specs}) == 1000  # a policy, an oracle per cell
    assert time.monotonic() - start < 30  # about 3 s on an idle 2-core machine; 3-8x that under load


def omniq_sub(*args: str, env: dict | None = None, timeout: float = 20) -> subprocess.CompletedProcess:
    """`omniq ARGS` in a fresh interpreter that must end within `timeout` seconds."""
    full = {**os.environ, "PYTHONPATH": SRC, **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "omniq", *args], text=True, capture_output=True, timeout=timeout, env=full
    )


@pytest.mark.parametrize(
    "argv",
    [
        [*EVAL, "FIFO"],
        ["drive", "--no-log", "--plan", "FIFO"],
        ["logs", "info", "FIFO"],
        ["sweep", "FIFO", "--dry-run", "--out", "OUT"],
        ["smoothness", "FIFO"],
    ],
    ids=["--targets", "--plan", "logs info", "sweep spec", "smoothness"],
)
def test_a_named_pipe_is_refused_not_waited_on(argv, tmp_path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    argv = [str(fifo) if a == "FIFO" else str(tmp_path / "out") if a == "OUT" else a for a in argv]
    out = omniq_sub(*argv, timeout=60)  # a read that waits on the pipe never ends; 60 s covers a loaded start
    assert out.returncode == 2, out.stderr
    assert "not a regular file (a pipe or a device)" in one_line(out.stderr)


def test_a_utf8_targets_file_reads_under_an_ascii_locale(tmp_path) -> None:
    sets = {"sets": [{"name": "Café ☕", "targets": [[0.3, 0.0]]}]}
    targets = write(tmp_path, "t.json", json.dumps(sets, ensure_ascii=False).encode("utf-8"))
    env = {"LC_ALL": "C", "LANG": "C", "PYTHONCOERCECLOCALE": "0", "PYTHONUTF8": "0"}
    out = omniq_sub(*EVAL, targets, "--json", env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["sets"][0]["name"] == "Café ☕"


def test_an_unwritable_home_shows_no_library_warning(tmp_path) -> None:
    drive = omniq_sub("drive", "--seconds", "0.3", "--logdir", str(tmp_path), timeout=60)
    assert drive.returncode == 0, drive.stderr
    (log,) = tmp_path.glob("drive-*/drive.mcap")
    env = {"HOME": "/proc/omniq-no-home", "MPLCONFIGDIR": "", "XDG_CONFIG_HOME": "", "XDG_CACHE_HOME": ""}
    out = omniq_sub("replay", str(log), "--plot", str(tmp_path / "p.png"), env=env, timeout=60)
    assert out.returncode == 0 and out.stderr == "", out.stderr


# -- damaged logs -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def drive_log(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("drive")
    out = omniq_sub(
        "drive", "--vx", "0.3", "--wz", "0.5", "--seconds", "6", "--logdir", str(folder), timeout=60
    )
    assert out.returncode == 0, out.stderr
    (log,) = folder.glob("drive-*/drive.mcap")
    return log


def _lost_chunk(log: Path, tmp: Path) -> Path:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "logs"))  # the log tests' chunk reader
    from test_mcaplog import _chunks

    chunks = _chunks(log)
    assert len(chunks) >= 3
    raw = bytearray(log.read_bytes())
    bad = chunks[len(chunks) // 2]
    raw[bad.chunk_start_offset + bad.chunk_length // 2] ^= 0xFF
    (tmp / "lost.mcap").write_bytes(bytes(raw))
    return tmp / "lost.mcap"


def _cut_in_half(log: Path, tmp: Path) -> Path:
    raw = log.read_bytes()
    (tmp / "half.mcap").write_bytes(raw[: len(raw) // 2])
    return tmp / "half.mcap"


@pytest.mark.parametrize("damage", [_lost_chunk, _cut_in_half], ids=["a lost chunk", "cut in half"])
def test_smoothness_of_a_damaged_log_fails_unless_partial(damage, drive_log, tmp_path, capsys) -> None:
    damaged = damage(drive_log, tmp_path)
    assert run(["smoothness", str(damaged), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    line = one_line(captured.err)
    assert f"{damaged} is truncated" in line and "--partial measures what is there" in line
    assert run(["smoothness", str(damaged), "--json", "--partial"]) == 0
    captured = capsys.readouterr()
    assert "measured what is there" in one_line(captured.err)
    (row,) = json.loads(captured.out)
    assert 0 < row["path_length_m"]
    assert run(["smoothness", str(drive_log), "--json"]) == 0  # the intact log: no warning at all
    assert capsys.readouterr().err == ""


def test_logs_info_on_a_cut_log_names_the_command_that_recovers_it(drive_log, tmp_path, capsys) -> None:
    half = _cut_in_half(drive_log, tmp_path)
    assert run(["logs", "info", str(half)]) == 0
    out = capsys.readouterr().out
    assert f"`omniq logs recover {half} FIXED.mcap`" in out and "recover()" not in out


# -- the Gymnasium env (through the Python API) -------------------------------------------------


@pytest.fixture(scope="module")
def env():
    import omniq.gym

    env = gymnasium.make(omniq.gym.ENV_ID, targets=[(1.0, 0.0)])
    env.reset()
    return env


@pytest.mark.parametrize(
    "action, message",
    [
        ([1.0], r"action must be 3 numbers \(vx, vy, wz\), got 1 in shape \(1,\)"),
        ([1.0, 0.0], "action must be 3 numbers"),
        ([[1.0, 0.0, 0.0]], "action must be 3 numbers"),
        ([float("nan"), 0.0, 0.0], "action must be finite"),
        ([0.0, float("inf"), 0.0], "action must be finite"),
        ("fast", "action must be 3 numbers"),
    ],
)
def test_gym_action_is_checked(env, action, message) -> None:
    before = env.unwrapped.physics.data.time
    with pytest.raises(ValueError, match=message):
        env.step(action)
    assert env.unwrapped.physics.data.time == before  # refused before any physics
    env.step(np.zeros(3))  # the episode goes on


@pytest.mark.parametrize(
    "options, message",
    [
        ({"start_pose": (float("nan"), 0.0, 0.0)}, "start_pose must be finite"),
        ({"start_pose": (0.0, 0.0)}, r"start_pose must be 3 numbers \(x, y, yaw\), got 2 in shape \(2,\)"),
        ({"time_limit": float("nan")}, "time_limit must be a positive finite number"),
        ({"time_limit": -1}, "time_limit must be a positive finite number"),
        ({"time_limit": 0}, "time_limit must be a positive finite number"),
        ({"time_limit": float("inf")}, "time_limit must be a positive finite number"),
    ],
)
def test_gym_constructor_arguments_are_checked(options, message) -> None:
    import omniq.gym

    with pytest.raises(ValueError, match=message):
        gymnasium.make(omniq.gym.ENV_ID, **options)


def test_gym_reset_start_pose_is_checked(env) -> None:
    with pytest.raises(ValueError, match="start_pose must be finite"):
        env.reset(options={"start_pose": (0.0, float("nan"), 0.0)})
    obs, _ = env.reset(options={"start_pose": (0.1, 0.0, 0.0)})
    assert np.all(np.isfinite(obs["base_pose"]))


def test_a_malformed_model_says_mujoco_s_reason_and_line(tmp_path, capsys) -> None:
    from omniq.cli import main

    model = Path(__file__).resolve().parents[2] / "models" / "omni_robot.xml"
    cut = write(tmp_path, "cut.xml", model.read_text()[:300])  # ends inside the header comment
    assert main(["drive", "--model", cut, "--vx", "0.5", "--seconds", "0.1", "--no-log"]) == 2
    err = one_line(capsys.readouterr().err)
    assert "XML parse error" in err and "XML_ERROR_PARSING_COMMENT" in err and "Line number=1" in err
