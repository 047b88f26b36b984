"""`OmniPhysics.load` compiles a model file once per process: every load still gets a model of its own,
and a changed file or another fault is compiled again."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omniq.sim.faults import Faults
from omniq.sim.model import default_model
from omniq.sim.physics import OmniPhysics


def _drive(physics: OmniPhysics) -> np.ndarray:
    physics.place_robot()
    physics.command_twist(np.array([0.4, -0.2, 0.5]))
    physics.step(250)
    return physics.data.qpos.copy()


def test_each_load_has_its_own_model_and_drives_as_a_fresh_compile(tmp_path: Path) -> None:
    fresh = tmp_path / "robot.xml"  # a path this process has never compiled
    fresh.write_text(default_model().read_text())
    expected = _drive(OmniPhysics.load(fresh))
    first, second = OmniPhysics.load(default_model()), OmniPhysics.load(default_model())
    assert first.model.ptr is not second.model.ptr
    first.model.opt.timestep = 0.002
    assert second.model.opt.timestep == 0.004 and OmniPhysics.load().model.opt.timestep == 0.004
    assert np.array_equal(_drive(second), expected)


def test_a_changed_file_is_compiled_again(tmp_path: Path) -> None:
    path = tmp_path / "robot.xml"
    text = default_model().read_text()
    path.write_text(text)
    assert OmniPhysics.load(path).model.opt.timestep == 0.004
    path.write_text(text.replace('timestep="0.004"', 'timestep="0.002"'))
    assert OmniPhysics.load(path).model.opt.timestep == 0.002


def test_model_changing_faults_get_their_own_compile() -> None:
    slippery = OmniPhysics.load(faults=Faults(floor_friction=0.3))
    nominal = OmniPhysics.load(faults=Faults(latency_s=0.008))  # latency does not change the model
    assert np.allclose(slippery.model.pair_friction[:, :2], 0.3)
    assert np.allclose(nominal.model.pair_friction[:, :2], 1.0)
    assert slippery.faulted_xml is not None and nominal.faulted_xml is None
    assert OmniPhysics.load(faults=Faults(floor_friction=0.3)).faulted_xml == slippery.faulted_xml
