"""Target sets drawn at random, for verdicts that do not rest on four hand-made sets.

The distribution (`draw_sets`): each set has `TARGETS_PER_SET` targets, each drawn uniformly in the
square [-(h - m), h - m]^2 of the arena (h the arena's half size, m = `WALL_MARGIN` so that the
chassis stays inside), redrawn until its leg (from the previous target, or from the start pose at
the origin for the first) is between `MIN_LEG` and `MAX_LEG` metres long. So no target lies within
the goal radius of the previous one, and every leg needs the robot to move. The draws come from
numpy's default generator seeded with the seed alone: the same seed gives the same sets anywhere.

omniq ships two draws (data/generated_sets.json): `TEST_SEED`'s sets, which the study evaluates on,
and `VALIDATION_SEED`'s, kept apart for choosing things (learning curves, tuning) so that nothing is
tuned on the sets the verdicts are read from.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import TYPE_CHECKING

import numpy as np

from omniq.errors import OmniqError
from omniq.inputs import MAX_TARGETS

if TYPE_CHECKING:  # the evaluation imports the simulator; the command line reads this module's bounds
    from omniq.task.evaluation import TestSet

TARGETS_PER_SET = 7
MIN_LEG, MAX_LEG = 1.0, 4.0  # m
WALL_MARGIN = 0.2  # m: targets keep this far from the arena's edge
ARENA_HALF_SIZE = 2.0  # m: the task's default arena
TEST_SEED, VALIDATION_SEED = 1, 2
SHIPPED_SETS = 16  # sets per shipped draw
MAX_SETS = MAX_TARGETS // TARGETS_PER_SET  # the most sets one file `--targets` reads may hold
FORMAT = "omniq.targets/1"  # the top-level "format" of a file `omniq targets` writes: its proof of origin
_MAX_TRIES = 10_000  # redraws of one target before the constraints are declared impossible


def draw_sets(count: int, seed: int, half_size: float = ARENA_HALF_SIZE, prefix: str = "G") -> list[TestSet]:
    """`count` sets drawn from the distribution above with `seed`; named `<prefix><seed>-<k>`."""
    if count < 1:
        raise OmniqError(f"the number of sets must be at least 1, got {count}")
    bound = half_size - WALL_MARGIN
    if bound <= 0 or MIN_LEG > 2 * np.sqrt(2) * bound:
        raise OmniqError(f"an arena of half size {half_size:g} m leaves no room for {MIN_LEG:g} m legs")
    from omniq.task.evaluation import TestSet

    rng = np.random.default_rng(seed)
    sets = []
    for k in range(1, count + 1):
        previous, targets = np.zeros(2), []
        for _ in range(TARGETS_PER_SET):
            for _ in range(_MAX_TRIES):
                candidate = rng.uniform(-bound, bound, 2)
                if MIN_LEG <= float(np.hypot(*(candidate - previous))) <= MAX_LEG:
                    break
            else:  # not reachable with these bounds; unreachable for the task's arena
                raise OmniqError(
                    f"no target {MIN_LEG:g}-{MAX_LEG:g} m from ({previous[0]:.2f}, {previous[1]:.2f})"
                )
            previous = np.round(candidate, 3)  # what the file holds is what runs
            targets.append((float(previous[0]), float(previous[1])))
        sets.append(TestSet(f"{prefix}{seed}-{k:02d}", tuple(targets)))
    return sets


def sets_document(sets: list[TestSet], seed: int) -> dict:
    """The JSON document `--targets` reads, saying how the sets were drawn."""
    return {
        "format": FORMAT,
        "description": f"{len(sets)} target sets drawn by `omniq targets --sets {len(sets)} --seed {seed}` "
        f"({TARGETS_PER_SET} targets each, uniform in the arena less {WALL_MARGIN:g} m, legs "
        f"{MIN_LEG:g}-{MAX_LEG:g} m from the previous target, the first from the origin)",
        "generator": {"seed": seed, "sets": len(sets), "version": 1},
        "sets": [{"name": s.name, "targets": [list(t) for t in s.targets]} for s in sets],
    }


def is_sets_document(data: object) -> bool:
    """Whether decoded JSON `data` is a file `omniq targets` wrote (so writing it again loses nothing):
    its top-level "format" is exactly `FORMAT`, or it has exactly the shape version 1 wrote before that
    field (description, a `generator` object of seed, sets and version 1, and sets), nothing else."""
    if not isinstance(data, dict):
        return False
    if "format" in data:
        return data["format"] == FORMAT
    generator = data.get("generator")
    return (
        set(data) == {"description", "generator", "sets"}
        and isinstance(data["description"], str)
        and isinstance(data["sets"], list)
        and isinstance(generator, dict)
        and set(generator) == {"seed", "sets", "version"}
        and all(type(generator[k]) is int for k in generator)
        and generator["version"] == 1
        and generator["sets"] == len(data["sets"])
    )


def shipped_generated_sets(which: str = "test") -> list[TestSet]:
    """The shipped draw: "test" (`TEST_SEED`, what the study evaluates on) or "validation"."""
    from omniq.task.evaluation import parse_sets

    document = json.loads(resources.files("omniq").joinpath("data/generated_sets.json").read_text())
    if which not in document:
        raise OmniqError(f"no shipped generated sets called {which!r} (test or validation)")
    return parse_sets(document[which], f"generated_sets.json: {which}")
