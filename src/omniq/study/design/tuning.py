"""`omniq tune SPEC`: each method at its best, its Q-learning hyperparameters tuned on the validation sets.

A tuning spec (JSON, or TOML where Python has `tomllib`) names the methods, the seeds of every
trial, the search space, the sampler, how many validation sets score a trial, and the training
settings every method shares (so every method gets the same budget)::

    {"name": "lr-and-discount", "methods": ["conventional", "fuzzy", "fql"], "seeds": 5,
     "sampler": "grid", "validation_sets": 4,
     "training": {"max_episodes": 600, "continuation_episodes": 100},
     "space": {"learning_rate": [0.05, 0.1, 0.2], "discount": [0.8, 0.9, 0.95]}}

    {"name": "tpe", "methods": ["conventional", "fuzzy"], "seeds": 3, "sampler": "tpe",
     "trials": 24, "batch": 4, "seed": 0, "validation_sets": 4,
     "training": {"max_episodes": 600, "continuation_episodes": 100},
     "space": {"learning_rate": {"low": 0.01, "high": 0.5, "log": true}, "discount": [0.7, 0.99]}}

Keys (the first three are required):

- `methods`: study variants (`omniq.study.design.study`: conventional, fuzzy, fql, the blends,
  the finer grids); each is tuned on its own, over the same space, with the same settings.
- `seeds`: policies per trial, an integer in [3, 100]: seeds 0..N-1 (each method's trial at the
  defaults and the re-scoring of its top 3 on seeds N..N+4: `omniq.study.design.rescoring`).
- `space`: per hyperparameter (`TUNABLE`: the `QLearningConfig` fields learning_rate, discount,
  epsilon_start, epsilon_decay, epsilon_floor, continuation_epsilon_start) its values: for the grid
  sampler a non-empty list of distinct numbers in [0, 1]; for tpe a range, `[low, high]` or
  `{"low": L, "high": H, "log": true}` (log: sampled on a log scale, needs L > 0). A
  hyperparameter left out keeps `QLearningConfig`'s default.
- `sampler`: "grid" (default: every combination of the lists, per method) or "tpe" (Optuna's TPE,
  the `tune` extra: `pip install -e ".[tune]"`), with `trials` (per method, 1..1000) proposed in
  rounds of `batch` (default 4) per method through ask and tell: each round's jobs, of every
  method, run on the engine together, then their scores are told. `seed` (default 0) seeds the
  sampler, so the same spec proposes the same trials again, and a rerun finds them in the store.
  `startup_trials` (default 10, Optuna's, or `trials` - 1 where that is fewer): the trials per
  method proposed at random before TPE's model proposes the rest; it must be below `trials`.
- `validation_sets`: how many of the 16 shipped validation sets (`omniq.task.target_sets`,
  seed 2, disjoint from the test sets) score a trial: 1..16, default 4, the first ones.
- `training`: settings passed to `TrainingConfig` as they are (`max_episodes`,
  `continuation_episodes`, and any other field it has but those the tuner sets: method, seed,
  blend, q, task, the state grid, model), the same for every method and trial.
- `task`: `TaskConfig` settings (e.g. `target_time_limit`), the same for every job; default none.
- `log`: write episode logs (default false: a trial needs only the scores).
- `name`: shown in the outputs (default the file's stem).

A trial is one method with one set of values, trained and evaluated with every seed: `seeds` policy
jobs (`JobSpec`) whose test sets are the validation sets. Its key is a hash of its jobs' keys, so
the same spec gives the same trial keys.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from pathlib import Path

from omniq.errors import ConfigError, OmniqError
from omniq.inputs import json_number, read_input
from omniq.learning.config import QLearningConfig, check_field_types
from omniq.sim.physics import OmniPhysics
from omniq.study.base.jobspec import JobSpec
from omniq.study.design.study import BLENDS, GRIDS, MAIN, Variant
from omniq.task.env import TaskConfig, check_task
from omniq.task.evaluation import TestSet, check_targets
from omniq.task.target_sets import SHIPPED_SETS, shipped_generated_sets
from omniq.task.training import TrainingConfig

TUNABLE = (
    "learning_rate",
    "discount",
    "epsilon_start",
    "epsilon_decay",
    "epsilon_floor",
    "continuation_epsilon_start",
)
SAMPLERS = ("grid", "tpe")
SPEC_KEYS = (
    "name",
    "methods",
    "seeds",
    "sampler",
    "space",
    "validation_sets",
    "training",
    "task",
    "log",
    "seed",
    "trials",
    "batch",
    "startup_trials",
)
TPE_KEYS = ("trials", "batch", "seed", "startup_trials")
OWN_TRAINING = ("method", "seed", "blend", "q", "task", "n_distance", "n_angle", "model")  # the tuner's
TRAINING_KEYS = tuple(f.name for f in fields(TrainingConfig) if f.name not in OWN_TRAINING)
VARIANTS = {v.name: v for v in MAIN + BLENDS + GRIDS}
MIN_SEEDS, MAX_SEEDS = 3, 100
MAX_TRIALS = 1000  # per method
MAX_JOBS = 100_000  # jobs of one tuning, all methods, trials and seeds together (counted before any is built)
DEFAULT_BATCH = 4
DEFAULT_STARTUP = 10  # Optuna's own n_startup_trials (capped below `trials`)
DEFAULT_VALIDATION_SETS = 4
RESCORE_TOP, RESCORE_SEEDS = 3, 5  # per method its top trials, re-scored on fresh seeds (`rescoring`)


@dataclass(frozen=True)
class Range:
    """A tpe hyperparameter's range."""

    low: float
    high: float
    log: bool = False

    def as_dict(self) -> dict:
        return {"low": self.low, "high": self.high, "log": self.log}


