"""MuJoCo Warp on Warp's CPU device against MuJoCo C running the same robot with Newton.

The Warp backend steps the shipped model with the Newton solver in float32; MuJoCo C runs the Newton
reference model (models/reference/omni_robot-2026-12.xml, whose explicit-pair twin under Newton is
bit-identical to it). Skipped without the warp extra; slow (Warp's CPU device steps about 40 worlds
a second; the first run in a fresh kernel cache compiles for about a minute, ~/.cache/warp keeps it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco_warp")  # the warp extra

from omniq.bench.worlds import world_rate  # noqa: E402
from omniq.learning.oracle import Oracle  # noqa: E402
from omniq.sim.backends import Backend, select  # noqa: E402
from omniq.sim.driving import CHECK_DRIVES, check_drive_displacements, check_drives_together  # noqa: E402
from omniq.sim.physics import OmniPhysics  # noqa: E402
from omniq.task.evaluation import evaluate, select_sets  # noqa: E402

pytestmark = pytest.mark.slow

REFERENCE = str(Path(__file__).resolve().parents[2] / "models" / "reference" / "omni_robot-2026-12.xml")
WARP_CPU = Backend("warp", "cpu")


@pytest.fixture(scope="module")
def warp_drives() -> dict[str, np.ndarray]:
    """The check drives of the shipped model on Warp's CPU device, one world a drive, in one batch."""
    return check_drives_together([OmniPhysics.load(backend=WARP_CPU) for _ in CHECK_DRIVES])


def test_the_check_drives_end_within_a_millimetre_of_mujoco_c_newton(warp_drives) -> None:
    reference = check_drive_displacements(OmniPhysics.load(REFERENCE))
    for name, moved in reference.items():
        warp = warp_drives[name]
        assert np.hypot(*(warp[:2] - moved[:2])) < 1e-3, name
        assert abs(warp[2] - moved[2]) < 0.005, name
        assert np.hypot(*moved[:2]) > 0.4 or abs(moved[2]) > 1.0, name  # each drive goes somewhere


def test_the_warp_physics_is_newton_not_the_shipped_pgs(warp_drives) -> None:
    """The shipped model under PGS drives a few hundredths of a millimetre from Newton (0.07 mm on this
    drive, where they differ most): Warp, stepping the same model with Newton, is nearer Newton."""
    reference = check_drive_displacements(OmniPhysics.load(REFERENCE))
    shipped = check_drive_displacements(OmniPhysics.load())
    name = "left, then forward"
    assert np.hypot(*(warp_drives[name] - reference[name])[:2]) < np.hypot(
        *(shipped[name] - reference[name])[:2]
    )


def test_an_oracle_evaluation_on_test1_matches_mujoco_c_newton() -> None:
    test1 = select_sets("1")[0]
    reference = evaluate(Oracle(), test1, model=REFERENCE)
    select(WARP_CPU)
    try:
        warp = evaluate(Oracle(), test1)
    finally:
        select(Backend())
    assert (warp.reached, warp.missed) == (reference.reached, reference.missed) == (len(test1.targets), ())
    assert abs(warp.elapsed_s - reference.elapsed_s) <= 0.1


def test_bench_counts_world_steps_on_warp() -> None:
    rate = world_rate(WARP_CPU, 2, periods=1)
    assert (rate.backend, rate.worlds, rate.steps) == ("warp (cpu)", 2, 125)
    assert rate.world_steps_per_s == pytest.approx(2 * 125 / rate.seconds)


def test_a_world_steps_the_same_bits_in_a_warp_batch_as_alone() -> None:
    """Each world of a lockstep batch ends as stepping it alone on Warp leaves it, and a world left out
    of a call is untouched."""
    from omniq.sim.batch import batch_rollout, step_worlds

    commands = [(0.4, 0.0, 0.5), (0.2, 0.2, -0.8)]

    def robots() -> list[OmniPhysics]:
        made = [OmniPhysics.load(backend=WARP_CPU) for _ in commands]
        for k, robot in enumerate(made):
            robot.place_robot(0.1 * k, 0.0, 0.3 * k)
            robot.command_twist(np.array(commands[k]))
        return made

    batch, alone = robots(), robots()
    rollout = batch_rollout(batch)
    step_worlds(rollout, [0, 1], 64)
    step_worlds(rollout, [1], 64)
    for k, calls in enumerate((1, 2)):
        for _ in range(calls):
            alone[k].step(64)
        for field in ("time", "qpos", "qvel", "qacc_warmstart", "ctrl"):
            np.testing.assert_array_equal(getattr(batch[k].data, field), getattr(alone[k].data, field), field)


def test_a_world_ends_the_same_in_warp_batches_of_1_4_and_16() -> None:
    """Batch independence on Warp at several sizes: world k of a batch of 16 ends bit-identical to
    world k of a batch of 4 and to world k stepped alone (its neighbours drive other commands)."""
    from omniq.sim.batch import batch_rollout, step_worlds

    commands = np.random.default_rng(7).uniform((-0.4, -0.4, -0.8), (0.4, 0.4, 0.8), (16, 3))

    def ended(worlds: list[int]) -> list[OmniPhysics]:
        """Worlds `worlds` (each its own placement and command) after one 64-step call as one batch."""
        made = [OmniPhysics.load(backend=WARP_CPU) for _ in worlds]
        for robot, k in zip(made, worlds):
            robot.place_robot(0.05 * k, -0.03 * k, 0.2 * k)
            robot.command_twist(commands[k])
        step_worlds(batch_rollout(made), list(range(len(made))), 64)
        return made

    sixteen = ended(list(range(16)))
    four = ended([0, 1, 2, 3])
    alone = {k: ended([k])[0] for k in (0, 3)}
    for k in range(4):
        others = [four[k]] + ([alone[k]] if k in alone else [])
        for other in others:
            for field in ("time", "qpos", "qvel", "qacc_warmstart", "ctrl"):
                np.testing.assert_array_equal(
                    getattr(sixteen[k].data, field), getattr(other.data, field), field
                )
    assert not np.array_equal(sixteen[0].data.qpos, sixteen[3].data.qpos)  # the worlds did differ
