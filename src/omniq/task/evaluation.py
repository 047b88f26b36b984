"""The test protocol: targets shown one after another, elapsed time per test set.

The robot starts at rest at the origin facing +x; each target appears when the previous one is
reached (or missed: not reached within the task's per-target time limit). The elapsed time of
a set is the simulated time until its last target ended; missed targets are reported.

`evaluate_batch` runs many (controller, set) runs of one task and model in lockstep, one physics
call per control period for all (`omniq.task.batch_evaluation`); each run's SetResult is
bit-identical to its run alone. `evaluate` without a log is the batch of one; with a log (an MCAP
recorder, which follows one dm_control environment) it runs its episode through `run_episode`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from omniq.errors import OmniqError, PhysicsFailure
from omniq.inputs import (
    MAX_NAME_LENGTH,
    MAX_TARGETS,
    SEED,
    check_instance,
    check_name,
    check_unique_names,
    json_number,
    read_json,
)
from omniq.learning.agents import Blend, decision_names
from omniq.learning.oracle import Oracle
from omniq.sim.physics import OmniPhysics
from omniq.task.batch_evaluation import GreedyRun, greedy_episodes
from omniq.task.env import TargetReaching, TaskConfig, checked_targets, leg_limits, make_env
from omniq.task.episodes import Controller, EpisodeResult, StepLog, run_episode
from omniq.task.legs import sct, spl
from omniq.task.policies import ObservationPolicy
from omniq.task.training import load_policy


@dataclass(frozen=True)
class TestSet:
    """A named list of targets (world x, y in metres)."""

    name: str
    targets: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"TestSet name must be text, got {self.name!r}"[:200])
        check_name(self.name, "TestSet")  # it names the set's log file
        targets = checked_targets(self.targets, f"TestSet {self.name!r}: targets")
        object.__setattr__(self, "targets", targets)


@dataclass(frozen=True)
class SetResult:
    """What one run through a test set measured."""

    name: str
    elapsed_s: float
    reached: int
    targets: int
    per_target_s: tuple[float, ...]  # time each target was shown until reached or missed
    missed: tuple[int, ...]  # 1-based indices of targets not reached
    appeared_s: tuple[float, ...] = ()  # simulated time each target appeared
    per_target_spl: tuple[float, ...] = ()  # each leg's SPL (omniq.task.legs); 0 where missed
    per_target_sct: tuple[float, ...] = ()  # each leg's SCT; 0 where missed
    per_target_least_s: tuple[float, ...] = ()  # each leg's t*, the lower bound SCT compares with

    @property
    def success(self) -> float:
        """The share of the set's targets reached within their time limit."""
        return self.reached / self.targets

    @property
    def spl(self) -> float:
        """Mean SPL over the set's legs (a missed target counts 0)."""
        return sum(self.per_target_spl) / self.targets

    @property
    def sct(self) -> float:
        """Mean SCT over the set's legs (a missed target counts 0)."""
        return sum(self.per_target_sct) / self.targets

    def as_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "name": self.name,
            "elapsed_s": round(self.elapsed_s, 4),
            "reached": self.reached,
            "targets": self.targets,
            "success": self.success,
            "spl": round(self.spl, 6),
            "sct": round(self.sct, 6),
            "per_target_s": [round(t, 4) for t in self.per_target_s],
            "per_target_least_s": [round(t, 4) for t in self.per_target_least_s],
            "per_target_spl": [round(v, 6) for v in self.per_target_spl],
            "per_target_sct": [round(v, 6) for v in self.per_target_sct],
            "missed": list(self.missed),
            "appeared_s": [round(t, 4) for t in self.appeared_s],
        }


_EXPECTED = '{"targets": [[x, y], ...]} in metres, or {"sets": [{"name": ..., "targets": [...]}, ...]}'