@dataclass(frozen=True)
class Trial:
    """One method with one set of hyperparameter values, and its jobs (one per seed)."""

    method: str
    values: tuple[tuple[str, float], ...]
    jobs: tuple[JobSpec, ...]

    @cached_property
    def key(self) -> str:
        """A hash of the trial's jobs' keys: what decides its scores."""
        text = json.dumps([job.key for job in self.jobs])
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def label(self) -> str:
        """e.g. "fuzzy learning_rate=0.1, discount=0.9" (or "fuzzy defaults")."""
        shown = ", ".join(f"{k}={v:.4g}" for k, v in self.values) or "defaults"
        return f"{self.method} {shown}"


@dataclass(frozen=True)
class TuneSpec:
    """A parsed, validated tuning spec (see the module docstring)."""

    name: str
    methods: tuple[str, ...]
    seeds: int
    space: dict[str, tuple[float, ...] | Range]
    sampler: str = "grid"
    validation_sets: int = DEFAULT_VALIDATION_SETS
    training: dict[str, object] = field(default_factory=dict)
    task: dict[str, object] = field(default_factory=dict)
    log: bool = False
    seed: int = 0
    trials: int = 0  # tpe: trials per method
    batch: int = DEFAULT_BATCH  # tpe: trials per method and round
    model: str | None = None
    startup_trials: int = 0  # tpe: trials per method proposed at random before TPE's model proposes

    @cached_property
    def task_config(self) -> TaskConfig:
        return TaskConfig(**self.task)

    @cached_property
    def sets(self) -> tuple[TestSet, ...]:
        """The validation sets that score every trial."""
        return tuple(shipped_generated_sets("validation")[: self.validation_sets])

    def trial(self, method: str, values: dict[str, float], seeds: range | None = None) -> Trial:
        """The trial of `method` with `values` (the others at their defaults), seeds 0..N-1 or `seeds`."""
        variant: Variant = VARIANTS[method]
        values = {name: float(values[name]) for name in self.space}  # the space's order
        try:
            q = QLearningConfig(**values)
        except ConfigError as exc:
            raise ConfigError(f"trial {method} {values}: {exc}") from None
        task = self.task_config
        jobs = tuple(
            JobSpec(
                method,
                seed,
                task,
                self.sets,
                variant.training(seed, task, self.model, q=q, **self.training),
                self.model,
                self.log,
            )
            for seed in seeds or range(self.seeds)
        )
        return Trial(method, tuple(values.items()), jobs)

    def grid_trials(self) -> list[Trial]:
        """Every trial of the grid sampler: per method (in the spec's order) every combination of the
        lists (the first hyperparameter varying slowest)."""
        if self.sampler != "grid":
            raise ValueError("grid_trials is for the grid sampler")
        names = list(self.space)
        combos = list(itertools.product(*(self.space[n] for n in names)))
        return [self.trial(m, dict(zip(names, combo))) for m in self.methods for combo in combos]

    @property
    def trials_per_method(self) -> int:
        """How many trials each method gets."""
        if self.sampler == "grid":  # the defaults' trial aside (`rescoring.tuning_trials`)
            return math.prod(len(values) for values in self.space.values())
        return self.trials

    def identity(self) -> dict:
        """The spec as JSON (what trials.json and tune.json record)."""
        space = {k: v.as_dict() if isinstance(v, Range) else list(v) for k, v in self.space.items()}
        data = {
            "name": self.name,
            "methods": list(self.methods),
            "seeds": self.seeds,
            "sampler": self.sampler,
            "space": space,
            "validation_sets": [s.name for s in self.sets],
            "training": self.training,
            "task": self.task,
            "log": self.log,
        }
        if self.sampler == "tpe":
            data.update({key: getattr(self, key) for key in TPE_KEYS})
        return json.loads(json.dumps(data))


