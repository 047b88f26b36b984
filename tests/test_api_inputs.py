"""Issue 33, internal errors: the Python API checks what it is given where it enters, as the command
line does, with a ConfigError (a ValueError) or a TypeError naming the argument and what it accepts,
before anything runs or is written; a policy's output that is no twist is refused with its step."""

from __future__ import annotations

import numpy as np
import pytest

import omniq
from omniq.errors import ConfigError
from omniq.learning.config import QLearningConfig
from omniq.learning.oracle import Oracle
from omniq.study.external import evaluate_controller
from omniq.task.env import TaskConfig, make_env
from omniq.task.evaluation import TestSet as SetOfTargets
from omniq.task.evaluation import evaluate
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig

ONE = [SetOfTargets("A", ((1.5, 0.0),))]  # beyond the goal radius: a few steps at least


def _nothing_written(tmp_path) -> None:
    assert list(tmp_path.iterdir()) == []


# (case, the arguments, the error, what its message says)
EVALUATE_CONTROLLER = [
    ("seed=-1", dict(seed=-1), ConfigError, r"seed must lie in \[0, 4294967295\], got -1"),
    ("a seed of 2**40", dict(seed=2**40), ConfigError, "seed must lie in"),
    ("a seed given as text", dict(seed="3"), ConfigError, "seed must be a whole number"),
    ("a float seed", dict(seed=1.5), ConfigError, "seed must be a whole number"),
    ("test_sets=[]", dict(test_sets=[]), ConfigError, "test_sets must hold at least one TestSet"),
    ("test_sets as text", dict(test_sets="Test1"), TypeError, "test_sets must be a list of TestSet"),
    ("a set that is no TestSet", dict(test_sets=[((1, 0),)]), TypeError, r"test_sets\[0\] must be a TestSet"),
    ("two sets of one name", dict(test_sets=ONE * 2), ConfigError, "name 'A' given twice"),
    ("task as text", dict(task="fast"), TypeError, "task must be a TaskConfig or None"),
    ("model as a number", dict(model=3), TypeError, "model must be a path to an MJCF file"),
    ("log_dir as a number", dict(log_dir=3), TypeError, "log_dir must be a folder's path, or None"),
    ("label as a number", dict(label=3), TypeError, "label must be text"),
    ("metadata as a list", dict(metadata=[1]), TypeError, "metadata must be a dict"),
    ("oracle as text", dict(oracle="oracle"), TypeError, "oracle must be a JobRecord"),
]


@pytest.mark.parametrize(
    "case, options, error, message", EVALUATE_CONTROLLER, ids=[r[0] for r in EVALUATE_CONTROLLER]
)
def test_evaluate_controller_checks_its_arguments_before_anything_is_written(
    case, options, error, message, tmp_path
) -> None:
    options = {"test_sets": ONE, "log_dir": tmp_path / "logs", **options}
    with pytest.raises(error, match=message):
        evaluate_controller(Oracle(), **options)
    _nothing_written(tmp_path)


MAKE_ENV = [
    ('task="fast"', dict(task="fast"), TypeError, "task must be a TaskConfig or None, got str 'fast'"),
    ('partition="fine"', dict(partition="fine"), TypeError, "partition must be a FuzzyPartition or None"),
    (
        'targets="abc"',
        dict(targets="abc"),
        ConfigError,
        r"targets must be a non-empty list of \[x, y\] pairs",
    ),
    ("targets=[]", dict(targets=[]), ConfigError, "targets must be a non-empty list"),
    ("targets of three numbers", dict(targets=[[1, 2, 3]]), ConfigError, "targets must be a non-empty list"),
    ("a NaN target", dict(targets=[[float("nan"), 0]]), ConfigError, "targets must be finite numbers"),
    ("noise_seed=-1", dict(noise_seed=-1), ConfigError, "noise_seed must lie in"),
    ("model as a list", dict(model=["m.xml"]), TypeError, "model must be a path"),
]


@pytest.mark.parametrize("case, options, error, message", MAKE_ENV, ids=[r[0] for r in MAKE_ENV])
def test_make_env_checks_its_arguments(case, options, error, message) -> None:
    with pytest.raises(error, match=message):
        make_env(**options)


TEST_SETS = [
    (
        'targets="abc"',
        ("A", "abc"),
        ConfigError,
        r"TestSet 'A': targets must be a non-empty list of \[x, y\]",
    ),
    ("no targets", ("A", ()), ConfigError, "must be a non-empty list"),
    ("an infinite target", ("A", ((float("inf"), 0),)), ConfigError, "must be finite numbers"),
    ("a name that is a number", (7, ((1, 0),)), TypeError, "TestSet name must be text"),
    ("a name that is a path", ("a/b", ((1, 0),)), ConfigError, "holds a path separator"),
]


@pytest.mark.parametrize("case, arguments, error, message", TEST_SETS, ids=[r[0] for r in TEST_SETS])
def test_a_test_set_checks_its_name_and_targets(case, arguments, error, message) -> None:
    with pytest.raises(error, match=message):
        SetOfTargets(*arguments)


