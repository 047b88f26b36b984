"""Faults of the simulated robot (issue 11): each one checked on the physics it changes."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from omniq.cli import main
from omniq.errors import ConfigError
from omniq.learning.fuzzy import GOAL_STATE, FuzzyPartition
from omniq.learning.oracle import Oracle
from omniq.logs.reader import read_episode
from omniq.sim.driving import drive
from omniq.sim.faults import Faults
from omniq.sim.physics import OmniPhysics
from omniq.task.env import TaskConfig, eq3_reward, make_env
from omniq.task.episodes import run_episode
from omniq.task.evaluation import TestSet as TargetSet
from omniq.task.evaluation import evaluate
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig, training_metadata

FORWARD = np.array([0.5, 0.0, 0.0])
LEFT = np.array([0.0, 0.5, 0.0])
SHORT_SET = TargetSet("short", ((1.0, 0.5), (0.0, 1.0)))


def drive_with(faults: Faults, twist: np.ndarray = FORWARD, seconds: float = 2.0):
    """A drive from rest on a freshly loaded robot with `faults`."""
    return drive(OmniPhysics.load(faults=faults), twist, seconds)


@pytest.fixture(scope="module")
def nominal_forward():
    return drive_with(Faults())


# -- the parameters themselves ----------------------------------------------------------------
def test_parse_round_trip_and_nominal() -> None:
    faults = Faults.parse(["payload_kg=2", "payload_offset_m=0.05,-0.02", "wheel_torque_scale=0.5"])
    assert faults.payload_offset_m == (0.05, -0.02) and faults.weak_wheel == 1
    assert Faults.from_dict(json.loads(json.dumps(faults.to_dict()))) == faults
    assert Faults.parse([]).nominal and not faults.nominal
    assert Faults.from_dict(None) == Faults()


@pytest.mark.parametrize(
    "items, field",
    [
        (["bogus=1"], "bogus"),
        (["floor_friction"], "floor_friction"),
        (["floor_friction=abc"], "floor_friction"),
        (["floor_friction=0"], "floor_friction"),
        (["floor_friction=nan"], "floor_friction"),
        (["sensor_noise_m=-0.1"], "sensor_noise_m"),
        (["payload_kg=21"], "payload_kg"),
        (["payload_kg=1", "payload_offset_m=0.2,0"], "payload_offset_m"),
        (["weak_wheel=2"], "weak_wheel"),
        (["wheel_torque_scale=0.5", "weak_wheel=4"], "weak_wheel"),
        (["latency_s=0.1", "latency_s=0.2"], "latency_s"),
    ],
)
def test_bad_faults_name_the_field(items, field) -> None:
    with pytest.raises(ConfigError, match=field):
        Faults.parse(items)


def test_policy_config_records_faults_and_reads_old_files() -> None:
    config = TrainingConfig(task=TaskConfig(faults=Faults(latency_s=0.1, sensor_noise_deg=5.0)))
    data = json.loads(json.dumps(config.to_dict()))
    assert TrainingConfig.from_dict(data) == config
    assert training_metadata(config)["faults"]["latency_s"] == 0.1
    del data["task"]["faults"]  # a policy.json written before faults existed
    assert TrainingConfig.from_dict(data).task.faults.nominal


# -- model faults -----------------------------------------------------------------------------
def test_floor_friction_is_what_the_contacts_use() -> None:
    physics = OmniPhysics.load(faults=Faults(floor_friction=0.3))
    physics.place_robot()
    physics.step(50)
    contacts = [physics.data.contact[i] for i in range(physics.data.ncon)]
    assert len(contacts) >= 3
    assert all(c.friction[0] == pytest.approx(0.3) for c in contacts)


def test_low_friction_drives_less_and_reaches_later(nominal_forward) -> None:
    slippery = drive_with(Faults(floor_friction=0.05))
    # measured: nominal x 0.999 m; at friction 0.05 x 0.35 m (and it spins 77 deg)
    assert nominal_forward.displacement[0] > 0.98
    assert slippery.displacement[0] < 0.7 * nominal_forward.displacement[0]
    nominal = evaluate(Oracle(), SHORT_SET)
    late = evaluate(Oracle(), SHORT_SET, task=TaskConfig(faults=Faults(floor_friction=0.05)))
    # measured: the oracle takes 1.44 s + 2.24 s nominal, 2.82 s + 3.42 s at friction 0.05
    assert late.reached == nominal.reached == 2
    assert late.elapsed_s > 1.3 * nominal.elapsed_s


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.06, 0.03)])
def test_payload_keeps_the_robot_level_and_on_course(nominal_forward, offset) -> None:
    faults = Faults(payload_kg=3.0, payload_offset_m=offset)
    physics = OmniPhysics.load(faults=faults)
    base = physics.structure.base_body
    assert physics.model.body_subtreemass[base] == pytest.approx(2.6 + 3.0, abs=0.01)
    assert physics.model.body_ipos[base][:2] == pytest.approx(np.array(offset) * 3.0 / 5.0, abs=1e-3)
    loaded = drive(physics, FORWARD, 2.0)
    # measured: tilt 0.09 deg (centre) / 0.18 deg (offset); x 0.995 / 0.997 m against 0.999 m
    assert loaded.max_tilt_deg < 1.0
    assert (
        abs(loaded.displacement[0] - nominal_forward.displacement[0]) < 0.02 * nominal_forward.displacement[0]
    )


def test_weak_wheel_bends_a_sideways_drive() -> None:
    physics = OmniPhysics.load(faults=Faults(wheel_torque_scale=0.1, weak_wheel=2))
    assert physics.model.actuator_forcerange[1] == pytest.approx([-0.15, 0.15])
    assert physics.model.actuator_forcerange[0] == pytest.approx([-1.5, 1.5])
    weak = drive(physics, LEFT, 2.0)
    nominal = drive_with(Faults(), LEFT)
    # measured: nominal x error 0.000 m, yaw 0.00 rad; weak wheel 2 at 0.1: x -0.107 m, yaw +0.026 rad
    assert abs(nominal.displacement[0]) < 0.01
    assert abs(weak.displacement[0]) > 0.05
    assert abs(weak.displacement[2]) > abs(nominal.displacement[2]) + 0.01


def _motion_start(faults: Faults) -> float:
    """Seconds from the command to the chassis having moved 2 mm forward."""
    physics = OmniPhysics.load(faults=faults)
    physics.place_robot()
    physics.step(125)
    x0, start = physics.base_pose()[0], physics.data.time
    physics.command_twist(FORWARD)
    while physics.base_pose()[0] - x0 < 0.002:
        physics.step(1)
        assert physics.data.time - start < 2.0
    return physics.data.time - start


def test_latency_delays_the_start_of_motion() -> None:
    nominal, late = _motion_start(Faults()), _motion_start(Faults(latency_s=0.2))
    # measured: nominal 0.104 s, latency 0.2 s: 0.304 s
    assert late - nominal == pytest.approx(0.2, abs=0.01)


# -- sensor noise -----------------------------------------------------------------------------
NOISY = TaskConfig(faults=Faults(sensor_noise_m=0.1, sensor_noise_deg=15.0))


def test_sensor_noise_repeats_with_its_seed() -> None:
    first, again = (evaluate(Oracle(), SHORT_SET, task=NOISY, seed=4) for _ in range(2))
    other = evaluate(Oracle(), SHORT_SET, task=NOISY, seed=5)
    clean = evaluate(Oracle(), SHORT_SET)
    # measured: seed 4 and seed 5 differ in their per-target times; both differ from the noiseless run
    assert first == again
    assert other.per_target_s != first.per_target_s
    assert clean.per_target_s != first.per_target_s


def test_training_with_sensor_noise_repeats_with_its_seed() -> None:
    config = TrainingConfig(method="fuzzy", seed=1, max_episodes=2, continuation_episodes=0, task=NOISY)
    one, two = train(config), train(config)
    other = train(replace(config, seed=2))
    assert np.array_equal(one.q, two.q) and [h.elapsed_s for h in one.history] == [
        h.elapsed_s for h in two.history
    ]
    assert not np.array_equal(one.q, other.q)


def test_noise_reaches_the_agent_only() -> None:
    env = make_env(targets=SHORT_SET.targets, task=NOISY, noise_seed=0)
    timestep = env.reset()
    distance, angle = env.physics.target_polar()
    assert timestep.observation["target_distance"][0] != distance
    assert timestep.observation["target_angle"][0] != angle
    truth: dict[float, bool] = {}  # frame time -> the true state is the goal (seen before the task's check)
    partition = FuzzyPartition()
    env.physics.frame_observers.insert(
        0,
        lambda p: truth.__setitem__(p.data.time, partition.dominant_state(*p.target_polar()) == GOAL_STATE),
    )
    result = run_episode(env, Oracle())
    reached = [o for o in result.outcomes if o.reached]
    assert reached
    assert all(truth[o.ended_s] for o in reached)


def test_reward_uses_the_true_state() -> None:
    env = make_env(targets=SHORT_SET.targets, task=NOISY, noise_seed=0)
    env.reset()
    truth = eq3_reward(*env.physics.target_polar(), NOISY, FuzzyPartition().robot_radius)
    assert env.task.get_reward(env.physics) == truth


# -- the command line -------------------------------------------------------------------------
@pytest.mark.parametrize("fault", ["bogus=1", "floor_friction=abc", "wheel_torque_scale=0", "weak_wheel=2"])
@pytest.mark.parametrize("command", [["drive"], ["evaluate", "oracle"], ["train", "--method", "fuzzy"]])
def test_bad_fault_on_the_command_line_is_one_line_exit_2(command, fault, capsys, tmp_path) -> None:
    extra = ["--out", str(tmp_path / "p")] if command[0] == "train" else []
    assert main([*command, *extra, "--no-log", "--fault", fault]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fault.split("=")[0] in err[0]


def test_logs_record_the_faults(tmp_path, capsys) -> None:
    args = ["--fault", "payload_kg=1", "--fault", "latency_s=0.02", "--logdir", str(tmp_path)]
    assert main(["drive", "--seconds", "0.2", *args]) == 0
    targets = tmp_path / "t.json"
    targets.write_text(json.dumps({"targets": [[0.5, 0.0]]}))
    assert main(["evaluate", "oracle", "--targets", str(targets), *args]) == 0
    logs = sorted(tmp_path.glob("*/*.mcap"))
    assert len(logs) == 2
    for log in logs:
        faults = read_episode(log).metadata["faults"]
        faults = json.loads(faults) if isinstance(faults, str) else faults
        assert Faults.from_dict(faults) == Faults(payload_kg=1.0, latency_s=0.02)
        # the attached model is the faulty robot: a replay compiles the payload and its mass
        import mujoco

        attached = mujoco.MjModel.from_xml_string(read_episode(log).model_xml)
        nominal = OmniPhysics.load().model.ptr
        assert attached.geom("payload").id >= 0
        assert attached.body_subtreemass[0] == pytest.approx(nominal.body_subtreemass[0] + 1.0)
