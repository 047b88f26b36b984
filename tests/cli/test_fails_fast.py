"""Issue 33, hangs and models: a tuning too big to list is refused by its count, a Ray address that is
malformed, unreachable or bogus ends in seconds in one line with nothing of Ray's on the terminal,
and a model that is a folder, a device, an empty file or tens of thousands of bodies is named as such."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import time
from pathlib import Path

import pytest
from test_bad_input import MODEL, omniq, one_line, run
from test_outputs import SWEEP_SPEC, tree

from omniq.study.design.tuning import MAX_JOBS, VARIANTS

TEN = [round(0.05 + 0.09 * k, 2) for k in range(10)]  # ten distinct values in [0, 1]


# -- tune --dry-run: the job count first ---------------------------------------------------------
def test_a_tuning_of_800000_jobs_is_refused_by_its_count_at_once(tmp_path, capsys) -> None:
    methods = list(VARIANTS)[:8]
    spec = {
        "methods": methods,
        "seeds": 100,
        "space": {"learning_rate": TEN, "discount": TEN, "epsilon_start": TEN},
        "training": {"max_episodes": 1, "continuation_episodes": 0},
    }
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    started = time.perf_counter()
    assert run(["tune", str(tmp_path / "spec.json"), "--dry-run", "--out", str(tmp_path / "out")]) == 2
    assert time.perf_counter() - started < 10
    line = one_line(capsys.readouterr().err)
    counted = (
        "8 methods x (1,001 trials x 100 seeds + 3 x 5 re-scoring)"  # the defaults' trial, the re-scoring
    )
    assert f"800,920 jobs ({counted}), more than {MAX_JOBS:,}" in line
    assert not (tmp_path / "out").exists()


# -- Ray's --address -----------------------------------------------------------------------------
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="the ray extra")


def _engine_argv(command: str, tmp: Path, address: str) -> list[str]:
    (tmp / "sweep.json").write_text(json.dumps(SWEEP_SPEC))
    spec = {"methods": ["conventional"], "seeds": 3, "space": {"learning_rate": [0.1]}, "validation_sets": 1}
    (tmp / "tune.json").write_text(json.dumps({**spec, "training": {"max_episodes": 1}}))
    head = {
        "reproduce": ["reproduce", "--quick"],
        "sweep": ["sweep", str(tmp / "sweep.json")],
        "tune": ["tune", str(tmp / "tune.json")],
    }[command]
    return [*head, "--engine", "ray", "--address", address, "--out", str(tmp / "out"), "--quiet"]


MALFORMED = ["not an address", "host:port", "10.0.0.5", "10.0.0.5:99999", "ray://", "http://x:1/a b"]


@pytest.mark.parametrize("address", MALFORMED)
def test_a_malformed_address_is_refused_before_ray_starts(address, tmp_path, capsys) -> None:
    assert run(_engine_argv("reproduce", tmp_path, address)) == 2
    line = one_line(capsys.readouterr().err)
    assert f"--address {address!r} is not a Ray address; give host:port" in line
    assert not (tmp_path / "out").exists()


# (case, the command, the address, what the line says of it)
UNREACHABLE = [
    ("nothing listening", "reproduce", "127.0.0.1:1", "Connection refused"),
    ("nothing listening, sweep", "sweep", "127.0.0.1:1", "Connection refused"),
    ("nothing listening, tune", "tune", "127.0.0.1:1", "Connection refused"),
    (
        "a name that does not resolve",
        "reproduce",
        "bogus.invalid:6379",
        "the name bogus.invalid does not resolve",
    ),
    ("a name that does not resolve, sweep", "sweep", "bogus.invalid:6379", "does not resolve"),
    ("a Ray Client address where nothing listens", "reproduce", "ray://127.0.0.1:1", "Connection refused"),
    ("auto without a cluster", "reproduce", "auto", "no Ray cluster runs on this machine"),
]


@pytest.mark.slow  # a process that imports Ray: some seconds each
@needs_ray
@pytest.mark.parametrize("case, command, address, reason", UNREACHABLE, ids=[r[0] for r in UNREACHABLE])
def test_an_unreachable_address_ends_in_seconds_in_one_line(case, command, address, reason, tmp_path) -> None:
    env = {"RAY_ADDRESS": ""} if address == "auto" else {}
    env["TMPDIR"] = str(tmp_path)  # a cluster that someone else started is not ours to find
    started = time.perf_counter()
    out = omniq(*_engine_argv(command, tmp_path, address), env=env)
    assert time.perf_counter() - started < 15
    assert out.returncode == 2, out.stderr
    line = one_line(out.stderr)  # Ray's own warnings stay off the terminal
    assert address in line and reason in line
    assert not (tmp_path / "out").exists()


def _listener(reply: bytes | None):
    """A TCP server on a free local port that answers each connection with `reply` (None: nothing)."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()

    def serve() -> None:
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            connection.recv(64)
            if reply is not None:
                connection.sendall(reply)
            time.sleep(0.2)
            connection.close()

    threading.Thread(target=serve, daemon=True).start()
    return server, f"127.0.0.1:{server.getsockname()[1]}"