# -- parsing ------------------------------------------------------------------------------------
def _integer(data: dict, key: str, low: int, high: int, default: int, source: str) -> int:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(f"{source}: {key} must be an integer in [{low}, {high}], got {value!r}"[:200])
    return value


def _number_in_unit(value: object, where: str) -> float:
    try:
        number = float(json_number(value, where))
    except OmniqError as exc:
        raise ConfigError(str(exc)) from None
    if not 0.0 <= number <= 1.0:
        raise ConfigError(f"{where} must lie in [0, 1], got {value!r}")
    return number


def _grid_values(name: str, values: object, source: str) -> tuple[float, ...]:
    where = f"{source}: space.{name}"
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where} must be a non-empty list of numbers for the grid sampler")
    numbers = tuple(_number_in_unit(v, where) for v in values)
    if len(set(numbers)) != len(numbers):
        raise ConfigError(f"{where} lists a value twice")
    return numbers


def _range(name: str, value: object, source: str) -> Range:
    where = f"{source}: space.{name}"
    log = False
    if isinstance(value, dict):
        unknown = sorted(set(value) - {"low", "high", "log"})
        if unknown or "low" not in value or "high" not in value:
            raise ConfigError(f"{where} must be [low, high] or {{'low': L, 'high': H, 'log': true|false}}")
        log = value.get("log", False)
        if not isinstance(log, bool):
            raise ConfigError(f"{where}.log must be true or false")
        low, high = value["low"], value["high"]
    elif isinstance(value, list) and len(value) == 2:
        low, high = value
    else:
        raise ConfigError(
            f"{where} must be a range for the tpe sampler: [low, high] or {{'low', 'high', 'log'}}"
        )
    low, high = _number_in_unit(low, f"{where} low"), _number_in_unit(high, f"{where} high")
    if not low < high:
        raise ConfigError(f"{where}: low must be below high, got [{low:g}, {high:g}]")
    if log and low <= 0:
        raise ConfigError(f"{where}: a log range needs low > 0, got {low:g}")
    return Range(low, high, log)


def _settings(data: dict, key: str, cls: type, allowed: tuple[str, ...], source: str) -> dict:
    settings = data.get(key, {})
    if not isinstance(settings, dict):
        raise ConfigError(f"{source}: {key} must be an object of setting: value")
    unknown = sorted(set(settings) - set(allowed))
    if unknown:
        raise ConfigError(f"{source}: unknown {key} setting {unknown[0]!r}; known: {', '.join(allowed)}")
    try:
        check_field_types(cls, settings, f"{key}.")
    except OmniqError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    return settings


def _methods(data: dict, source: str) -> tuple[str, ...]:
    methods = data["methods"]
    if (
        not isinstance(methods, list)
        or not methods
        or not all(isinstance(m, str) and m in VARIANTS for m in methods)
    ):
        raise ConfigError(f"{source}: methods must be a non-empty list of {', '.join(VARIANTS)}")
    if len(set(methods)) != len(methods):
        raise ConfigError(f"{source}: methods names a method twice")
    return tuple(methods)


def _space(data: dict, sampler: str, source: str) -> dict:
    """The spec's space: each hyperparameter's values (grid) or range (tpe)."""
    if sampler == "grid":
        extra = [k for k in TPE_KEYS if k in data]
        if extra:
            raise ConfigError(
                f"{source}: {extra[0]} is for the tpe sampler; the grid sampler runs every combination"
            )
    space_data = data["space"]
    if not isinstance(space_data, dict) or not space_data:
        raise ConfigError(f"{source}: space must be a non-empty object of hyperparameter: values")
    for name in space_data:
        if name not in TUNABLE:
            raise ConfigError(f"{source}: unknown hyperparameter space.{name}; tunable: {', '.join(TUNABLE)}")
    parse = _grid_values if sampler == "grid" else _range
    return {name: parse(name, values, source) for name, values in space_data.items()}