def test_a_test_set_holds_its_targets_as_float_pairs() -> None:
    assert SetOfTargets("A", [[1, 0], np.array([0.5, 0.25])]).targets == ((1.0, 0.0), (0.5, 0.25))


EVALUATE = [
    ("a test set given as a list", dict(test_set=[(1.0, 0.0)]), TypeError, "test_set must be a TestSet"),
    ("seed=-1", dict(seed=-1), ConfigError, "seed must lie in"),
    ("task as text", dict(task="fast"), TypeError, "task must be a TaskConfig"),
    (
        "a controller of no kind",
        dict(controller="oracle"),
        TypeError,
        "controller must be an omniq controller",
    ),
]


@pytest.mark.parametrize("case, options, error, message", EVALUATE, ids=[r[0] for r in EVALUATE])
def test_evaluate_checks_its_arguments(case, options, error, message) -> None:
    options = {"controller": Oracle(), "test_set": ONE[0], **options}
    with pytest.raises(error, match=message):
        evaluate(options.pop("controller"), options.pop("test_set"), **options)


TRAIN = [
    (
        "a dict for the config",
        lambda: train({"method": "fuzzy"}),
        TypeError,
        "config must be a TrainingConfig",
    ),
    (
        "progress that is no callable",
        lambda: train(TrainingConfig(), progress=3),
        TypeError,
        "progress must be",
    ),
    ("seed=-1", lambda: TrainingConfig(seed=-1), ConfigError, r"seed must lie in \[0, 4294967295\]"),
    ("task as text", lambda: TrainingConfig(task="fast"), TypeError, "task must be a TaskConfig"),
    ("q as a dict", lambda: TrainingConfig(q={"discount": 0.9}), TypeError, "q must be a QLearningConfig"),
    (
        "10**11 budget steps",
        lambda: TrainingConfig(budget_steps=10**11),
        ConfigError,
        r"in \[1, 1000000000\]",
    ),
    (
        "a target time limit of 1e300 s",
        lambda: TaskConfig(target_time_limit=1e300),
        ConfigError,
        r"\(0, 3600\]",
    ),
]


@pytest.mark.parametrize("case, call, error, message", TRAIN, ids=[r[0] for r in TRAIN])
def test_training_checks_its_inputs(case, call, error, message) -> None:
    with pytest.raises(error, match=message):
        call()


def test_the_command_line_and_the_api_share_one_bound() -> None:
    from omniq import inputs
    from omniq.cli.common import SEED, TARGET_TIME_LIMIT
    from omniq.cli.train import BUDGET_STEPS

    for option, bound in ((SEED, inputs.SEED), (TARGET_TIME_LIMIT, inputs.TARGET_TIME_LIMIT)):
        assert (option.low, option.high, option.open_low, str(option)) == (
            bound.low,
            bound.high,
            bound.open_low,
            str(bound),
        )
    assert (BUDGET_STEPS.low, BUDGET_STEPS.high) == (inputs.BUDGET_STEPS.low, inputs.BUDGET_STEPS.high)
    assert QLearningConfig()  # the defaults pass every bound


# -- a policy's output ----------------------------------------------------------------------------
gymnasium = pytest.importorskip("gymnasium")  # evaluate_policy: the gym extra


def _after(steps: int, then):
    calls = []

    def policy(observation):
        calls.append(1)
        return then if len(calls) > steps else np.zeros(3)

    return policy


POLICIES = [
    ("a dict", _after(0, {"vx": 1.0}), "at step 1 must give 3 finite twist numbers, got dict {'vx': 1.0}"),
    ("a string", _after(0, "forward"), "at step 1 must give 3 finite twist numbers, got str 'forward'"),
    ("None", _after(0, None), "at step 1 must give 3 finite twist numbers, got NoneType None"),
    ("two numbers", _after(0, [0.1, 0.2]), "at step 1 must give 3 finite twist numbers, got list [0.1, 0.2]"),
    (
        "NaN at step 4",
        _after(3, [float("nan"), 0.0, 0.0]),
        "at step 4 must give 3 finite twist numbers, got list [nan",
    ),
]


@pytest.mark.parametrize("case, policy, message", POLICIES, ids=[r[0] for r in POLICIES])
def test_a_policy_whose_output_is_no_twist_is_refused_with_its_step(case, policy, message) -> None:
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("(", r"\(")):
        omniq.evaluate_policy(policy, test_sets=ONE, log_dir=None)


def test_evaluate_policy_checks_its_arguments_before_the_oracle_runs(tmp_path) -> None:
    with pytest.raises(TypeError, match="policy must be a callable"):
        omniq.evaluate_policy("ppo.zip", log_dir=tmp_path / "logs")
    with pytest.raises(ConfigError, match="seed must lie in"):
        omniq.evaluate_policy(lambda obs: np.zeros(3), seed=-1, test_sets=ONE, log_dir=tmp_path / "logs")
    with pytest.raises(ConfigError, match="test_sets must hold at least one"):
        omniq.evaluate_policy(lambda obs: np.zeros(3), test_sets=[], log_dir=tmp_path / "logs")
    _nothing_written(tmp_path)
