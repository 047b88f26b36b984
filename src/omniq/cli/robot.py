"""`omniq drive`, `omniq snapshot` and `omniq bench`: the robot itself."""

from __future__ import annotations

import argparse
import json

import numpy as np

from omniq.cli.common import (
    PIXELS,
    SECONDS,
    SEED,
    SPEED,
    YAW_RATE,
    Deprecated,
    backend_option,
    bounded,
    check_logdir,
    fault_option,
    log_options,
    model_option,
    parse_faults,
    ramp_option,
)
from omniq.cli.study import STEPS, WORKERS
from omniq.cli.train import CHECKPOINT_SETS
from omniq.files import check_writable_file, strict_json
from omniq.learning.agents import METHOD_NAMES

# -- drive ------------------------------------------------------------------------------------
TWIST_FLAGS = (("vx", "--vx"), ("vy", "--vy"), ("wz", "--wz"), ("seconds", "--seconds"))


def _drive_segments(args: argparse.Namespace) -> tuple[list, dict[str, object]]:
    """The segments to drive and the log's metadata: from --plan, or one from --vx/--vy/--wz/--seconds."""
    from omniq.errors import OmniqError
    from omniq.sim.plans import Segment, load_plan

    if args.plan is not None:
        given = [flag for name, flag in TWIST_FLAGS if getattr(args, name) is not None]
        if given:
            raise OmniqError(f"--plan excludes {', '.join(given)} (the plan gives every twist and duration)")
        segments = list(load_plan(args.plan))
        return segments, {"command": "drive", "plan": [s.as_dict() for s in segments]}
    values = {name: getattr(args, name) for name, _ in TWIST_FLAGS}
    values = {k: v for k, v in values.items() if v is not None}
    values.setdefault("seconds", 2.0)
    segment = Segment(**values)
    return [segment], {"command": "drive", **segment.as_dict()}


def _cmd_drive(args: argparse.Namespace) -> int:
    from omniq.sim.backends import backend_record
    from omniq.sim.driving import drive_plan
    from omniq.sim.physics import OmniPhysics

    faults = parse_faults(args)
    segments, metadata = _drive_segments(args)
    check_logdir(args)
    physics = OmniPhysics.load(args.model, faults=faults)
    if args.ramp != "bang":
        from omniq.task.env import TaskConfig, task_ramp

        physics.ramp = task_ramp(TaskConfig(ramp=args.ramp))  # the lag at the study's unit actions
        metadata["ramp"] = args.ramp
    metadata["faults"] = faults.to_dict()
    metadata.update(backend_record())
    recorder = None
    if not args.no_log:
        from omniq.logs.recording import PhysicsRecorder, run_folder

        path = run_folder(args.logdir, "drive") / "drive.mcap"
        recorder = PhysicsRecorder(path, metadata)
    result = drive_plan(physics, segments, recorder=recorder)
    if args.json:
        print(json.dumps(result.as_dict()))
        return 0
    c, m, d, cd = result.commanded, result.measured, result.displacement, result.commanded_displacement
    last = " (last segment)" if len(segments) > 1 else ""
    print(f"commanded twist   vx {c[0]:+.4f} m/s  vy {c[1]:+.4f} m/s  wz {c[2]:+.4f} rad/s{last}")
    how = "mean once the ramp settled" if result.settled else "as the command ended"
    if not result.settled and np.any(c):
        how += ": the ramp never settled"
    print(f"measured twist    vx {m[0]:+.4f} m/s  vy {m[1]:+.4f} m/s  wz {m[2]:+.4f} rad/s  ({how})")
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
        parents=[model_option(), backend_option(), log_options(), fault_option(), ramp_option()],
        help="drive the robot with a constant body twist (or a plan of them) and report what it did",
        description="Drive the simulated robot from rest with a constant body twist through the IK layer "
        "(wheel-limit scaling and acceleration ramp included), then stop. Reports the commanded and measured "
        "steady twist, the displacement in the start frame (x forward, y left) and the largest chassis tilt. "
        'With --plan, drive a sequence of twists from a JSON file {"segments": [{"vx": 0.5, "vy": 0, '
        '"wz": 0, "seconds": 2}, ...]} (body frame; a missing component is 0), each switch ramped too.',
    )
    limits = "; scaled down to the wheel limits"
    p.add_argument(
        "--vx", type=SPEED, default=None, help=f"forward speed, m/s, in {SPEED} (default 0{limits})"
    )
    p.add_argument(
        "--vy", type=SPEED, default=None, help=f"leftward speed, m/s, in {SPEED} (default 0{limits})"
    )
    p.add_argument(
        "--wz",
        type=YAW_RATE,
        default=None,
        help=f"yaw rate, rad/s, counter-clockwise, in {YAW_RATE} (default 0)",
    )
    p.add_argument(
        "--seconds", type=SECONDS, default=None, help=f"how long to hold the twist, in {SECONDS} (default 2)"
    )
    p.add_argument(
        "--plan",
        metavar="PLAN.json",
        default=None,
        help="drive a sequence of twists (excludes --vx/--vy/--wz/--seconds)",
    )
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
    p.add_argument("--width", type=PIXELS, default=640, help=f"pixels, in {PIXELS} (default 640)")
    p.add_argument("--height", type=PIXELS, default=480, help=f"pixels, in {PIXELS} (default 480)")
    p.set_defaults(run=_cmd_snapshot, renders=True)