def _pairs(targets: object, where: str) -> tuple[tuple[float, float], ...]:
    """A list of [x, y] numbers; OmniqError naming the first entry that is not one."""
    if not isinstance(targets, list) or not targets:
        raise OmniqError(f"{where} must be a non-empty list of [x, y] pairs")
    pairs = []
    for index, pair in enumerate(targets, start=1):
        if not isinstance(pair, list) or len(pair) != 2:
            raise OmniqError(f"{where}: target {index} must be a pair [x, y], got {pair!r}"[:200])
        x, y = (float(json_number(v, f"{where}: target {index}: {axis}")) for v, axis in zip(pair, "xy"))
        pairs.append((x, y))
    return tuple(pairs)


def parse_sets(data: object, source: str) -> list[TestSet]:
    """The test sets of a decoded targets document (see `_EXPECTED`); OmniqError naming what is wrong."""
    if not isinstance(data, dict) or ("sets" in data) == ("targets" in data):
        both = isinstance(data, dict) and "sets" in data
        raise OmniqError(
            f"{source}: {'ambiguous: both sets and targets; ' if both else ''}expected {_EXPECTED}"
        )
    if "targets" in data:
        name = Path(source).stem.lstrip(".").replace("..", "_")[:MAX_NAME_LENGTH]  # a plain file name
        name = name if name.isprintable() and name.strip() else "targets"
        sets = [TestSet(name, _pairs(data["targets"], f"{source}: targets"))]
    else:
        if not isinstance(data["sets"], list) or not data["sets"]:
            raise OmniqError(f"{source}: sets must be a non-empty list")
        sets = []
        for index, entry in enumerate(data["sets"], start=1):
            where = f"{source}: set {index}"
            if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
                raise OmniqError(f'{where} must be an object {{"name": "...", "targets": [[x, y], ...]}}')
            name = check_name(entry["name"], where)  # it names the set's log file
            sets.append(TestSet(name, _pairs(entry.get("targets"), f"{where}: targets")))
        check_unique_names([s.name for s in sets], f"{source}: sets")
    count = sum(len(s.targets) for s in sets)
    if count > MAX_TARGETS:
        raise OmniqError(f"{source}: {count} targets, more than {MAX_TARGETS}")
    return sets


def shipped_test_sets() -> list[TestSet]:
    """The four test sets shipped with omniq."""
    text = resources.files("omniq").joinpath("data/test_sets.json").read_text()
    return parse_sets(json.loads(text), "test_sets.json")


def load_targets_file(path: str | Path) -> list[TestSet]:
    """Test sets from a JSON file (see `_EXPECTED`); OmniqError naming what is wrong with it."""
    return parse_sets(read_json(path, "targets file"), str(path))


def select_sets(which: str) -> list[TestSet]:
    """'all' or a 1-based test-set number."""
    sets = shipped_test_sets()
    if which == "all":
        return sets
    try:
        index = int(which)
    except ValueError:
        index = 0
    if not 1 <= index <= len(sets):
        raise OmniqError(f"test set must be 1..{len(sets)} or all, got {which!r}")
    return [sets[index - 1]]


@dataclass(frozen=True)
class LoadedController:
    """A controller to evaluate, with what its logs say about it and the task it was trained on."""

    controller: Controller
    label: str  # e.g. "fuzzy-seed3" or "oracle"
    metadata: dict[str, object]
    task: TaskConfig


def load_controller(spec: str, blend: Blend | str | None = None) -> LoadedController:
    """The oracle for "oracle", else the policy in folder `spec` (optionally with another blend).

    Its metadata (what its logs say) names the state and action indices the logs record."""
    if spec == "oracle":
        return LoadedController(Oracle(), "oracle", {"method": "oracle", **decision_names()}, TaskConfig())
    policy = load_policy(spec)
    agent = policy.agent(blend)
    metadata = {k: v for k, v in policy.metadata.items() if k != "history"}
    metadata["blend"] = agent.blend.value
    metadata.update(
        decision_names(policy.config.partition(), policy.config.n_actions)
    )  # also for older policies
    return LoadedController(
        agent, f"{policy.config.method.value}-seed{policy.config.seed}", metadata, policy.config.task
    )


def check_targets(sets: list[TestSet], task: TaskConfig) -> None:
    """OmniqError for a target outside the arena, before anything runs."""
    for test_set in sets:
        TargetReaching(test_set.targets, task)


