"""What the learning-curve runs and the baselines cost on this machine: one default training of each
(the paper's curriculum, capped at 600 episodes, then 100 continuation episodes), in control steps,
physics steps and seconds, and the same fuzzy training with checkpoints, whose physics steps are
counted apart from training's (README: Learning curves and baselines).

Run: python experiments/curve_cost.py [--every K] [--sets N] [--seed S]   (a few minutes on 2 cores)
"""

import argparse
import time
from dataclasses import replace

from omniq.sim.physics import OmniPhysics
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig

RUNS = {
    "conventional (6 actions)": TrainingConfig(method="conventional"),
    "conventional, --actions 10": TrainingConfig(method="conventional", n_actions=10),
    "tiles": TrainingConfig(method="tiles"),
    "fuzzy": TrainingConfig(method="fuzzy"),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=2000, help="control steps between checkpoints")
    parser.add_argument("--sets", type=int, default=4, help="validation sets per checkpoint")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    runs = dict(RUNS)
    runs[f"fuzzy, --checkpoint-every {args.every} ({args.sets} sets)"] = TrainingConfig(
        method="fuzzy", checkpoint_every=args.every, checkpoint_sets=args.sets
    )
    print("| run | episodes | control steps | training physics steps | checkpoints | their physics steps "
          "| wall s |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, config in runs.items():
        config = replace(config, seed=args.seed)
        before, start = OmniPhysics.steps_taken, time.perf_counter()
        result = train(config)
        wall = time.perf_counter() - start
        steps = OmniPhysics.steps_taken - before - result.checkpoint_steps
        control = sum(h.steps for h in result.history)
        points = len(result.curve) if result.curve is not None else 0
        print(
            f"| {name} | {result.episodes} | {control:,} | {steps:,} | {points} | {result.checkpoint_steps:,} "
            f"| {wall:.1f} |"
        )
        if result.curve:
            last = result.curve[-1].as_dict()
            print(f"|  last point: {last} | | | | | | |")


if __name__ == "__main__":
    main()
