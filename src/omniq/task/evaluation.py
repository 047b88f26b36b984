"""The test protocol: targets shown one after another, elapsed time per test set.

The robot starts at rest at the origin facing +x; each target appears when the previous one is
reached (or missed: not reached within the task's per-target time limit). The elapsed time of
a set is the simulated time until its last target ended; missed targets are reported.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from omniq.errors import OmniqError
from omniq.learning.agents import Blend, decision_names
from omniq.learning.oracle import Oracle
from omniq.task.env import TargetReaching, TaskConfig, make_env
from omniq.task.episodes import Controller, StepLog, run_episode
from omniq.task.training import load_policy


@dataclass(frozen=True)
class TestSet:
    """A named list of targets (world x, y in metres)."""

    name: str
    targets: tuple[tuple[float, float], ...]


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

    def as_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "name": self.name,
            "elapsed_s": round(self.elapsed_s, 4),
            "reached": self.reached,
            "targets": self.targets,
            "per_target_s": [round(t, 4) for t in self.per_target_s],
            "missed": list(self.missed),
            "appeared_s": [round(t, 4) for t in self.appeared_s],
        }


def _parse_sets(data: object, source: str) -> list[TestSet]:
    try:
        if isinstance(data, dict) and "sets" in data:
            raw = [(entry["name"], entry["targets"]) for entry in data["sets"]]
        elif isinstance(data, dict) and "targets" in data:
            raw = [(Path(source).stem, data["targets"])]
        else:
            raise KeyError("targets")
        sets = []
        for name, targets in raw:
            pairs = tuple((float(x), float(y)) for x, y in targets)
            if not pairs:
                raise ValueError("empty target list")
            sets.append(TestSet(str(name), pairs))
        return sets
    except (KeyError, TypeError, ValueError) as exc:
        raise OmniqError(f'{source}: expected {{"targets": [[x, y], ...]}} in metres ({exc})') from None


def shipped_test_sets() -> list[TestSet]:
    """The four test sets shipped with omniq."""
    text = resources.files("omniq").joinpath("data/test_sets.json").read_text()
    return _parse_sets(json.loads(text), "test_sets.json")


def load_targets_file(path: str | Path) -> list[TestSet]:
    """A user's test set from JSON `{"targets": [[x, y], ...]}`; OmniqError if unreadable."""
    file = Path(path)
    if not file.is_file():
        raise OmniqError(f"targets file not found: {file}")
    try:
        data = json.loads(file.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise OmniqError(f"{file}: not valid JSON ({exc})") from None
    return _parse_sets(data, str(file))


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
    metadata.update(decision_names(policy.config.partition()))  # also for policies saved without them
    return LoadedController(
        agent, f"{policy.config.method.value}-seed{policy.config.seed}", metadata, policy.config.task
    )


def check_targets(sets: list[TestSet], task: TaskConfig) -> None:
    """OmniqError for a target outside the arena, before anything runs."""
    for test_set in sets:
        TargetReaching(test_set.targets, task)


def evaluate(
    controller: Controller,
    test_set: TestSet,
    *,
    task: TaskConfig | None = None,
    model: str | None = None,
    log: StepLog | None = None,
    seed: int = 0,
) -> SetResult:
    """Run `controller` greedily through one test set (`seed`: of the sensor noise of `task.faults`)."""
    env = make_env(targets=test_set.targets, task=task or TaskConfig(), model=model, noise_seed=seed)
    result = run_episode(env, controller, log=log)
    outcomes = result.outcomes
    task_: TargetReaching = env.task
    return SetResult(
        name=test_set.name,
        elapsed_s=max((o.ended_s if o.ended_s is not None else result.elapsed_s) for o in outcomes),
        reached=result.reached,
        targets=len(task_.targets),
        per_target_s=tuple(
            (o.duration_s if o.duration_s is not None else result.elapsed_s - o.appeared_s) for o in outcomes
        ),
        missed=tuple(i + 1 for i, o in enumerate(outcomes) if not o.reached),
        appeared_s=tuple(o.appeared_s for o in outcomes),
    )
