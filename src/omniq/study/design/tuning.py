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
from omniq.inputs import SEED, UNIT, Bound, Spec, read_input
from omniq.learning.config import QLearningConfig
from omniq.sim.backends import Backend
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
    backend: Backend = Backend()  # the physics every job steps on (`omniq tune --backend`)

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
                backend=self.backend,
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
        if not self.backend.is_c:  # (MuJoCo C's tunings read as before)
            data["backend"] = self.backend.to_dict()
        return json.loads(json.dumps(data))


# -- parsing ------------------------------------------------------------------------------------
SEEDS = Bound(int, MIN_SEEDS, MAX_SEEDS)
TRIALS = Bound(int, 1, MAX_TRIALS)
STARTUP_TRIALS = Bound(int, 0, MAX_TRIALS)
VALIDATION_SETS = Bound(int, 1, SHIPPED_SETS)


def _grid_values(space: Spec, name: str) -> tuple[float, ...]:
    values = space.data[name]
    if not isinstance(values, list) or not values:
        raise space.error(f"space.{name} must be a non-empty list of numbers for the grid sampler")
    numbers = tuple(float(space.check(v, UNIT, name)) for v in values)
    if len(set(numbers)) != len(numbers):
        raise space.error(f"space.{name} lists a value twice")
    return numbers


def _range(space: Spec, name: str) -> Range:
    value = space.data[name]
    if isinstance(value, list) and len(value) == 2:
        value = {"low": value[0], "high": value[1]}
    elif not isinstance(value, dict):
        raise space.error(
            f"space.{name} must be a range for the tpe sampler: [low, high] or {{'low', 'high', 'log'}}"
        )
    bounds = Spec(value, space.source, ("low", "high", "log"), f"space.{name}.")
    bounds.require("low", "high")
    low, high = (float(bounds.number(key, UNIT)) for key in ("low", "high"))
    if not low < high:
        raise space.error(f"space.{name}: low must be below high, got [{low:g}, {high:g}]")
    log = bounds.flag("log", False)
    if log and low <= 0:
        raise space.error(f"space.{name}: a log range needs low > 0, got {low:g}")
    return Range(low, high, log)


def _space(spec: Spec, sampler: str) -> dict:
    """The spec's space: each hyperparameter's values (grid) or range (tpe)."""
    if sampler == "grid":
        extra = [k for k in TPE_KEYS if k in spec.data]
        if extra:
            raise spec.error(f"{extra[0]} is for the tpe sampler; the grid sampler runs every combination")
    space = spec.part("space", TUNABLE)
    if not space.data:
        raise spec.error("space must be a non-empty object of hyperparameter: values")
    parse = _grid_values if sampler == "grid" else _range
    return {name: parse(space, name) for name in space.data}


def _sampling(spec: Spec, sampler: str, space: dict) -> tuple[int, int, int, int, int]:
    """(trials, batch, seed, startup_trials, trials per method) of the sampler (tpe's keys; the grid's count)."""
    if sampler != "tpe":
        count = math.prod(len(values) for values in space.values())
        if count > MAX_TRIALS:
            raise spec.error(f"the grid has {count:,} trials per method, more than {MAX_TRIALS}")
        return 0, DEFAULT_BATCH, 0, 0, count
    spec.require("trials")
    trials = spec.number("trials", TRIALS)
    batch = spec.number("batch", TRIALS, DEFAULT_BATCH)
    seed = spec.number("seed", SEED, 0)
    startup = spec.number("startup_trials", STARTUP_TRIALS, min(DEFAULT_STARTUP, trials - 1))
    if startup >= trials:  # TPE proposes only after its start-up trials: none would be TPE's
        raise spec.error(f"startup_trials ({startup}) must be below trials ({trials})")
    return trials, batch, seed, startup, trials


def _check_size(spec: Spec, methods: int, per_method: int, seeds: int) -> None:
    jobs = methods * (per_method * seeds + RESCORE_TOP * RESCORE_SEEDS)
    if jobs > MAX_JOBS:
        raise spec.error(
            f"{jobs:,} jobs ({methods} methods x ({per_method:,} trials x {seeds} seeds + "
            f"{RESCORE_TOP} x {RESCORE_SEEDS} re-scoring)), more than {MAX_JOBS:,}"
        )


def parse_tune(data: object, source: str, model: str | None = None) -> TuneSpec:
    """A validated `TuneSpec` from a parsed spec, read by `omniq.inputs.Spec`: ConfigError (one line)
    naming the bad key."""
    spec = Spec(data, source, SPEC_KEYS)
    spec.require("methods", "seeds", "space")
    methods = spec.choices("methods", tuple(VARIANTS))
    seeds = spec.number("seeds", SEEDS)
    sampler = spec.choice("sampler", SAMPLERS, "grid")
    space = _space(spec, sampler)
    trials, batch, seed, startup, per_method = _sampling(spec, sampler, space)
    _check_size(spec, len(methods), per_method + (sampler == "grid"), seeds)  # grid: and the defaults' trial
    validation = spec.number("validation_sets", VALIDATION_SETS, DEFAULT_VALIDATION_SETS)
    training = spec.part("training", TRAINING_KEYS).fields(TrainingConfig)
    task = spec.part("task", [f.name for f in fields(TaskConfig)]).fields(TaskConfig)
    log = spec.flag("log", False)
    name = spec.text("name", Path(source).stem)
    settings = (validation, training, task, log, seed, trials, batch, model, startup)
    tune = TuneSpec(name, methods, seeds, space, sampler, *settings)
    try:  # every setting through its configuration, on one trial, before any work
        check_targets(list(tune.sets), tune.task_config)  # an arena too small for the validation sets
        tune.trial(methods[0], {n: v[0] if isinstance(v, tuple) else v.low for n, v in space.items()})
    except (OmniqError, TypeError) as exc:  # a ConfigError, a target outside the arena
        raise spec.error(str(exc)) from None
    return tune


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
