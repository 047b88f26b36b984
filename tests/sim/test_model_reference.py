"""The shipped model against the one it replaced (models/reference/omni_robot-2026-12.xml: Newton,
dynamic collision): the same drives end within 1 cm and 0.01 rad of each other, in the simulator."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from omniq.sim.driving import CHECK_DRIVES, check_drive_displacements
from omniq.sim.physics import OmniPhysics

REFERENCE = Path(__file__).resolve().parents[2] / "models" / "reference" / "omni_robot-2026-12.xml"


@pytest.fixture(scope="module")
def displacements() -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    return check_drive_displacements(OmniPhysics.load()), check_drive_displacements(
        OmniPhysics.load(REFERENCE)
    )


@pytest.mark.parametrize("drive", list(CHECK_DRIVES))
def test_the_shipped_model_drives_as_the_reference_did(displacements, drive: str) -> None:
    shipped, reference = (d[drive] for d in displacements)
    assert np.hypot(*(shipped[:2] - reference[:2])) < 0.01
    assert abs(shipped[2] - reference[2]) < 0.01


def test_the_reference_still_loads() -> None:
    physics = OmniPhysics.load(REFERENCE)
    assert physics.model.npair == 0 and physics.model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON


def test_explicit_pairs_are_the_contacts_geom_mixing_gave() -> None:
    """Under the reference's solver the pairs give the reference's trajectory bit for bit."""
    shipped = mujoco.MjModel.from_xml_path(str(OmniPhysics.load().xml_path))
    reference = mujoco.MjModel.from_xml_path(str(REFERENCE))
    shipped.opt.solver, shipped.opt.tolerance = reference.opt.solver, reference.opt.tolerance
    runs = []
    for model in (shipped, reference):
        data = mujoco.MjData(model)
        data.ctrl[:] = [5.0, -3.0, 4.0]
        mujoco.mj_step(model, data, 1500)
        runs.append(data.qpos.copy())
    assert shipped.npair == 62
    np.testing.assert_array_equal(*runs)