def _sampling(data: dict, sampler: str, space: dict, source: str) -> tuple[int, int, int, int, int]:
    """(trials, batch, seed, startup_trials, trials per method) of the sampler (tpe's keys; the grid's count)."""
    if sampler != "tpe":
        count = math.prod(len(values) for values in space.values())
        if count > MAX_TRIALS:
            raise ConfigError(f"{source}: the grid has {count:,} trials per method, more than {MAX_TRIALS}")
        return 0, DEFAULT_BATCH, 0, 0, count
    if "trials" not in data:
        raise ConfigError(f"{source}: trials is missing (the tpe sampler's trials per method)")
    trials = _integer(data, "trials", 1, MAX_TRIALS, 0, source)
    batch = _integer(data, "batch", 1, MAX_TRIALS, DEFAULT_BATCH, source)
    seed = _integer(data, "seed", 0, 2**32 - 1, 0, source)
    startup = _integer(data, "startup_trials", 0, MAX_TRIALS, min(DEFAULT_STARTUP, trials - 1), source)
    if startup >= trials:  # TPE proposes only after its start-up trials: none would be TPE's
        raise ConfigError(f"{source}: startup_trials ({startup}) must be below trials ({trials})")
    return trials, batch, seed, startup, trials


def parse_tune(data: object, source: str, model: str | None = None) -> TuneSpec:
    """A validated `TuneSpec` from a parsed spec; ConfigError (one line) naming the bad key."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a tuning spec is an object with {', '.join(SPEC_KEYS)}")
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise ConfigError(f"{source}: unknown key {unknown[0]!r}; a tuning spec has {', '.join(SPEC_KEYS)}")
    for required in ("methods", "seeds", "space"):
        if required not in data:
            raise ConfigError(f"{source}: {required} is missing")
    methods = _methods(data, source)
    seeds = _integer(data, "seeds", MIN_SEEDS, MAX_SEEDS, 0, source)
    sampler = data.get("sampler", "grid")
    if sampler not in SAMPLERS:
        raise ConfigError(f"{source}: sampler must be one of {', '.join(SAMPLERS)}, got {sampler!r}"[:200])
    space = _space(data, sampler, source)
    trials, batch, seed, startup, per_method = _sampling(data, sampler, space, source)
    per_method += sampler == "grid"  # the grid's and (at most) the defaults' trial
    jobs = len(methods) * (per_method * seeds + RESCORE_TOP * RESCORE_SEEDS)
    if jobs > MAX_JOBS:
        raise ConfigError(
            f"{source}: {jobs:,} jobs ({len(methods)} methods x ({per_method:,} trials x {seeds} seeds + "
            f"{RESCORE_TOP} x {RESCORE_SEEDS} re-scoring)), more than {MAX_JOBS:,}"
        )
    validation = _integer(data, "validation_sets", 1, SHIPPED_SETS, DEFAULT_VALIDATION_SETS, source)
    training = _settings(data, "training", TrainingConfig, TRAINING_KEYS, source)
    task = _settings(data, "task", TaskConfig, tuple(f.name for f in fields(TaskConfig)), source)
    log = data.get("log", False)
    if not isinstance(log, bool):
        raise ConfigError(f"{source}: log must be true or false")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{source}: name must be text")
    settings = (validation, training, task, log, seed, trials, batch, model, startup)
    spec = TuneSpec(name, methods, seeds, space, sampler, *settings)
    try:  # every setting through its configuration, on one trial, before any work
        check_targets(list(spec.sets), spec.task_config)  # an arena too small for the validation sets
        spec.trial(methods[0], {n: v[0] if isinstance(v, tuple) else v.low for n, v in space.items()})
    except OmniqError as exc:  # ConfigError, and a target outside the arena
        raise ConfigError(f"{source}: {exc}") from None
    except TypeError as exc:  # a setting a configuration does not take
        raise ConfigError(f"{source}: {exc}") from None
    return spec


def load_tune(path: str | Path, model: str | None = None) -> TuneSpec:
    """Read and validate a tuning spec file (.json, or .toml where Python has tomllib)."""
    spec = parse_tune(read_input(path, "tuning spec"), str(path), model)
    if spec.task:  # a task the simulator refuses (a control period of no whole number of steps)
        physics = OmniPhysics.load(model, faults=spec.task_config.faults)
        try:
            check_task(spec.task_config, physics)
        except OmniqError as exc:
            raise ConfigError(f"{path}: task: {exc}") from None
    return spec