# -- bench ------------------------------------------------------------------------------------
COST_SEEDS = bounded(int, 1, 10)  # --cost workers: a small study, run twice


def _cmd_bench(args: argparse.Namespace) -> int:
    if args.backend is not None:
        return _cmd_world_rates(args)
    if args.cost is not None:
        return _cmd_cost(args)
    from omniq.bench import measure, report

    results = measure(args.model)
    print(strict_json(results.as_dict(), indent=None) if args.json else report(results))
    return 0


def _cmd_world_rates(args: argparse.Namespace) -> int:
    """--backend: world-steps/s of a batch of each --worlds size on that backend."""
    from omniq.errors import OmniqError

    if args.cost is not None:
        raise OmniqError(
            "--cost measures MuJoCo C's trainings and study engine: leave out --backend (or --cost)"
        )
    from omniq.bench.worlds import world_rate
    from omniq.sim.backends import selected

    for worlds in args.worlds:
        rate = world_rate(selected(), worlds, model_path=args.model)
        print(strict_json(rate.as_dict(), indent=None) if args.json else rate.line(), flush=True)
    return 0


TRAINING_COSTS = ("budget", "curve", "batch")  # omniq.bench.costs
ENGINE_COSTS = ("job", "engine", "workers", "ray")  # omniq.study.costs, omniq.study.run.ray_cost


def _engine_costs(args: argparse.Namespace) -> list:
    """What the study engine costs: one job, a small study, 1 against 2 workers, or Ray."""
    if args.cost == "ray":
        from omniq.study.run.ray_cost import ray_cost

        return [ray_cost(cpus=args.workers)]
    from omniq.study import costs

    if args.cost == "job":
        return [costs.job_cost(log=not args.no_log)]
    if args.cost == "engine":
        return [costs.engine_cost(args.workers)]
    return costs.worker_speedup(args.seeds)


def _cmd_cost(args: argparse.Namespace) -> int:
    from omniq.bench import costs
    from omniq.task.training import TrainingConfig

    sets = {"checkpoint_sets": args.checkpoint_sets}
    if args.cost in ENGINE_COSTS:
        found = _engine_costs(args)
    elif args.cost == "budget":
        grid = {"n_distance": 8, "n_angle": 32} if args.method in (None, "conventional") else {}
        steps = {"budget_steps": args.budget_steps or 5000, "checkpoint_every": args.checkpoint_every or 1000}
        config = TrainingConfig(
            method=args.method or "conventional", seed=args.seed or 0, **steps, **sets, **grid
        )
        found = [costs.budget_cost(config)]
    elif args.cost == "curve":
        seed = 1 if args.seed is None else args.seed
        found = costs.curve_cost(args.checkpoint_every or 2000, args.checkpoint_sets, seed)
    else:
        config = TrainingConfig(method=args.method or "fuzzy", budget_steps=args.budget_steps or 1500)
        found = costs.batch_cost(config, args.worlds)
    for cost in found:
        print(strict_json(cost.as_dict(), indent=None))
    return 0


