"""Scores that count failures (omniq.task.legs): the reference time by hand, and driven cases whose
answer is known: a straight pursuit scores near 1, a detour lowers SPL, standing still scores 0."""

import math

import numpy as np
import pytest

from omniq.learning.agents import Decision
from omniq.learning.fuzzy import FuzzyPartition
from omniq.learning.oracle import Oracle
from omniq.task.env import TaskConfig, leg_limits
from omniq.task.evaluation import TestSet, evaluate
from omniq.task.legs import LegStart, reach_time, sct, spl


def test_reach_time_accelerates_then_cruises() -> None:
    # from rest at 0.5 m/s^2 to 0.5 m/s: 1 s and 0.25 m of ramp, then 0.75 m at 0.5 m/s
    assert reach_time(1.0, 0.0, 0.5, 0.5) == pytest.approx(1.0 + 1.5)
    # within the ramp: 0.16 m from rest is 0.8 s (0.16 = 0.25 * 0.8^2)
    assert reach_time(0.16, 0.0, 0.5, 0.5) == pytest.approx(0.8)
    # already at top speed: distance / speed; moving away first costs more than from rest
    assert reach_time(1.0, 0.5, 0.5, 0.5) == pytest.approx(2.0)
    assert reach_time(1.0, -0.5, 0.5, 0.5) > reach_time(1.0, 0.0, 0.5, 0.5)
    assert reach_time(0.0, 0.0, 0.5, 0.5) == 0.0
    assert reach_time(1.0, 0.9, 0.5, 0.5) == pytest.approx(2.0)  # faster than the top speed: saturates


def test_least_time_is_the_slower_of_turning_and_translating() -> None:
    limits = leg_limits(TaskConfig(), FuzzyPartition())
    assert limits.goal_half_angle == pytest.approx(math.pi / 8)
    ahead = LegStart(distance=1.6, angle=0.0, speed_towards=0.0, yaw_rate_towards=0.0)
    assert limits.least_time(ahead) == pytest.approx(reach_time(1.0, 0.0, 0.5, 0.5))
    behind = LegStart(
        distance=0.3, angle=math.pi, speed_towards=0.0, yaw_rate_towards=0.0
    )  # inside the radius
    turn = math.pi - math.pi / 8
    assert limits.least_time(behind) == pytest.approx(reach_time(turn, 0.0, 3.0, math.pi / 4))
    assert limits.shortest_path(behind) == 0.0


@pytest.mark.parametrize(
    "score, args, expected",
    [
        (spl, (False, 1.0, 1.0), 0.0),
        (spl, (True, 1.0, 2.0), 0.5),
        (spl, (True, 1.0, 0.5), 1.0),  # a path shorter than l (cut into the radius) saturates
        (spl, (True, 0.0, 0.3), 1.0),  # nothing to cover: S
        (sct, (False, 2.0, 2.0), 0.0),
        (sct, (True, 2.0, 4.0), 0.5),
        (sct, (True, 2.0, 1.5), 1.0),
        (sct, (True, 0.0, 1.0), 1.0),
    ],
)
def test_scores_by_hand(score, args, expected) -> None:
    assert score(*args) == pytest.approx(expected)


class _Still:
    """Never moves: every leg is a miss."""

    def greedy(self, distance: float, angle: float) -> Decision:
        return Decision.of_command(FuzzyPartition(), distance, angle, np.zeros(3))


class _Detour:
    """Drives at 45 degrees off the target's bearing: arrives, by a longer path."""

    def greedy(self, distance: float, angle: float) -> Decision:
        off = angle + math.pi / 4
        return Decision.of_command(
            FuzzyPartition(), distance, angle, np.array([math.cos(off), math.sin(off), 0.0])
        )


AHEAD = TestSet("ahead", ((1.6, 0.0),))


def test_a_straight_pursuit_scores_near_one() -> None:
    result = evaluate(Oracle(), AHEAD)
    assert result.success == 1.0
    # measured: SPL 0.995 (1.005 m driven for l = 1.0 m); SCT 1 (2.40 s against t* = 2.50 s: t* follows
    # the ramp's kinematics, which the robot on its servos runs a little ahead of; SCT saturates)
    assert result.spl > 0.98
    assert result.sct > 0.95


def test_a_detour_lowers_spl_and_standing_still_scores_zero() -> None:
    detour = evaluate(_Detour(), AHEAD)  # measured: 7.5 s, SPL 0.30, SCT 0.33 (it spirals in)
    assert detour.success == 1.0 and detour.spl < 0.5 and detour.sct < 0.5
    still = evaluate(_Still(), AHEAD, task=TaskConfig(target_time_limit=2.0))
    assert (still.success, still.spl, still.sct) == (0.0, 0.0, 0.0)
    assert still.as_dict()["sct"] == 0.0


def test_evaluate_json_scores_each_set_and_takes_the_target_time_limit(tmp_path) -> None:
    import json
    import subprocess
    import sys

    def run(*extra: str) -> dict:
        command = [
            sys.executable,
            "-m",
            "omniq.cli",
            "evaluate",
            "oracle",
            "--test-set",
            "1",
            "--no-log",
            "--json",
        ]
        out = subprocess.run([*command, *extra], capture_output=True, text=True, cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)["sets"][0]

    full, short = run(), run("--target-time-limit", "1.5")
    assert full["success"] == 1.0 and 0.8 < full["sct"] <= 1.0 and 0.7 < full["spl"] <= 1.0
    # measured: every leg of Test1 takes the oracle 2.2-3.6 s, so at 1.5 s every target is missed
    assert (short["reached"], short["success"], short["sct"], short["spl"]) == (0, 0.0, 0.0, 0.0)
