"""What one budget of experience costs: one budgeted training with checkpoints (default: crisp
Q-learning on the 256-state 8 x 32 grid, 5,000 control steps, a checkpoint every 1,000 on 4
validation sets), its training and checkpoints apart, and the resolution study extrapolated from it
(`omniq reproduce --variants resolution`: 5 variants x --seeds jobs of --study-budget steps each,
README: Learning curves and baselines).

Run: python experiments/budget_cost.py [--budget N] [--every K] [--sets S] [--grid D A] [--method M]
     [--study-budget N] [--study-every K] [--seeds S] [--workers W]   (a minute or two on a free core)

On a loaded machine the wall-clock rate says little: `physics_steps_per_cpu_s` (CPU time of this
process) gives what a free core would do, and the study's hours on free cores follow from it.
"""

import argparse
import json
import time

from omniq.sim.physics import OmniPhysics
from omniq.task import checkpoints
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig

EVALUATION_STEPS = 2 * 4 * 7 * 14.0 / 0.004  # a job's two runs through the 4 test sets, 14 s a target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=5000, help="control steps of the measured training")
    parser.add_argument("--every", type=int, default=1000, help="control steps between its checkpoints")
    parser.add_argument("--sets", type=int, default=4, help="validation sets per checkpoint")
    parser.add_argument("--grid", type=int, nargs=2, default=(8, 32), metavar=("D", "A"))
    parser.add_argument("--method", default="conventional")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--study-budget", type=int, default=200_000, help="the study's --budget-steps")
    parser.add_argument("--study-every", type=int, default=10_000, help="the study's --checkpoint-every")
    parser.add_argument("--seeds", type=int, default=5, help="the study's --seeds (5 variants each)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    spent = [0.0]
    measure = checkpoints.Checkpoints.measure

    def timed(self, *a, **k):  # the checkpoints' wall time, apart from training's
        start = time.perf_counter()
        try:
            return measure(self, *a, **k)
        finally:
            spent[0] += time.perf_counter() - start

    checkpoints.Checkpoints.measure = timed
    config = TrainingConfig(
        method=args.method,
        seed=args.seed,
        n_distance=args.grid[0],
        n_angle=args.grid[1],
        budget_steps=args.budget,
        checkpoint_every=args.every,
        checkpoint_sets=args.sets,
    )
    before, start, cpu = OmniPhysics.steps_taken, time.perf_counter(), time.process_time()
    result = train(config)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    physics = OmniPhysics.steps_taken - before
    training_steps = physics - result.checkpoint_steps
    rate = training_steps / max(wall - spent[0], 1e-9)  # physics steps per second of training
    per_checkpoint = result.checkpoint_steps / max(len(result.curve), 1) * 4 / args.sets  # at 4 sets
    job = args.study_budget * training_steps / args.budget
    job += args.study_budget // args.study_every * per_checkpoint + EVALUATION_STEPS
    study = 5 * args.seeds * job
    report = {
        "training": f"{args.method} {args.grid[0]}x{args.grid[1]} seed {args.seed}",
        "control_steps": sum(h.steps for h in result.history),
        "episodes": result.episodes,
        "curriculum_episodes": sum(h.phase == "curriculum" for h in result.history),
        "training_physics_steps": training_steps,
        "checkpoints": len(result.curve),
        "checkpoint_physics_steps": result.checkpoint_steps,
        "wall_s": round(wall, 1),
        "checkpoint_wall_s": round(spent[0], 1),
        "cpu_s": round(cpu, 1),
        "training_physics_steps_per_s": round(rate),
        "curve": [(p.control_steps, p.score, p.success) for p in result.curve],
        "study_physics_steps_per_job": round(job),
        "study_physics_steps": round(study),
        "physics_steps_per_cpu_s": round(physics / cpu),  # what a free core gives, whatever the load
        "study_hours_on_workers_at_this_rate": round(study / (rate * args.workers) / 3600, 2),
        "study_hours_on_free_cores": round(study / (physics / cpu * args.workers) / 3600, 2),
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
