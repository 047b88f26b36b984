"""Issue 33, data loss: names never become paths on the Python API either, `omniq targets --out` owns
only files that carry its format field, no check reads a pipe or a device, and `logs recover` never
writes onto its input. Each row is the input that lost data, and proof that nothing was lost."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import pytest
from test_bad_input import omniq, one_line, run
from test_outputs import tree

from omniq.errors import ConfigError
from omniq.study.design.study import Variant
from omniq.study.external import evaluate_controller, oracle_runs
from omniq.task.evaluation import TestSet as SetOfTargets
from omniq.task.target_sets import FORMAT, draw_sets, sets_document

ONE = ((0.5, 0.0),)


# -- names on the API path ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "name, message",
    [
        ("../../precious", "holds a path separator"),
        ("/abs/precious", "holds a path separator"),
        ("..", "holds '..'"),
        (".hidden", "starts with a dot"),
        ("", "is empty"),
    ],
)
def test_a_test_set_name_that_is_a_path_is_refused_where_it_is_made(name, message) -> None:
    with pytest.raises(ConfigError, match=message):
        SetOfTargets(name, ONE)


def test_a_test_set_name_of_another_type_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="TestSet name must be text"):
        SetOfTargets(3, ONE)


def test_the_file_above_log_dir_survives_a_path_like_set_name(tmp_path) -> None:
    precious = tmp_path / "precious.mcap"
    precious.write_text("years of work")
    logs = tmp_path / "a" / "logs"
    with pytest.raises(ConfigError):
        oracle_runs(test_sets=[SetOfTargets("../../precious", ONE)], log_dir=logs)
    assert precious.read_text() == "years of work" and not logs.exists()


@pytest.mark.parametrize("label", ["x/../../../escaped", "/tmp/escaped", "..", "a\x00b"])
def test_a_label_that_is_a_path_is_refused_before_anything_is_written(label, tmp_path) -> None:
    (tmp_path / "logs" / "evaluate-x").mkdir(parents=True)  # where the old code escaped from
    before = tree(tmp_path)
    with pytest.raises(ConfigError, match="label: name"):
        evaluate_controller(
            object(), label=label, test_sets=[SetOfTargets("A", ONE)], log_dir=tmp_path / "logs"
        )
    assert tree(tmp_path) == before and sorted(os.listdir(tmp_path)) == ["logs"]


def test_a_variant_name_that_is_a_path_is_refused() -> None:
    with pytest.raises(ConfigError, match="variant: name '../fuzzy' holds a path separator"):
        Variant("../fuzzy", "fuzzy")


# -- omniq targets --out: ownership by the format field -----------------------------------------
def _targets(tmp: Path, *extra: str) -> list[str]:
    return ["targets", "--sets", "2", "--quiet", "--out", str(tmp / "t.json"), *extra]


FOREIGN = [
    ("the word in an object's key", {"generator": "my own script v2", "results": [1, 2, 3]}),
    ("the word in a list", ["generator", 1]),
    ("the word in a string", "made by my generator"),
    ("a generator object with more keys", {**sets_document(draw_sets(1, 0), 0), "notes": "mine"}),
    ("a generator object of another shape", {"generator": {"seed": 0, "sets": 1, "version": 1}, "sets": []}),
    ("another format", {"format": "omniq.targets/1 (mine)", "sets": []}),
    ("the format as a word", {"format": ["omniq.targets/1"], "sets": []}),
]


@pytest.mark.parametrize("case, content", FOREIGN, ids=[r[0] for r in FOREIGN])
def test_targets_out_keeps_a_file_it_did_not_write(case, content, tmp_path, capsys) -> None:
    if case == "a generator object with more keys":
        content.pop("format")
    (tmp_path / "t.json").write_text(json.dumps(content))
    before = tree(tmp_path)
    assert run(_targets(tmp_path)) == 2
    assert "exists and is not a file `omniq targets` wrote" in capsys.readouterr().err
    assert tree(tmp_path) == before


def test_targets_out_rewrites_its_own_file_and_yesterdays(tmp_path) -> None:
    old = sets_document(draw_sets(3, 5), 5)
    del old["format"]  # what version 1 wrote before the field
    (tmp_path / "t.json").write_text(json.dumps(old, indent=1))
    assert run(_targets(tmp_path)) == 0
    written = json.loads((tmp_path / "t.json").read_text())
    assert written["format"] == FORMAT and len(written["sets"]) == 2
    assert run(_targets(tmp_path, "--seed", "4")) == 0  # its own file, again


def test_targets_out_on_a_named_pipe_is_refused_without_waiting(tmp_path, capsys) -> None:
    fifo = tmp_path / "t.json"
    os.mkfifo(fifo)
    result: list[int] = []
    worker = threading.Thread(target=lambda: result.append(run(_targets(tmp_path))), daemon=True)
    worker.start()
    worker.join(20)
    if worker.is_alive():  # unblock the reader the old check left waiting, then fail
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("omniq targets waited on the named pipe")
    assert result == [2]
    assert "is not a regular file (a pipe or a device)" in capsys.readouterr().err


@pytest.mark.parametrize("device", ["/dev/null", "/dev/stdout"])
def test_targets_out_on_a_device_or_its_own_pipe_is_refused(device) -> None:
    out = omniq("targets", "--sets", "1", "--out", device)  # its stdout: a pipe, as into `| cat`
    assert out.returncode == 2 and out.stdout == ""
    assert "not a regular file (a pipe or a device)" in one_line(out.stderr)


@pytest.mark.parametrize(
    "argv",
    [
        ["targets", "--sets", "1", "--out", "NAME/"],
        ["snapshot", "--out", "NAME/"],
        ["replay", "LOG", "--plot", "NAME/"],
        ["logs", "recover", "LOG", "NAME/"],
    ],
    ids=["targets", "snapshot", "replay", "logs recover"],
)
def test_a_file_output_ending_in_a_slash_is_refused(argv, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "LOG").write_text("not read")
    before = tree(tmp_path)
    assert run(argv) == 2
    assert "NAME/: it ends in a slash (a folder); give a file name" in capsys.readouterr().err
    assert tree(tmp_path) == before


# -- logs recover IN OUT ------------------------------------------------------------------------
@pytest.mark.parametrize("how", ["the same name", "another spelling", "a symbolic link", "a hard link"])
def test_logs_recover_never_writes_onto_its_input(how, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    log = tmp_path / "L.mcap"
    log.write_bytes(b"\x89MCAP0\r\n damaged, and the only copy")
    out = {
        "the same name": "L.mcap",
        "another spelling": "sub/../L.mcap",
        "a symbolic link": "link.mcap",
        "a hard link": "hard.mcap",
    }[how]
    if how == "a symbolic link":
        os.symlink(log, tmp_path / out)
    if how == "a hard link":
        os.link(log, tmp_path / out)
    before = tree(tmp_path)
    assert run(["logs", "recover", "L.mcap", out]) == 2
    assert "is the same file as INPUT L.mcap" in capsys.readouterr().err
    assert tree(tmp_path) == before


def test_targets_draws_no_more_sets_than_evaluate_targets_reads(tmp_path, capsys) -> None:
    from omniq.task.evaluation import load_targets_file
    from omniq.task.target_sets import MAX_SETS

    assert run(["targets", "--sets", str(MAX_SETS + 1), "--out", str(tmp_path / "t.json")]) == 2
    assert f"must lie in [1, {MAX_SETS}], got '{MAX_SETS + 1}'" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "t.json").exists()
    assert run(["targets", "--sets", str(MAX_SETS), "--quiet", "--out", str(tmp_path / "t.json")]) == 0
    assert len(load_targets_file(tmp_path / "t.json")) == MAX_SETS  # what it writes, --targets reads