BENCH_WORLDS = bounded(int, 1, 65536)  # worlds of one measured batch (a GPU holds thousands)


def _worlds(text: str) -> list[int]:
    """K,K,...: the batch sizes of --cost batch or --backend."""
    return [BENCH_WORLDS(k) for k in text.split(",")]


BENCH_HELP = (
    "Measure, in one run: bare mj_step steps/s of the robot model, the full control step (ramp + IK + "
    "actuators + physics substeps) as a ratio to the same number of bare steps, and the cost of the IK. "
    "Prints Markdown for BENCHMARKS.md. What trainings cost: --cost budget: one budgeted training with "
    "checkpoints (default crisp Q-learning on the 8 x 32 grid, 5,000 control steps, a checkpoint every "
    "1,000), its training and checkpoints apart, and the resolution study extrapolated from it; --cost "
    "batch: MuJoCo's share of a training's CPU time, K seeds one by one against one batch of K worlds "
    "(default budget 1,500 control steps); --cost curve: one default training of each learner and fuzzy "
    "with checkpoints, in control steps, physics steps and seconds. What the study engine costs: --cost "
    "job: where one default fuzzy job's time goes (MuJoCo's share, the motion's cost beyond the bare rate); "
    "--cost engine: the physics-bound efficiency of 6 small jobs on --workers processes; --cost workers: "
    "the speed-up from 1 to 2 workers on one small study; --cost ray: Ray's start-up and per-task overhead "
    "(the ray extra). Each cost prints one JSON line a run. With --backend c|warp (and --device): world-steps/s "
    "of a batch of each --worlds size on that backend, a study's motion a control period at a time, one line "
    "(or JSON object) a size."
)


def _add_cost_options(p: argparse.ArgumentParser) -> None:
    """--cost and the options of its modes."""
    p.add_argument(
        "--cost",
        choices=TRAINING_COSTS + ENGINE_COSTS,
        help="measure what trainings or the study engine cost",
    )
    p.add_argument(
        "--method", choices=METHOD_NAMES, help="with --cost: the learner (budget: conventional, batch: fuzzy)"
    )
    p.add_argument(
        "--budget-steps",
        type=STEPS,
        help="with --cost budget or batch: control steps of each training (5000, 1500)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=STEPS,
        help="with --cost budget or curve: control steps between checkpoints (1000, 2000)",
    )
    p.add_argument(
        "--checkpoint-sets",
        type=CHECKPOINT_SETS,
        default=4,
        help="with --cost budget or curve: validation sets a checkpoint runs (4)",
    )
    for old, new in (
        ("--budget", "--budget-steps"),
        ("--every", "--checkpoint-every"),
        ("--sets", "--checkpoint-sets"),
    ):
        kind = CHECKPOINT_SETS if old == "--sets" else STEPS
        p.add_argument(old, dest=new[2:].replace("-", "_"), type=kind, action=Deprecated, new=new)
    p.add_argument("--seed", type=SEED, help="with --cost budget or curve: the training seed (0, 1)")
    p.add_argument(
        "--worlds",
        type=_worlds,
        default=[1, 4, 8],
        help="with --cost batch or --backend: K,K,... (default 1,4,8)",
    )
    p.add_argument("--no-log", action="store_true", help="with --cost job: write no MCAP logs")
    p.add_argument(
        "--workers",
        type=WORKERS,
        default=2,
        help=f"with --cost engine or ray: processes (Ray: CPUs), in {WORKERS} (2)",
    )
    p.add_argument(
        "--seeds",
        type=COST_SEEDS,
        default=2,
        help=f"with --cost workers: seeds a method, in {COST_SEEDS} (2)",
    )


def add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        parents=[model_option(), backend_option()],
        help="measure physics and control-loop speed, or what a training or the study engine costs",
        description=BENCH_HELP,
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of Markdown")
    _add_cost_options(p)
    p.set_defaults(run=_cmd_bench, renders=True)
