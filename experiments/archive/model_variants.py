"""The solver and collision settings of models/omni_robot.xml, measured: speed and whether it drives the same.

Each variant is the reference model (models/reference/omni_robot-2026-12.xml: Newton, dynamic
collision) or the shipped one (explicit contact pairs) with one or more options changed. For each it
prints, against the reference:

- the speed ratio on a study's motion (`omniq.bench.bench_models`: the same recorded wheel controls
  for every variant, one rollout per run, interleaved best-of rounds in this one process);
- MuJoCo's solver iterations per step on that motion;
- the largest end-of-drive difference over `omniq.sim.driving.CHECK_DRIVES` (cm and rad) and the
  wheel-limit drive's speed (1.5 m/s asked diagonally, 1.022 m/s after scaling).

    PYTHONPATH=src python experiments/archive/model_variants.py [--rounds 7]
"""

import argparse
import math
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from omniq.bench import bench_models, study_controls
from omniq.sim.driving import check_drive_displacements, drive
from omniq.sim.physics import OmniPhysics
from omniq.sim.stepping import Rollout

MODELS = Path(__file__).resolve().parents[2] / "models"
REFERENCE = MODELS / "reference" / "omni_robot-2026-12.xml"
SHIPPED = MODELS / "omni_robot.xml"
PGS, CG, NEWTON = mujoco.mjtSolver.mjSOL_PGS, mujoco.mjtSolver.mjSOL_CG, mujoco.mjtSolver.mjSOL_NEWTON


def fewer_rollers(xml: str, per_row: int) -> str:
    """The robot with `per_row` rollers in each of a wheel's two rows (the second row offset by half
    the spacing), the wheel's roller mass unchanged."""
    step = 360.0 / per_row
    half = math.radians(step / 2)
    xml = xml.replace(
        'replicate count="10" euler="0 0 36"', f'replicate count="{per_row}" euler="0 0 {step:g}"'
    )
    xml = xml.replace(
        'pos="0.0285317 0.0092705 -0.006"',
        f'pos="{0.03 * math.cos(half):.7f} {0.03 * math.sin(half):.7f} -0.006"',
    )
    xml = xml.replace('axis="-0.3090170 0.9510565 0"', f'axis="{-math.sin(half):.7f} {math.cos(half):.7f} 0"')
    xml = xml.replace('mass="0.004"', f'mass="{0.04 / per_row:.6f}"')
    digits = len(str(per_row))  # how <replicate> numbers its copies
    kept = {f"wheel_{w}_roller_{r}{i:0{digits}d}" for w in (1, 2, 3) for r in "ab" for i in range(per_row)}
    lines = []
    for line in xml.splitlines():
        if 'geom2="wheel_' in line:
            name = line.split('"')[3]  # <pair geom1="floor" geom2="NAME"/>
            if name[:-2] + name[-2:].lstrip("0").rjust(digits, "0") not in kept:
                continue
            line = line.replace(name, name[:-2] + name[-2:].lstrip("0").rjust(digits, "0"))
        lines.append(line)
    return "\n".join(lines)


def variant(base: Path, folder: Path, name: str, xml_edit=None, **option) -> tuple[str, Path]:
    """`base` with `option` set on <option> (and its text edited by `xml_edit`), written to `folder`."""
    spec = mujoco.MjSpec.from_string(xml_edit(base.read_text()) if xml_edit else base.read_text())
    for key, value in option.items():
        setattr(spec.option, key, value)
    path = folder / f"{len(list(folder.iterdir())):02d}.xml"
    path.write_text(spec.to_xml())
    return name, path


def variants(folder: Path) -> list[tuple[str, Path]]:
    """The variants measured, the reference first."""
    euler, pyramidal = mujoco.mjtIntegrator.mjINT_EULER, mujoco.mjtCone.mjCONE_PYRAMIDAL
    return [
        ("reference (Newton, dynamic collision)", REFERENCE),
        variant(REFERENCE, folder, "reference + PGS", solver=PGS),
        variant(REFERENCE, folder, "reference + CG", solver=CG),
        variant(REFERENCE, folder, "reference + dense Jacobian", jacobian=mujoco.mjtJacobian.mjJAC_DENSE),
        variant(SHIPPED, folder, "explicit pairs (Newton)", solver=NEWTON, tolerance=1e-8),
        variant(SHIPPED, folder, "pairs + PGS", tolerance=1e-8),
        variant(SHIPPED, folder, "pairs + PGS + tolerance 1e-6", tolerance=1e-6),
        ("pairs + PGS + tolerance 1e-4 (shipped)", SHIPPED),
        variant(SHIPPED, folder, "pairs + PGS + tolerance 1e-3", tolerance=1e-3),
        variant(SHIPPED, folder, "pairs + PGS + tolerance 1e-4 + 5 iterations", iterations=5),
        variant(SHIPPED, folder, "pairs + PGS + tolerance 1e-4 + Euler", integrator=euler),
        variant(SHIPPED, folder, "pairs + PGS + tolerance 1e-4 + pyramidal cones", cone=pyramidal),
        variant(SHIPPED, folder, "shipped with 9 rollers per row", lambda xml: fewer_rollers(xml, 9)),
        variant(SHIPPED, folder, "shipped with 8 rollers per row", lambda xml: fewer_rollers(xml, 8)),
    ]


def iterations_per_step(path: Path, controls: np.ndarray) -> float:
    """MuJoCo's mean solver iterations per step over `controls`, from rest."""
    physics = OmniPhysics.load(path)
    physics.place_robot()
    rollout, total = Rollout(physics.model.ptr, physics.data.ptr), 0
    for chunk in np.array_split(controls, len(controls)):
        rollout.run(chunk)
        total += int(physics.data.solver_niter[0])
    return total / len(controls)


def wheel_limit_speed(path: Path) -> float:
    """Measured speed of the robot asked 1.5 m/s diagonally (the IK scales it to the wheel limit)."""
    result = drive(OmniPhysics.load(path), np.array([1.5, 1.5, 0.0]), 4.0)
    return float(np.hypot(*result.measured[:2]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds, best of which counts")
    args = parser.parse_args()
    controls = study_controls()
    with tempfile.TemporaryDirectory() as temporary:
        chosen = variants(Path(temporary))
        speeds = bench_models([str(path) for _, path in chosen], controls, rounds=args.rounds)
        reference = check_drive_displacements(OmniPhysics.load(REFERENCE))
        print(
            f"mujoco {mujoco.__version__}; reference {speeds[0].per_second:,.0f} steps/s on a study's motion\n"
        )
        print(
            "| variant | speed ratio | solver iterations per step | drives: worst cm | worst rad | wheel limit m/s |"
        )
        print("|---|---:|---:|---:|---:|---:|")
        for (name, path), speed in zip(chosen, speeds):
            ends = check_drive_displacements(OmniPhysics.load(path))
            cm = max(100 * np.hypot(*(ends[k][:2] - reference[k][:2])) for k in ends)
            rad = max(abs(ends[k][2] - reference[k][2]) for k in ends)
            print(
                f"| {name} | {speeds[0].seconds / speed.seconds:.2f} | {iterations_per_step(path, controls):.1f} "
                f"| {cm:.3f} | {rad:.4f} | {wheel_limit_speed(path):.3f} |"
            )


if __name__ == "__main__":
    main()