@dataclass(frozen=True)
class SetRun:
    """One evaluation to make: `controller` greedily through `test_set`, its sensor noise seeded with
    `seed` (as `evaluate(controller, test_set, seed=seed)` makes it)."""

    controller: Controller | ObservationPolicy
    test_set: TestSet
    seed: int = 0

    def __post_init__(self) -> None:
        check_instance(self.test_set, TestSet, "test_set", "a TestSet")


SetOutcome = tuple["SetResult | PhysicsFailure", int]  # a run's result (or failure), its physics steps


def evaluate_batch(
    runs: Sequence[SetRun],
    *,
    task: TaskConfig | None = None,
    model: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[SetOutcome]:
    """Every run of `runs` (one task, one model) at once, in lockstep (`omniq.task.batch_evaluation`):
    each one's SetResult, bit-identical to `evaluate` of it alone, or the PhysicsFailure that ended it
    (the others go on), with the physics steps it took. `progress` hears (run, targets ended) after
    every control period."""
    for run in runs:
        check_instance(run, SetRun, "runs", "SetRun instances")
    task = task or TaskConfig()
    episodes = greedy_episodes(
        [GreedyRun(run.controller, run.test_set.targets, run.seed) for run in runs],
        task=task,
        model=model,
        progress=progress,
    )
    return [
        (e if isinstance(e, PhysicsFailure) else set_result(run.test_set, task, e), steps)
        for run, (e, steps) in zip(runs, episodes)
    ]


def evaluate(
    controller: Controller | ObservationPolicy,
    test_set: TestSet,
    *,
    task: TaskConfig | None = None,
    model: str | None = None,
    log: StepLog | None = None,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
) -> SetResult:
    """Run `controller` greedily through one test set (`seed`: of the sensor noise of `task.faults`);
    `progress` hears, after every control step, how many of its targets have ended (reached or
    missed). Unlogged, it is `evaluate_batch` of this one run; PhysicsFailure where the physics fails."""
    run = SetRun(controller, test_set, seed)
    SEED.check(seed, "seed")
    GreedyRun(controller, test_set.targets, seed)  # the controller checked before anything is built
    task = task or TaskConfig()
    if log is None:
        tell = None if progress is None else (lambda _, ended: progress(ended))
        [(result, _)] = evaluate_batch([run], task=task, model=model, progress=tell)
        if isinstance(result, PhysicsFailure):
            raise result
        return result
    env = make_env(targets=test_set.targets, task=task, model=model, noise_seed=seed)
    if progress is not None:  # every target but the one on show has ended

        def report(physics: OmniPhysics) -> None:
            shown = env.task.outcomes
            progress(len(shown) - (bool(shown) and shown[-1].ended_s is None))

        env.physics.frame_observers.append(report)
    return set_result(test_set, task, run_episode(env, controller, log=log))


def set_result(test_set: TestSet, task: TaskConfig, result: EpisodeResult) -> SetResult:
    """What a greedy episode through `test_set` under `task` measured."""
    outcomes = result.outcomes
    per_target = tuple(
        (o.duration_s if o.duration_s is not None else result.elapsed_s - o.appeared_s) for o in outcomes
    )
    limits = leg_limits(task, task.goal_partition())
    never_shown = len(test_set.targets) - len(outcomes)  # the episode ended before they appeared
    return SetResult(
        name=test_set.name,
        elapsed_s=max((o.ended_s if o.ended_s is not None else result.elapsed_s) for o in outcomes),
        reached=result.reached,
        targets=len(test_set.targets),
        per_target_s=per_target,
        missed=tuple(i + 1 for i, o in enumerate(outcomes) if not o.reached),
        appeared_s=tuple(o.appeared_s for o in outcomes),
        per_target_spl=tuple(spl(o.reached, limits.shortest_path(o.start), o.path_m) for o in outcomes)
        + (0.0,) * never_shown,
        per_target_sct=tuple(
            sct(o.reached, limits.least_time(o.start), t) for o, t in zip(outcomes, per_target)
        )
        + (0.0,) * never_shown,
        per_target_least_s=tuple(limits.least_time(o.start) for o in outcomes),
    )
