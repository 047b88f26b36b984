"""Smoothness along the path, checked on physics: plans driven through the IK layer and the ramp,
and the oracle through the shipped test sets."""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from omniq.cli import main
from omniq.learning.oracle import Oracle
from omniq.logs import read_episode
from omniq.logs.measures import back_and_forth, log_measures, path_measures
from omniq.logs.recording import evaluation_log
from omniq.sim.driving import drive_plan
from omniq.sim.physics import OmniPhysics
from omniq.sim.plans import Segment, parse_plan
from omniq.task.evaluation import evaluate, shipped_test_sets

FWD, BWD, LEFT = Segment(vx=0.5, seconds=3), Segment(vx=-0.5, seconds=3), Segment(vy=0.5, seconds=3)


class _Trajectory:
    """Frame observer: the chassis pose at every physics frame."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.poses: list[np.ndarray] = []

    def __call__(self, physics: OmniPhysics) -> None:
        self.t.append(float(physics.data.time))
        self.poses.append(physics.base_pose())


def driven(physics: OmniPhysics, *segments: Segment):
    """Drive a plan and measure the physics trajectory it produced."""
    trajectory = _Trajectory()
    physics.frame_observers.append(trajectory)
    try:
        drive_plan(physics, segments)
    finally:
        physics.frame_observers.remove(trajectory)
    return path_measures(np.array(trajectory.t), np.array(trajectory.poses))


def test_left_then_forward_is_one_corner(physics: OmniPhysics) -> None:
    m = driven(physics, LEFT, FWD)
    assert (m.corners, m.reversals) == (1, 0)
    assert m.turn_in_place_s == 0.0
    assert m.command_changes is None  # no control steps


def test_a_one_metre_arc_is_no_corner(physics: OmniPhysics) -> None:
    m = driven(physics, Segment(vx=0.4, wz=0.4, seconds=6))
    assert (m.corners, m.reversals) == (0, 0)
    assert m.heading_change_rad_per_m == pytest.approx(1.0, abs=0.1)  # curvature of a 1 m radius


def test_stop_rotate_go_is_one_corner_and_turning_in_place(physics: OmniPhysics) -> None:
    m = driven(
        physics,
        Segment(vx=0.5, seconds=2),
        Segment(seconds=1.5),
        Segment(wz=np.pi / 4, seconds=2),
        Segment(vx=0.5, seconds=2),
    )
    assert (m.corners, m.reversals) == (1, 0)
    assert 1.5 <= m.turn_in_place_s <= 3.0


def test_forward_then_backward_is_one_reversal(physics: OmniPhysics) -> None:
    m = driven(physics, FWD, BWD)
    assert (m.corners, m.reversals) == (0, 1)


def test_standing_still_has_no_heading_change_per_metre(physics: OmniPhysics) -> None:
    m = driven(physics, Segment(seconds=1))
    assert m.heading_change_rad_per_m is None and m.corners == m.reversals == 0


@pytest.mark.parametrize("test_set", [s.name for s in shipped_test_sets()])
def test_the_oracle_turns_only_where_targets_make_it(tmp_path, test_set: str) -> None:
    chosen = next(s for s in shipped_test_sets() if s.name == test_set)
    recorder = evaluation_log(tmp_path, {"method": "oracle"}, chosen.name)
    result = evaluate(Oracle(), chosen, log=recorder)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = log_measures(read_episode(recorder.path))
    assert result.reached == result.targets
    assert m.corners + m.reversals <= result.targets
    assert m.forced_corners + m.midleg_corners == m.corners
    assert m.midleg_corners == 0 and m.midleg_reversals == 0  # straight legs: every turn is a new target's
    assert m.command_changes is not None and m.command_changes <= result.targets + 2


def test_smoothness_command_on_a_planned_drive_log(tmp_path) -> None:
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"segments": [{"vy": 0.5, "seconds": 3}, {"vx": 0.5, "vy": 0, "seconds": 3}]}))
    logs = tmp_path / "logs"
    cmd = [sys.executable, "-m", "omniq.cli"]
    out = subprocess.run(
        [*cmd, "drive", "--plan", str(plan), "--json", "--logdir", str(logs)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    moved = json.loads(out.stdout)["displacement"]
    assert moved["x"] == pytest.approx(1.4, abs=0.1) and moved["y"] == pytest.approx(1.6, abs=0.1)
    (log,) = logs.glob("drive-*/drive.mcap")
    out = subprocess.run(
        [*cmd, "smoothness", str(log), "--json"], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    (row,) = json.loads(out.stdout)
    assert row["log"] == str(log)
    assert (row["corners"], row["reversals"]) == (1, 0)
    assert row["command_changes"] is None and "forced_corners" not in row  # a drive log has no /state
    assert {"turn_in_place_s", "heading_change_rad_per_m", "rms_jerk", "yaw_change_rad"} <= set(row)
    assert row["path_ratio"] is None  # a drive has no targets to go straight to
    code = (
        "import sys; from omniq.cli import main; code = main(['smoothness', sys.argv[1]]); "
        "print(sorted(m for m in sys.modules if m.startswith('omniq.study')))"
    )
    out = subprocess.run([sys.executable, "-c", code, str(log)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1] == "[]"  # the log tool needs nothing of the study


@pytest.mark.parametrize(
    "plan, message",
    [
        ('{"segments": []}', "non-empty list"),
        ('{"segments": [{"vx": 0.5, "seconds": 0}]}', "seconds must be positive"),
        ('{"segments": [{"vx": 0.5, "seconds": -1}]}', "seconds must be positive"),
        ('{"segments": [{"vx": "fast", "seconds": 1}]}', "vx must be a number"),
        ('{"segments": [{"vx": true, "seconds": 1}]}', "vx must be a number"),
        ('{"segments": [{"vz": 0.5, "seconds": 1}]}', "unknown key 'vz'"),
        ('{"segments": [{"vx": 0.5}]}', "'seconds' is missing"),
        ('{"segments": [{"vx": NaN, "seconds": 1}]}', "NaN is not a number JSON has"),
        ('{"segments": [], "speed": 1}', "unknown key 'speed'"),
        ("[1, 2]", "expected"),
        ("{not json", "not valid JSON"),
    ],
)
def test_bad_plans_exit_2_with_one_line(tmp_path, capsys, plan: str, message: str) -> None:
    path = tmp_path / "plan.json"
    path.write_text(plan)
    assert main(["drive", "--plan", str(path), "--no-log"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("flag", ["--vx", "--vy", "--wz", "--seconds"])
def test_plan_excludes_the_twist_flags(tmp_path, capsys, flag: str) -> None:
    path = tmp_path / "plan.json"
    path.write_text('{"segments": [{"vx": 0.5, "seconds": 1}]}')
    assert main(["drive", "--plan", str(path), flag, "1", "--no-log"]) == 2
    assert f"--plan excludes {flag}" in capsys.readouterr().err


def test_a_missing_plan_file_exits_2(tmp_path, capsys) -> None:
    assert main(["drive", "--plan", str(tmp_path / "none.json"), "--no-log"]) == 2
    assert "plan file not found" in capsys.readouterr().err


def test_a_missing_component_is_zero() -> None:
    (segment,) = parse_plan({"segments": [{"wz": 1.0, "seconds": 2}]})
    np.testing.assert_array_equal(segment.twist, [0.0, 0.0, 1.0])


def test_command_changes_count_switches_between_actions_not_blending() -> None:
    from omniq.logs.measures import command_changes

    fwd, left, bwd, ccw = [0.5, 0, 0], [0, 0.5, 0], [-0.5, 0, 0], [0, 0, np.pi / 4]
    blended = [0.5 * np.cos(np.pi / 8), 0.5 * np.sin(np.pi / 8), 0]  # 22.5 deg off FWD
    assert command_changes(np.array([fwd, fwd, left, bwd, ccw])) == 3  # 1.41, 1.41, 1.41
    assert command_changes(np.array([fwd, blended, fwd])) == 0
    assert command_changes(np.array([fwd])) == 0


def test_a_corner_long_after_a_new_target_is_mid_leg() -> None:
    t = np.arange(0.0, 12.0, 0.032)
    along = np.minimum(t, 6.0) * 0.5  # east for 6 s, then north
    poses = np.column_stack([along, np.maximum(t - 6.0, 0.0) * 0.5, np.zeros_like(t)])
    assert path_measures(t, poses, target_appeared_s=[0.0, 5.5]).forced_corners == 1
    late = path_measures(t, poses, target_appeared_s=[0.0])
    assert (late.corners, late.forced_corners, late.midleg_corners) == (1, 0, 1)


def test_back_and_forth_counts_returns_to_the_previous_state_within_three_seconds() -> None:
    t = np.arange(14) * 0.5
    # visits: 1 (0-1 s), 2 (1-2 s), 1 (2-3 s), 2 (3-6.5 s, 3.5 s long), 1 (from 6.5 s)
    states = np.array([1, 1, 2, 2, 1, 1, 2, 2, 2, 2, 2, 2, 2, 1])
    # 1-2-1: B = 2 held 1 s -> a cycle; 2-1-2: B = 1 held 1 s -> a cycle; 1-2-1 with 2 held 3.5 s -> none
    assert back_and_forth(t, states) == 2
    assert back_and_forth(t, states, within=4.0) == 3
    assert back_and_forth(t, np.array([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14])) == 0  # no return
    assert back_and_forth(t[:2], states[:2]) == 0


def test_command_variation_counts_every_change_without_a_threshold() -> None:
    from omniq.logs.measures import command_changes, command_variation

    switches = np.array([[0.5, 0, 0], [0.5, 0, 0], [0, 0.5, 0], [0, 0.5, 0], [0.5, 0, 0]])
    assert command_variation(switches) == pytest.approx(2 * np.sqrt(2))  # FWD -> LEFT -> FWD
    # a unit command turning 6 deg per step for 10 steps: no change reaches the threshold, but it adds
    # up to 10 chords of 2 sin(3 deg)
    angles = np.radians(6.0) * np.arange(11)
    swing = np.column_stack([0.5 * np.cos(angles), 0.5 * np.sin(angles), np.zeros(11)])
    assert command_changes(swing) == 0
    assert command_variation(swing) == pytest.approx(10 * 2 * np.sin(np.radians(3.0)))


def test_command_variation_rates_of_a_logged_run(tmp_path) -> None:
    test_set = shipped_test_sets()[0]
    recorder = evaluation_log(tmp_path, {"method": "oracle"}, test_set.name)
    evaluate(Oracle(), test_set, log=recorder)
    log = read_episode(recorder.path)
    m = log_measures(log)
    from omniq.logs.measures import command_variation

    total = command_variation(log.step_field("twist_command"))
    assert total > 0 and m.command_variation_per_m == pytest.approx(total / m.path_length_m)
    t = log.frame_times
    assert m.command_variation_per_s == pytest.approx(total / (t[-1] - t[0]))
    # a drive has no control steps: both rates are undefined
    assert driven_measures_without_state().command_variation_per_m is None


def driven_measures_without_state():
    t = np.linspace(0.0, 2.0, 64)
    poses = np.column_stack([0.5 * t, np.zeros_like(t), np.zeros_like(t)])
    return path_measures(t, poses)
