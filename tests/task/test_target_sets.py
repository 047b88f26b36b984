"""Generated target sets: the stated distribution, deterministic by seed, and the shipped draws."""

import json
import subprocess
import sys

import numpy as np
import pytest

from omniq.task.evaluation import load_targets_file
from omniq.task.target_sets import (
    MAX_LEG,
    MIN_LEG,
    SHIPPED_SETS,
    TARGETS_PER_SET,
    TEST_SEED,
    VALIDATION_SEED,
    WALL_MARGIN,
    draw_sets,
    shipped_generated_sets,
)


def _legs(targets) -> list[float]:
    points = [(0.0, 0.0), *targets]
    return [float(np.hypot(*np.subtract(b, a))) for a, b in zip(points, points[1:])]


def test_draws_follow_the_distribution_and_the_seed() -> None:
    sets = draw_sets(40, seed=7)
    assert sets == draw_sets(40, seed=7) and sets != draw_sets(40, seed=8)
    for test_set in sets:
        assert len(test_set.targets) == TARGETS_PER_SET
        assert np.all(np.abs(test_set.targets) <= 2.0 - WALL_MARGIN)
        assert all(MIN_LEG <= leg <= MAX_LEG for leg in _legs(test_set.targets))
    legs = [leg for s in sets for leg in _legs(s.targets)]
    assert max(legs) > 3.0 and min(legs) < 1.2  # the whole range is used, not a corner of it


def test_the_shipped_draws_are_what_the_generator_gives_and_disjoint() -> None:
    test, validation = shipped_generated_sets("test"), shipped_generated_sets("validation")
    assert test == draw_sets(SHIPPED_SETS, TEST_SEED)
    assert validation == draw_sets(SHIPPED_SETS, VALIDATION_SEED)
    assert not {s.targets for s in test} & {s.targets for s in validation}


def test_omniq_targets_writes_what_evaluate_reads(tmp_path) -> None:
    out = tmp_path / "sets.json"
    command = [
        sys.executable,
        "-m",
        "omniq.cli",
        "targets",
        "--sets",
        "3",
        "--draw-seed",
        "11",
        "--out",
        str(out),
    ]
    assert subprocess.run(command, capture_output=True).returncode == 0
    first = out.read_bytes()
    assert subprocess.run(command, capture_output=True).returncode == 0  # its own output: written again
    assert out.read_bytes() == first
    assert load_targets_file(out) == draw_sets(3, 11)
    assert json.loads(first)["generator"] == {"seed": 11, "sets": 3, "version": 1}


@pytest.mark.parametrize("argv", [["--sets", "0"], ["--sets", "2", "--draw-seed", "-1"], ["--sets", "x"]])
def test_bad_numbers_exit_2(tmp_path, argv) -> None:
    command = [sys.executable, "-m", "omniq.cli", "targets", *argv, "--out", str(tmp_path / "s.json")]
    out = subprocess.run(command, capture_output=True, text=True)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_a_file_of_the_user_is_never_overwritten(tmp_path) -> None:
    mine = tmp_path / "notes.json"
    mine.write_text('{"mine": true}')
    command = [sys.executable, "-m", "omniq.cli", "targets", "--sets", "1", "--out", str(mine)]
    out = subprocess.run(command, capture_output=True, text=True)
    assert out.returncode == 2 and "not a file `omniq targets` wrote" in out.stderr
    assert mine.read_text() == '{"mine": true}'
