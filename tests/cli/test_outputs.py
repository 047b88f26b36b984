"""Outputs that never swallow other work (issue 23, item 1): an output folder is written only when it
is empty or the same kind of output holding nothing but what that kind owns, recognised by its
content (the marker alone proves nothing); a --logdir inside --out is refused before any work.
Each row runs the omniq command and checks that every file that was there is still there."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_bad_input import EVAL, TRAIN, one_line, run

from omniq.files import OUTPUT_MARKER

TRAIN_LOGGED = [a for a in TRAIN if a != "--no-log"]


def tree(root: Path) -> dict[str, bytes]:
    """Every file under `root` with its content (locks aside: they hold nothing)."""
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and not p.name.endswith(".lock")
    }


def make(folder: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    return folder


SWEEP_OUT = {
    OUTPUT_MARKER: "",
    "sweep.json": "{}",
    "sweep.md": "# Sweep",
    "sweep_1_floor_friction.png": "png",
    "store/.omniq-store": "",
    "store/jobs/fuzzy-seed0-abc/job.json": "{}",
}
STUDY_OUT = {
    OUTPUT_MARKER: "",
    "results.json": "{}",
    "report.md": "# report",
    "learning_curves.png": "png",
    "store/.omniq-store": "",
    "store/jobs/fuzzy-seed0-abc/job.json": "{}",
}
POLICY_OUT = {OUTPUT_MARKER: "", "policy.json": "{}", "q_table.npz": "npz"}
SWEEP_SPEC = {"methods": ["conventional"], "seeds": 1, "test_sets": ["Test1"], "fixed": {"max_episodes": 1}}

# (case, what the folder holds, the command writing into it (OUT: the folder), what the one line says)
ROWS = [
    ("train --out a sweep output", SWEEP_OUT, [*TRAIN, "--out", "OUT"], "store/, sweep.json"),
    ("train --out a study output", STUDY_OUT, [*TRAIN, "--out", "OUT"], "report.md, results.json"),
    ("reproduce --out a sweep output", SWEEP_OUT, ["reproduce", "--quick", "--out", "OUT"], "sweep.json"),
    ("reproduce --out a policy folder", POLICY_OUT, ["reproduce", "--quick", "--out", "OUT"], "policy.json"),
    ("sweep --out a study output", STUDY_OUT, ["sweep", "SPEC", "--out", "OUT"], "report.md, results.json"),
    ("sweep --out a policy folder", POLICY_OUT, ["sweep", "SPEC", "--out", "OUT"], "policy.json"),
    (
        "train --out a policy folder with the user's notes",
        {**POLICY_OUT, "NOTES.txt": "mine"},
        [*TRAIN, "--out", "OUT"],
        "it holds NOTES.txt, not part of a policy folder",
    ),
    (
        "train --out a folder with a copied marker",
        {OUTPUT_MARKER: "", "thesis.tex": "years of work"},
        [*TRAIN, "--out", "OUT"],
        "it holds thesis.tex, not part of a policy folder",
    ),
    (
        "reproduce --out a folder with a copied marker and a report",
        {OUTPUT_MARKER: "", "report.md": "my own report"},
        ["reproduce", "--quick", "--out", "OUT"],
        "it holds report.md but no results.json or store",
    ),
    (
        "train --out a policy folder holding evaluation logs",
        {**POLICY_OUT, "evaluate-fuzzy-seed0-20261217T000000Z/Test1.mcap": "log"},
        [*TRAIN, "--out", "OUT"],
        "it holds evaluate-fuzzy-seed0-20261217T000000Z/, not part of a policy folder",
    ),
    (
        "train --out POL --logdir POL/logs",
        POLICY_OUT,
        [*TRAIN_LOGGED, "--out", "OUT", "--logdir", "OUT/logs"],
        "--logdir OUT/logs is inside --out OUT",
    ),
    (
        "train --out NEW --logdir NEW",
        {},
        [*TRAIN_LOGGED, "--out", "OUT", "--logdir", "OUT"],
        "--logdir OUT is the same folder as --out OUT",
    ),
]


@pytest.mark.parametrize("case, files, argv, message", ROWS, ids=[r[0] for r in ROWS])
def test_refused_before_any_work_naming_what_is_in_the_way(
    case, files, argv, message, tmp_path, monkeypatch, capsys
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "SPEC.json").write_text(json.dumps(SWEEP_SPEC))
    if files:
        make(tmp_path / "OUT", files)
    before = tree(tmp_path)
    assert run(argv) == 2
    assert message in one_line(capsys.readouterr().err)
    assert tree(tmp_path) == before  # nothing written, nothing lost
    if not files:
        assert not (tmp_path / "OUT").exists()


def test_a_policy_folder_is_replaced_whole_by_a_new_policy(tmp_path, capsys) -> None:
    out = tmp_path / "p"
    assert run([*TRAIN, "--seed", "1", "--out", str(out)]) == 0
    assert run([*TRAIN, "--seed", "2", "--out", str(out)]) == 0
    assert json.loads((out / "policy.json").read_text())["seed"] == 2
    assert sorted(p.name for p in out.iterdir()) == [OUTPUT_MARKER, "policy.json", "q_table.npz"]


def test_a_folder_holding_only_the_marker_is_written(tmp_path, capsys) -> None:
    make(tmp_path / "p", {OUTPUT_MARKER: ""})  # nothing in it to lose
    assert run([*TRAIN, "--out", str(tmp_path / "p")]) == 0
    assert (tmp_path / "p" / "policy.json").is_file()


def test_evaluation_logs_in_a_policy_folder_survive_the_next_train(tmp_path, capsys) -> None:
    pol = tmp_path / "pol"
    assert run([*TRAIN, "--out", str(pol)]) == 0
    targets = tmp_path / "near.json"
    targets.write_text(json.dumps({"targets": [[0.3, 0.0]]}))
    assert run(["evaluate", str(pol), "--targets", str(targets), "--quiet", "--logdir", str(pol)]) == 0
    (log,) = pol.glob("evaluate-*/near.mcap")
    before = tree(tmp_path)
    capsys.readouterr()
    assert run([*TRAIN, "--out", str(pol)]) == 2
    assert "it holds evaluate-" in one_line(capsys.readouterr().err)
    assert tree(tmp_path) == before and log.is_file()


def test_set_names_never_leave_the_log_folder(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    victim = make(tmp_path, {"victim.mcap": "unrelated"}) / "victim.mcap"
    for name in ("../victim", str(victim.with_suffix(""))):
        sets = {"sets": [{"name": name, "targets": [[0.3, 0.0]]}]}
        (tmp_path / "t.json").write_text(json.dumps(sets))
        argv = ["evaluate", "oracle", "--quiet", "--logdir", str(tmp_path / "logs"), "--targets", "t.json"]
        assert run(argv) == 2
        assert "holds a path separator" in one_line(capsys.readouterr().err)
    assert victim.read_text() == "unrelated" and not (tmp_path / "logs").exists()


# (case, the set names in a targets file, what the one line says)
NAME_ROWS = [
    ("a name with ../", ["../x"], "set 1: name '../x' holds a path separator"),
    ("an absolute name", ["/tmp/x"], "holds a path separator"),
    ("a backslash", ["a\\b"], "holds a path separator"),
    ("a bare ..", [".."], "holds '..'"),
    ("a NUL byte", ["a\x00b"], "holds a NUL or another control character"),
    ("a leading dot", [".hidden"], "starts with a dot"),
    ("an empty name", [""], "is empty"),
    ("a name of 1000 characters", ["x" * 1000], "longer than 100 characters"),
    ("two sets of one name", ["A", "A"], "name 'A' given twice"),
]


@pytest.mark.parametrize("case, names, message", NAME_ROWS, ids=[r[0] for r in NAME_ROWS])
def test_set_names_are_checked_when_read(case, names, message, tmp_path, capsys) -> None:
    sets = {"sets": [{"name": n, "targets": [[0.3, 0.0]]} for n in names]}
    (tmp_path / "t.json").write_text(json.dumps(sets))
    before = tree(tmp_path)
    assert run([*EVAL, str(tmp_path / "t.json")]) == 2
    assert message in one_line(capsys.readouterr().err)
    assert tree(tmp_path) == before


# (case, what the folder holds, the command that may write into it): outputs of the same kind
ACCEPTED = [
    ("a study output, again", STUDY_OUT, ["reproduce", "--quick", "--dry-run", "--out", "OUT"]),
    (
        "a study output from before the job store",
        {"results.json": "{}", "report.md": "# old", "policies/fuzzy-seed0/policy.json": "{}", "logs/x": ""},
        ["reproduce", "--quick", "--dry-run", "--out", "OUT"],
    ),
    (
        "a study interrupted before its report",
        {
            OUTPUT_MARKER: "",
            "store/.omniq-store": "",
            "store/jobs/fuzzy-seed0-abc/job.json": "{}",
            ".report.abc123.tmp.md": "",
        },
        ["reproduce", "--quick", "--dry-run", "--out", "OUT"],
    ),
    ("a sweep output, again", SWEEP_OUT, ["sweep", "SPEC", "--dry-run", "--out", "OUT"]),
]


@pytest.mark.parametrize("case, files, argv", ACCEPTED, ids=[r[0] for r in ACCEPTED])
def test_an_output_of_the_same_kind_is_accepted(case, files, argv, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "SPEC.json").write_text(json.dumps(SWEEP_SPEC))
    make(tmp_path / "OUT", files)
    before = tree(tmp_path)
    assert run([str(tmp_path / "SPEC.json") if a == "SPEC" else a for a in argv]) == 0, (
        capsys.readouterr().err
    )
    assert tree(tmp_path) == before  # a dry run writes nothing
