"""`omniq sweep SPEC`: how the verdict depends on the paper's silences and on an imperfect robot.

A sweep spec (JSON, or TOML where Python has `tomllib`) names the methods, the seeds, the test
sets, settings fixed for every cell, and one or more grids of parameters::

    {"name": "faults", "methods": ["conventional", "fuzzy", "fql"], "seeds": 5,
     "fixed": {"max_episodes": 600},
     "grids": [{"eval.floor_friction": [0.6, 0.3]}, {"floor_friction": [0.3]}]}

Each grid's cells are the product of its parameters' values; the sweep's cells are the union of
every grid's cells, plus the nominal cell (only the fixed settings) unless `"nominal": false`.
A parameter is a task setting (`control_period`, `max_speed`, `max_yaw_rate`, `linear_accel`,
`angular_accel`, `target_time_limit`, `goal_radius`, the reward weights), a training setting
(`max_episodes`, `continuation_episodes`, `distance_breakpoints`: the learner's membership
functions, e.g. `[[2, 6], [1, 8]]`), a Q-learning setting (`learning_rate`, `discount`, the epsilon
schedule, `explore_among`) or a fault (`omniq.sim.faults.Faults`: trained and evaluated under it);
`eval.<fault>` applies a fault only when the policies are evaluated, to policies trained on the
robot without it (the deployment question). Every cell is a small study of the named methods; all
cells' jobs go through the study engine together, so a sweep resumes after an interruption and
reuses any job that an earlier sweep or study computed with the same settings.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from omniq.errors import ConfigError, OmniqError
from omniq.inputs import Bound, Spec, read_input
from omniq.learning.config import QLearningConfig
from omniq.sim.backends import Backend
from omniq.sim.faults import Faults, check_qualifiers
from omniq.sim.physics import OmniPhysics
from omniq.study.base.jobspec import JobSpec
from omniq.study.design.study import BLENDS, GRIDS, MAIN, TEST_SETS, Variant, named_sets
from omniq.task.env import TaskConfig, check_task
from omniq.task.evaluation import TestSet, shipped_test_sets
from omniq.task.training import TrainingConfig

EVAL_PREFIX = "eval."
TASK_PARAMETERS = tuple(f.name for f in fields(TaskConfig) if f.name not in ("faults", "arena_half_size"))
TRAINING_PARAMETERS = ("max_episodes", "continuation_episodes", "distance_breakpoints")
Q_PARAMETERS = tuple(f.name for f in fields(QLearningConfig))
FAULT_PARAMETERS = tuple(f.name for f in fields(Faults))
PARAMETERS = (
    *TASK_PARAMETERS, *TRAINING_PARAMETERS, *Q_PARAMETERS, *FAULT_PARAMETERS, *(EVAL_PREFIX + f for f in FAULT_PARAMETERS)
)  # fmt: skip
SPEC_KEYS = ("name", "methods", "seeds", "test_sets", "fixed", "grid", "grids", "nominal", "log")
SEEDS = Bound(int, 1, 100)
VARIANTS = {v.name: v for v in MAIN + BLENDS + GRIDS}
MAX_CELLS = 500


def parameter_section(name: str) -> str:
    """Which configuration a sweep parameter sets: task, training, q, fault or eval_fault."""
    if name.startswith(EVAL_PREFIX) and name[len(EVAL_PREFIX) :] in FAULT_PARAMETERS:
        return "eval_fault"
    for section, names in (
        ("task", TASK_PARAMETERS),
        ("training", TRAINING_PARAMETERS),
        ("q", Q_PARAMETERS),
        ("fault", FAULT_PARAMETERS),
    ):
        if name in names:
            return section
    known = [*TASK_PARAMETERS, *TRAINING_PARAMETERS, *Q_PARAMETERS, *FAULT_PARAMETERS]
    raise ConfigError(
        f"unknown sweep parameter {name!r}; known: {', '.join(known)} (faults also as eval.NAME)"
    )


def parameter_default(name: str) -> object:
    """The value a parameter has when a sweep does not set it (the nominal configuration's)."""
    section = parameter_section(name)
    key = name[len(EVAL_PREFIX) :] if section == "eval_fault" else name
    if key == "distance_breakpoints":  # None in the configuration: the paper's sets
        return TrainingConfig().partition().distance_breakpoints
    default = {"task": TaskConfig(), "training": TrainingConfig(), "q": QLearningConfig()}.get(
        section, Faults()
    )
    return getattr(default, key)


@dataclass(frozen=True)
class Cell:
    """One point of a sweep: the settings it changes from the fixed ones (empty: the nominal cell)."""

    changes: tuple[tuple[str, object], ...] = ()

    @property
    def label(self) -> str:
        """e.g. "control_period=0.24, continuation_episodes=0", or "nominal"."""
        return ", ".join(f"{k}={_show(v)}" for k, v in self.changes) or "nominal"

    def settings(self, fixed: dict[str, object]) -> dict[str, object]:
        """The fixed settings with this cell's changes on top."""
        return {**fixed, **dict(self.changes)}

    def value(self, name: str, fixed: dict[str, object]) -> object:
        """The value parameter `name` has in this cell."""
        return self.settings(fixed).get(name, parameter_default(name))


def _show(value: object) -> str:
    return (
        ",".join(f"{v:g}" for v in value)
        if isinstance(value, (list, tuple))
        else f"{value:g}"
        if isinstance(value, float)
        else str(value)
    )


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep spec (see the module docstring)."""

    name: str
    methods: tuple[str, ...]
    seeds: int
    test_sets: tuple[str, ...] = TEST_SETS
    fixed: dict[str, object] = field(default_factory=dict)
    grids: tuple[dict[str, tuple], ...] = ()
    nominal: bool = True
    log: bool = True
    model: str | None = None
    backend: Backend = Backend()  # the physics every job steps on (`omniq sweep --backend`)

    def cells(self) -> list[Cell]:
        """Every cell (nominal first), each once, in the order of the grids."""
        found: dict[tuple, Cell] = {}
        if self.nominal:
            found[()] = Cell()
        for grid in self.grids:
            names = list(grid)
            for values in itertools.product(*(grid[n] for n in names)):
                changes = tuple((n, v) for n, v in zip(names, values) if Cell().value(n, self.fixed) != v)
                found.setdefault(changes, Cell(changes))
        return list(found.values())

    def variants(self) -> list[Variant]:
        """The learners of every cell."""
        return [VARIANTS[m] for m in self.methods]

    def selected_sets(self) -> tuple[TestSet, ...]:
        """The named test sets."""
        return named_sets(self.test_sets)

    def cell_specs(self, cell: Cell) -> tuple[dict[str, list[JobSpec]], JobSpec]:
        """The jobs of one cell: per method its seeds' jobs, and the cell's oracle job."""
        settings = cell.settings(self.fixed)
        parts: dict[str, dict[str, object]] = {
            "task": {},
            "training": {},
            "q": {},
            "fault": {},
            "eval_fault": {},
        }
        for name, value in settings.items():
            section = parameter_section(name)
            key = name[len(EVAL_PREFIX) :] if section == "eval_fault" else name
            parts[section][key] = list(value) if isinstance(value, (list, tuple)) else value
        try:
            check_qualifiers(parts["fault"])
            check_qualifiers(parts["eval_fault"], parts["fault"])
            faults = Faults.from_dict(parts["fault"])
            task = TaskConfig(**parts["task"], faults=faults)
            evaluated = replace(task, faults=Faults.from_dict({**parts["fault"], **parts["eval_fault"]}))
            q = QLearningConfig(**parts["q"])
        except (TypeError, ConfigError) as exc:
            raise ConfigError(f"cell {cell.label}: {exc}") from None
        sets = self.selected_sets()
        jobs: dict[str, list[JobSpec]] = {}
        for variant in self.variants():
            jobs[variant.name] = []
            for seed in range(self.seeds):
                training = variant.training(seed, task, self.model, q=q, **parts["training"])
                on = {"backend": self.backend}
                spec = JobSpec(variant.name, seed, task, sets, training, self.model, self.log, **on)
                if evaluated != task:
                    spec = JobSpec(
                        variant.name, seed, evaluated, sets, training, self.model, self.log, spec, **on
                    )
                jobs[variant.name].append(spec)
        return jobs, JobSpec("oracle", 0, evaluated, sets, None, self.model, self.log, backend=self.backend)

    def all_specs(self) -> list[JobSpec]:
        """Every job of every cell (a job several cells share appears once per cell)."""
        specs: list[JobSpec] = []
        for cell in self.cells():
            jobs, oracle = self.cell_specs(cell)
            specs += [s for group in jobs.values() for s in group] + [oracle]
        return specs

    def check(self) -> None:
        """Check every cell's task against the simulator (the model loaded once per set of faults),
        so a setting it refuses fails before any work."""
        loaded: dict[Faults, OmniPhysics] = {}
        checked: set[TaskConfig] = set()
        for cell in self.cells():
            jobs, oracle = self.cell_specs(cell)
            tasks = {oracle.task, *(s.training.task for specs in jobs.values() for s in specs)}
            for task in tasks - checked:
                checked.add(task)
                try:
                    if task.faults not in loaded:
                        loaded[task.faults] = OmniPhysics.load(self.model, faults=task.faults)
                    check_task(task, loaded[task.faults])
                except OmniqError as exc:
                    raise ConfigError(f"cell {cell.label}: {exc}") from None


def _frozen(value: object) -> object:
    return tuple(_frozen(v) for v in value) if isinstance(value, list) else value


_CONFIGS = {"task": TaskConfig, "training": TrainingConfig, "q": QLearningConfig, "fault": Faults}


def check_value(name: str, value: object, settings: Spec) -> object:
    """`value` of sweep parameter `name`, read from `settings` (the object it is in), checked by the
    rules of its flag and its configuration (the bounds of `--fault` and `--episodes`, the types a
    policy.json must have); returned hashable."""
    section = parameter_section(name)
    key = name[len(EVAL_PREFIX) :] if section == "eval_fault" else name
    kind = _CONFIGS.get(section, Faults)
    Spec({key: value}, settings.source, [key], settings.path).fields(kind)
    if key != "distance_breakpoints":  # its length depends on the learner's grid: checked per job
        try:
            kind(**{key: _frozen(value)})
        except OmniqError as exc:
            raise settings.error(f"{settings.path.rstrip('.')}: {exc}") from None
    return _frozen(value)


def _grid(spec: Spec, index: int, grid: object) -> dict[str, tuple]:
    """Grid `index` of the spec: each parameter's non-empty list of values, checked."""
    cells = Spec(grid, spec.source, PARAMETERS, f"grids[{index}].")
    if not cells.data:
        raise spec.error(f"grids[{index}] must be a non-empty object of parameter: [values]")
    for name, values in cells.data.items():
        if not isinstance(values, list) or not values:
            raise cells.error(f"{cells.path}{name} must be a non-empty list of values")
    return {name: tuple(check_value(name, v, cells) for v in values) for name, values in cells.data.items()}


def _grids(spec: Spec) -> tuple[dict[str, tuple], ...]:
    """The spec's grids (`grid`: one), refused before any cell is listed where they hold too many."""
    if "grid" in spec.data and "grids" in spec.data:
        raise spec.error("give either grid or grids, not both")
    grids = [spec.data["grid"]] if "grid" in spec.data else spec.data.get("grids", [])
    if not isinstance(grids, list):
        raise spec.error(f"grids must be a list of objects of parameter: [values], got {grids!r}"[:200])
    size = int(spec.data.get("nominal", True) is not False) + sum(
        math.prod(len(v) if isinstance(v, list) else 1 for v in g.values())
        for g in grids
        if isinstance(g, dict)
    )
    if size > MAX_CELLS:
        raise spec.error(f"{size:,} cells, more than {MAX_CELLS}")
    return tuple(_grid(spec, index, grid) for index, grid in enumerate(grids))


def parse_sweep(data: object, source: str, model: str | None = None) -> SweepSpec:
    """A validated `SweepSpec` from a parsed spec, read by `omniq.inputs.Spec`: ConfigError (one line)
    naming the bad key."""
    spec = Spec(data, source, SPEC_KEYS)
    spec.require("methods", "seeds")
    methods = spec.choices("methods", tuple(VARIANTS))
    seeds = spec.number("seeds", SEEDS)
    sets = spec.choices("test_sets", [s.name for s in shipped_test_sets()], list(TEST_SETS))
    fixed = spec.part("fixed", PARAMETERS)
    grids = _grids(spec)
    nominal, log = spec.flag("nominal", True), spec.flag("log", True)
    name = spec.text("name", Path(source).stem)
    values = {k: check_value(k, v, fixed) for k, v in fixed.data.items()}
    sweep = SweepSpec(name, methods, seeds, sets, values, grids, nominal, log, model)
    if not sweep.cells():
        raise spec.error("the sweep has no cells")
    if len(sweep.cells()) > MAX_CELLS:
        raise spec.error(f"{len(sweep.cells())} cells, more than {MAX_CELLS}")
    return sweep


def load_sweep(path: str | Path, model: str | None = None) -> SweepSpec:
    """Read and validate a sweep spec file (.json, or .toml where Python has tomllib)."""
    spec = parse_sweep(read_input(path, "sweep spec"), str(path), model)
    spec.check()
    return spec


def sweep_identity(spec: SweepSpec) -> str:
    """The spec as JSON (what sweep.json records)."""
    identity = {
        "name": spec.name,
        "methods": spec.methods,
        "seeds": spec.seeds,
        "test_sets": spec.test_sets,
        "fixed": spec.fixed,
        "grids": spec.grids,
        "nominal": spec.nominal,
    }
    if not spec.backend.is_c:  # (MuJoCo C's sweeps read as before)
        identity["backend"] = spec.backend.to_dict()
    return json.dumps(identity)
