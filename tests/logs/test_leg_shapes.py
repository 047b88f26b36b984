"""Per-leg totals of a logged run (`leg_shapes`), driven in the simulator on cases whose answers are
known: the oracle drives a straight first leg and turns at the start of the second, so the turn
falls in the leg it starts."""

from dataclasses import replace

import numpy as np
import pytest

from omniq.learning.agents import decision_names
from omniq.learning.oracle import Oracle
from omniq.logs.legs import leg_shapes
from omniq.logs.measures import log_measures
from omniq.logs.recording import evaluation_log
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet, evaluate

EAST_THEN_NORTH = TestSet("corner", ((1.5, 0.0), (1.5, 1.5)))


def run(tmp_path, task: TaskConfig):
    recorder = evaluation_log(tmp_path, {"method": "oracle", **decision_names()}, "corner", keep=True)
    result = evaluate(Oracle(), EAST_THEN_NORTH, task=task, log=recorder)
    bounds = [(a, a + t) for a, t in zip(result.appeared_s, result.per_target_s)]
    reached = [i not in result.missed for i in range(1, len(bounds) + 1)]
    return result, recorder.episode_log, bounds, reached


def test_two_reached_legs_split_the_path_where_the_second_target_appeared(tmp_path) -> None:
    result, log, bounds, reached = run(tmp_path, TaskConfig())
    assert result.reached == 2
    both, none = leg_shapes(log, bounds, reached)
    assert none.legs == 0 and none.length_m == 0.0 and none.rates()["rms_jerk"] is None
    first, _ = leg_shapes(log, bounds, [True, False])
    second, _ = leg_shapes(log, bounds, [False, True])
    goal = TaskConfig().goal_radius
    assert first.length_m == pytest.approx(1.5 - goal, abs=0.06)  # straight east into the goal radius
    start = log.base_poses[np.searchsorted(log.frame_times, bounds[1][0]), :2]  # where leg 2 began
    distance = np.hypot(*(np.array(EAST_THEN_NORTH.targets[1]) - start))
    # then to the second: the ramp carries the robot on east as it turns, so its path is longer than the
    # straight line into the goal radius, and shorter than the whole way to the target
    assert distance - goal < second.length_m < distance
    assert first.heading_change_rad < 0.2  # a straight leg
    assert np.pi / 2 - 0.3 < second.heading_change_rad < np.pi  # the corner (east to north) is in leg 2
    assert both.length_m == pytest.approx(first.length_m + second.length_m)
    assert both.duration_s == pytest.approx(sum(result.per_target_s))
    assert both.command_variation == pytest.approx(first.command_variation + second.command_variation)
    # the whole path is in the legs but the coast after the last target was reached (the rest of
    # that control period)
    whole = log_measures(log).path_length_m
    assert whole - 0.1 < both.length_m <= whole + 1e-9


def test_a_missed_leg_is_counted_apart(tmp_path) -> None:
    result, log, bounds, reached = run(tmp_path, replace(TaskConfig(), target_time_limit=1.0))
    assert result.missed == (1, 2)  # 1 s is too short for 1.5 m from rest
    hit, missed = leg_shapes(log, bounds, reached)
    assert hit.legs == 0 and hit.rates()["command_variation_per_m"] is None
    assert missed.legs == 2 and missed.duration_s == pytest.approx(sum(result.per_target_s))
    assert missed.duration_s == pytest.approx(2.0, abs=0.1)  # two legs of the 1 s limit
    assert missed.length_m > 0.2 and missed.rates()["rms_jerk"] > 0


def test_leg_shapes_refuses_mismatched_flags(tmp_path) -> None:
    _, log, bounds, _ = run(tmp_path, replace(TaskConfig(), target_time_limit=1.0))
    with pytest.raises(ValueError, match="one flag per leg"):
        leg_shapes(log, bounds, [True])
