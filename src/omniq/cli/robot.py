"""`omniq drive`, `omniq snapshot` and `omniq bench`: the robot itself."""

from __future__ import annotations

import argparse
import json

import numpy as np

from omniq.cli.common import check_logdir, finite, log_options, model_option, pixels, positive
from omniq.files import check_writable_file


# -- drive ------------------------------------------------------------------------------------
def _cmd_drive(args: argparse.Namespace) -> int:
    from omniq.sim.driving import drive
    from omniq.sim.physics import OmniPhysics

    check_logdir(args)
    physics = OmniPhysics.load(args.model)
    recorder = None
    if not args.no_log:
        from omniq.logs.recording import PhysicsRecorder, run_folder

        path = run_folder(args.logdir, "drive") / "drive.mcap"
        recorder = PhysicsRecorder(
            path, {"command": "drive", "vx": args.vx, "vy": args.vy, "wz": args.wz, "seconds": args.seconds}
        )
    result = drive(physics, np.array([args.vx, args.vy, args.wz]), args.seconds, recorder=recorder)
    if args.json:
        print(json.dumps(result.as_dict()))
        return 0
    c, m, d, cd = result.commanded, result.measured, result.displacement, result.commanded_displacement
    print(f"commanded twist   vx {c[0]:+.4f} m/s  vy {c[1]:+.4f} m/s  wz {c[2]:+.4f} rad/s")
    print(f"measured twist    vx {m[0]:+.4f} m/s  vy {m[1]:+.4f} m/s  wz {m[2]:+.4f} rad/s  (ramp settled)")
    print(f"commanded motion  x {cd[0]:+.4f} m  y {cd[1]:+.4f} m  yaw {np.degrees(cd[2]):+.2f} deg")
    print(
        f"displacement      x {d[0]:+.4f} m  y {d[1]:+.4f} m  yaw {np.degrees(d[2]):+.2f} deg  (start frame)"
    )
    print(f"largest tilt      {result.max_tilt_deg:.3f} deg")
    if recorder is not None:
        print(f"episode log: {recorder.path}")
    return 0


def add_drive(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "drive",
        parents=[model_option(), log_options()],
        help="drive the robot with a constant body twist and report what it did",
        description="Drive the simulated robot from rest with a constant body twist through the IK layer "
        "(wheel-limit scaling and acceleration ramp included), then stop. Reports the commanded and measured "
        "steady twist, the displacement in the start frame (x forward, y left) and the largest chassis tilt.",
    )
    p.add_argument("--vx", type=finite, default=0.0, help="forward speed, m/s (default 0)")
    p.add_argument("--vy", type=finite, default=0.0, help="leftward speed, m/s (default 0)")
    p.add_argument("--wz", type=finite, default=0.0, help="yaw rate, rad/s, counter-clockwise (default 0)")
    p.add_argument("--seconds", type=positive, default=2.0, help="how long to hold the twist (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(run=_cmd_drive)


# -- snapshot ---------------------------------------------------------------------------------
def _cmd_snapshot(args: argparse.Namespace) -> int:
    check_writable_file(args.out)
    from omniq.sim.rendering import snapshot

    print(snapshot(args.out, args.camera, args.width, args.height, args.model))
    return 0


def add_snapshot(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "snapshot",
        parents=[model_option()],
        help="render the robot offscreen into a PNG",
        description="Render the robot model offscreen (MUJOCO_GL=egl unless set otherwise) into a PNG file.",
    )
    p.add_argument("--out", required=True, help="output .png file")
    p.add_argument("--camera", default="track", help="camera name: track or top (default track)")
    p.add_argument("--width", type=pixels, default=640, help="pixels (default 640)")
    p.add_argument("--height", type=pixels, default=480, help="pixels (default 480)")
    p.set_defaults(run=_cmd_snapshot, renders=True)


# -- bench ------------------------------------------------------------------------------------
def _cmd_bench(args: argparse.Namespace) -> int:
    from omniq.bench import report

    print(report(args.model))
    return 0


def add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        parents=[model_option()],
        help="measure physics and control-loop speed",
        description="Measure, in one run: bare mj_step steps/s of the robot model, the full control step "
        "(ramp + IK + actuators + physics substeps) as a ratio to the same number of bare steps, and the "
        "cost of the IK. Prints Markdown for BENCHMARKS.md.",
    )
    p.set_defaults(run=_cmd_bench, renders=True)