GRPC_SETTINGS = bytes([0, 0, 0x18, 4, 0, 0, 0, 0, 0])  # what Ray's GCS sends first (measured: in 4 ms)
LISTENERS = [
    ("a server that says nothing", None),
    ("a web server", b"HTTP/1.1 400 Bad Request\r\n\r\n"),
]


@pytest.mark.parametrize("case, reply", LISTENERS, ids=[r[0] for r in LISTENERS])
def test_a_port_where_something_else_listens_is_refused_in_seconds(case, reply) -> None:
    from omniq.errors import OmniqError
    from omniq.study.run.ray_address import check_reachable

    server, address = _listener(reply)
    started = time.perf_counter()
    with (
        server,
        pytest.raises(OmniqError, match=f"something listens at --address {address}, but it does not"),
    ):
        check_reachable(address, timeout=2.0)
    assert time.perf_counter() - started < 4


def test_a_grpc_server_passes_the_probe() -> None:
    from omniq.study.run.ray_address import check_reachable

    server, address = _listener(GRPC_SETTINGS)
    with server:
        check_reachable(address, timeout=2.0)


@pytest.mark.slow
@needs_ray
def test_an_address_where_no_ray_answers_is_one_omniq_line_in_seconds(tmp_path) -> None:
    """Ray alone retries such an address for minutes (with a token in ~/.ray), its warnings on the terminal."""
    server, address = _listener(None)
    with server:
        started = time.perf_counter()
        out = omniq(*_engine_argv("reproduce", tmp_path, address), env={"TMPDIR": str(tmp_path)})
    assert time.perf_counter() - started < 15
    assert out.returncode == 2
    line = one_line(out.stderr)
    assert line.startswith(f"omniq: error: something listens at --address {address}, but it does not answer")
    assert not (tmp_path / "out").exists()


# -- models --------------------------------------------------------------------------------------
def _rollers(tmp: Path, count: int) -> str:
    text = re.sub(r'replicate count="10"', f'replicate count="{count}"', MODEL.read_text(), count=2)
    (tmp / "big.xml").write_text(text)
    return str(tmp / "big.xml")


MODELS = [
    ("a folder", lambda t: str(t), "is a folder, not an MJCF file"),
    ("a device", lambda t: "/dev/zero", "/dev/zero is not a regular file (a device or a pipe)"),
    ("a named pipe", lambda t: (os.mkfifo(t / "m.xml"), str(t / "m.xml"))[1], "is not a regular file"),
    ("an empty file", lambda t: ((t / "m.xml").write_text(""), str(t / "m.xml"))[1], "is empty"),
    ("only blanks", lambda t: ((t / "m.xml").write_text(" \n"), str(t / "m.xml"))[1], "is empty"),
    ("20,000 rollers", lambda t: _rollers(t, 10_000), "has 20,045 bodies, more than 1,000"),
    ("a missing file", lambda t: str(t / "nope.xml"), "model file not found"),
]


@pytest.mark.parametrize("case, model, message", MODELS, ids=[r[0] for r in MODELS])
@pytest.mark.parametrize(
    "command", [["drive", "--seconds", "0.1", "--no-log"], ["bench"]], ids=["drive", "bench"]
)
def test_a_model_s_real_problem_is_named(case, model, message, command, tmp_path, capsys) -> None:
    path = model(tmp_path)
    before = tree(tmp_path)
    started = time.perf_counter()
    assert run([*command, "--model", path]) == 2
    assert time.perf_counter() - started < 10
    line = one_line(capsys.readouterr().err)
    assert message in line and (case == "a missing file" or "not found" not in line)
    assert tree(tmp_path) == before


def test_a_host_that_never_answers_ends_at_the_probe_s_timeout(monkeypatch) -> None:
    """An unroutable host: the connection attempt hangs; the probe gives up after its timeout."""
    import socket

    from omniq.errors import OmniqError
    from omniq.study.run.ray_address import check_reachable

    monkeypatch.setattr(socket, "create_connection", lambda *a, **k: time.sleep(30))
    started = time.perf_counter()
    with pytest.raises(OmniqError, match=r"at --address 10\.255\.255\.1:6379: no answer within 1 s; check"):
        check_reachable("10.255.255.1:6379", timeout=1.0)
    assert time.perf_counter() - started < 3


@pytest.mark.slow  # starts a Ray instance
@needs_ray
def test_a_real_ray_head_passes_the_probe(tmp_path, monkeypatch) -> None:
    import logging

    import ray

    from omniq.study.run.ray_address import check_reachable

    monkeypatch.setenv("RAY_ADDRESS", "")
    ray.init(address="local", num_cpus=1, include_dashboard=False, logging_level=logging.ERROR)
    try:
        check_reachable(ray.get_runtime_context().gcs_address)
    finally:
        ray.shutdown()
