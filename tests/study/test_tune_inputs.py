"""Issue 33: a tune.json that cannot apply is refused by `reproduce --tuned` in one line naming the key
(never a study at the defaults without a word), and a tuning spec reads its values through the
command line's bounds."""

from __future__ import annotations

import copy
import json

import pytest
from test_tune import FakeEngine, grid

from omniq.cli import main
from omniq.errors import ConfigError
from omniq.study.design.tuning import parse_tune
from omniq.study.report.tuning import write_tuning
from omniq.study.run.engine import EngineOptions
from omniq.study.run.store import JobStore
from omniq.study.tuning import run_tuning


@pytest.fixture(scope="module")
def tune_json(tmp_path_factory) -> dict:
    """A tune.json of conventional and fuzzy, as `omniq tune` writes it (on the stand-in engine)."""
    folder = tmp_path_factory.mktemp("tune")
    spec = parse_tune(grid(), "spec.json")
    write_tuning(
        run_tuning(spec, JobStore(folder / "store"), EngineOptions(workers=1), run=FakeEngine()), folder / "t"
    )
    return json.loads((folder / "t" / "tune.json").read_text())


def _set(data: dict, path: str, value: object) -> dict:
    data = copy.deepcopy(data)
    *parents, last = path.split(".")
    place = data
    for key in parents:
        place = place[key]
    if value is KeyError:
        del place[last]
    else:
        place[last] = value
    return data


# (case, the change (a key path and its value; KeyError: removed), what the one line says)
MALFORMED = [
    ("format_version 99", ("format_version", 99), "format version 99 is newer than this omniq reads (2)"),
    ("format_version as text", ("format_version", "1"), "format_version must be a whole number"),
    ("methods as a list", ("methods", ["fuzzy"]), "methods is a list, not an object"),
    ("no methods key", ("methods", KeyError), "not an omniq tune.json (no 'methods')"),
    ("no methods at all", ("methods", {}), "methods is empty: the tuning tuned no method"),
    ("a method called sarsa", ("methods.sarsa", {"best": None}), "methods names 'sarsa', not one of omniq's"),
    ("spec.training as a list", ("spec.training", [1]), "spec.training is a list, not an object"),
    ("no spec", ("spec", KeyError), "not an omniq tune.json (no 'spec')"),
    ("no spec.training", ("spec.training", KeyError), "(no 'spec.training')"),
    ("a method as a list", ("methods.fuzzy", []), "methods.fuzzy is a list, not an object"),
    ("a best without q", ("methods.fuzzy.best.q", KeyError), "(no 'methods.fuzzy.best.q')"),
    (
        "a q setting as text",
        ("methods.fuzzy.best.q.discount", "high"),
        "methods.fuzzy.best.q.discount must be a number",
    ),
    (
        "a q setting it has not",
        ("methods.fuzzy.best.q.alpha", 0.1),
        "unknown key 'methods.fuzzy.best.q.alpha'",
    ),
    ("a q setting out of range", ("methods.fuzzy.best.q.discount", 7), "discount"),
]


@pytest.mark.parametrize("case, change, message", MALFORMED, ids=[r[0] for r in MALFORMED])
def test_a_malformed_tune_json_is_refused_naming_the_key(
    case, change, message, tune_json, tmp_path, capsys
) -> None:
    path = tmp_path / "tune.json"
    path.write_text(json.dumps(_set(tune_json, *change)))
    argv = [
        "reproduce",
        "--dry-run",
        "--variants",
        "main",
        "--tuned",
        str(path),
        "--out",
        str(tmp_path / "o"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "internal error" not in err, err


@pytest.mark.parametrize(
    "options",
    [["--variants", "resolution", "--budget-steps", "100", "--checkpoint-every", "50"], ["--only", "fql"]],
    ids=["--variants resolution", "--only fql"],
)
def test_a_tune_json_no_variant_of_the_study_would_use_is_refused(
    options, tune_json, tmp_path, capsys
) -> None:
    path = tmp_path / "tune.json"
    path.write_text(json.dumps(tune_json))
    assert main(["reproduce", "--dry-run", *options, "--tuned", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "tuned conventional, fuzzy, none of this study's variants" in err and "change nothing" in err, err


# -- a tuning spec's values through the command line's bounds --------------------------------------
SPEC_BOUNDS = [
    (
        "target_time_limit 1e300 s",
        {"task": {"target_time_limit": 1e300}},
        r"target_time_limit must lie in \(0, 3600\]",
    ),
    (
        "budget_steps 10**11",
        {"training": {"budget_steps": 10**11}},
        r"budget_steps must lie in \[1, 1000000000\]",
    ),
    (
        "an arena too small for the validation sets",
        {"task": {"arena_half_size": 0.5}},
        "is outside the 1 m arena",
    ),
]


@pytest.mark.parametrize("case, changes, message", SPEC_BOUNDS, ids=[r[0] for r in SPEC_BOUNDS])
def test_a_tuning_spec_takes_what_the_command_line_takes(case, changes, message) -> None:
    with pytest.raises(ConfigError, match=f"spec.json: .*{message}"):
        parse_tune(grid(**changes), "spec.json")
