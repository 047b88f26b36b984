"""One way to read settings (`omniq.inputs.Spec`): each kind of refusal is one line naming the key by
its path, the same words from a sweep spec, a tuning spec and a policy.json's config, exit 2 at the
command line."""

from __future__ import annotations

import json

import pytest

from omniq.cli import main
from omniq.errors import ConfigError
from omniq.inputs import SEED, Bound, Spec, read_fields
from omniq.learning.config import QLearningConfig
from omniq.study.design.sweep import parse_sweep
from omniq.study.design.tuning import parse_tune
from omniq.task.training import TrainingConfig

KEYS = ("seeds", "sampler", "methods", "log", "name", "training")
SEEDS = Bound(int, 1, 100)

# (kind of refusal, the object, how it is read, the one line)
REFUSALS = [
    (
        "not an object",
        [1],
        lambda s: s,
        f"f.json: the file must be an object with {', '.join(KEYS)}, got [1]",
    ),
    ("an unknown key", {"colour": 1}, lambda s: s, f"f.json: unknown key 'colour'; known: {', '.join(KEYS)}"),
    ("a missing key", {}, lambda s: s.require("seeds"), "f.json: seeds is missing"),
    (
        "a number of the wrong kind",
        {"seeds": True},
        lambda s: s.number("seeds", SEEDS),
        "f.json: seeds must be a whole number in [1, 100], got True",
    ),
    (
        "a number out of range",
        {"seeds": 0},
        lambda s: s.number("seeds", SEEDS),
        "f.json: seeds must lie in [1, 100], got 0",
    ),
    (
        "not one of the choices",
        {"sampler": "random"},
        lambda s: s.choice("sampler", ("grid", "tpe")),
        "f.json: sampler must be one of grid, tpe, got 'random'",
    ),
    (
        "a choice given twice",
        {"methods": ["fuzzy", "fuzzy"]},
        lambda s: s.choices("methods", ("fuzzy", "fql")),
        "f.json: methods names 'fuzzy' twice",
    ),
    (
        "a flag that is no boolean",
        {"log": "yes"},
        lambda s: s.flag("log", False),
        "f.json: log must be true or false, got 'yes'",
    ),
    ("blank text", {"name": " "}, lambda s: s.text("name", "x"), "f.json: name must be text, got ' '"),
    (
        "an unknown key of a part",
        {"training": {"warp": 1}},
        lambda s: s.part("training", ("max_episodes",)),
        "f.json: unknown key 'training.warp'; known: max_episodes",
    ),
    (
        "a field of the wrong type",
        {"training": {"max_episodes": 2.5}},
        lambda s: s.part("training", ("max_episodes",)).fields(TrainingConfig),
        "f.json: training.max_episodes must be a whole number, got 2.5",
    ),
]


@pytest.mark.parametrize("case, data, read, message", REFUSALS, ids=[r[0] for r in REFUSALS])
def test_each_kind_of_refusal_is_one_line_naming_the_key(case, data, read, message) -> None:
    with pytest.raises(ConfigError) as caught:
        read(Spec(data, "f.json", KEYS))
    assert str(caught.value) == message


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("seed", "3", "a whole number"),
        ("seed", 10**400, "a whole number"),
        ("curriculum", 1, "true or false"),
        ("method", 3, "text"),
        ("model", 3, "text or null"),
        ("checkpoint_every", 1.5, "a whole number or null"),
        ("checkpoint_at", [100, 2.5], "a list of whole numbers or null"),
        ("distance_breakpoints", ["2", 6], "a list of numbers or null"),
        ("q", [], "an object"),
    ],
)
def test_every_field_type_is_read_by_its_kind(field, value, expected) -> None:
    with pytest.raises(ConfigError, match=rf"^config\.{field} must be {expected}, got "):
        read_fields(TrainingConfig, {field: value}, "", "config.")


def test_what_a_field_type_allows_is_read_as_it_is() -> None:
    settings = {"seed": 3, "model": None, "checkpoint_at": [100, 200], "curriculum": False, "q": {}}
    assert read_fields(TrainingConfig, settings, "x") == settings
    assert read_fields(QLearningConfig, {"discount": 1}, "x") == {"discount": 1}  # an int is a number


def test_the_three_readers_say_the_same_words() -> None:
    """parse_sweep, parse_tune and TrainingConfig.from_dict refuse an unknown key, a number out of its
    range and a value of the wrong type alike."""
    sweep = {"methods": ["fuzzy"], "seeds": 1}
    tune = {"methods": ["fuzzy"], "seeds": 3, "space": {"learning_rate": [0.1]}}
    refusals = [
        (lambda: parse_sweep({**sweep, "colour": 1}, "s.json"), "s.json: unknown key 'colour'; known: name,"),
        (lambda: parse_tune({**tune, "colour": 1}, "t.json"), "t.json: unknown key 'colour'; known: name,"),
        (lambda: TrainingConfig.from_dict({"colour": 1}), "unknown key 'config.colour'; known: method,"),
        (lambda: parse_sweep({**sweep, "seeds": 0}, "s.json"), "s.json: seeds must lie in [1, 100], got 0"),
        (lambda: parse_tune({**tune, "seeds": 0}, "t.json"), "t.json: seeds must lie in [3, 100], got 0"),
        (lambda: TrainingConfig.from_dict({"seed": -1}), f"seed must lie in {SEED}, got -1"),
        (
            lambda: parse_sweep({**sweep, "fixed": {"discount": "high"}}, "s.json"),
            "s.json: fixed.discount must be a number, got 'high'",
        ),
        (
            lambda: parse_tune({**tune, "task": {"goal_radius": "high"}}, "t.json"),
            "t.json: task.goal_radius must be a number, got 'high'",
        ),
        (
            lambda: TrainingConfig.from_dict({"q": {"discount": "high"}}),
            "config.q.discount must be a number, got 'high'",
        ),
    ]
    for refuse, message in refusals:
        with pytest.raises(ConfigError) as caught:
            refuse()
        assert str(caught.value).startswith(message), (str(caught.value), message)


def test_from_dict_reads_back_what_to_dict_wrote() -> None:
    config = TrainingConfig(method="conventional", seed=7, checkpoint_at=(100, 300), budget_steps=400)
    assert TrainingConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config


@pytest.mark.parametrize(
    "command, spec, message",
    [
        ("sweep", {"methods": ["fuzzy"], "seeds": 1, "nominal": "no"}, "nominal must be true or false"),
        ("tune", {"methods": ["fuzzy"], "seeds": 3, "space": {"learning_rate": [2]}}, "must lie in [0, 1]"),
    ],
)
def test_the_command_line_refuses_in_one_line_with_exit_2(command, spec, message, tmp_path, capsys) -> None:
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    assert main([command, str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"omniq: error: {path}: ") and message in err[0], err
    assert not (tmp_path / "out").exists()
