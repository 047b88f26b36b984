"""MuJoCo's share of a training's time, single-world (`train`) against batched (`train_batch`).

Trains K fuzzy seeds (default seeds 3.., a budget of 1,500 control steps each, no logs, no
checkpoints) once with `train`, one after another, and once with `train_batch` in batches of each
size asked for, with MuJoCo's stepping timed in thread CPU time (inside the rollouts of
`omniq.sim.stepping`). Prints one JSON line per run: physics steps, steps/s of the whole training
(thread CPU time), MuJoCo's own rate inside it and its share of the training:

    PYTHONPATH=src python experiments/batch_cost.py [--budget 1500] [--worlds 1,4,8] [--method fuzzy]
"""

import argparse
import json
import time
from dataclasses import replace
from types import SimpleNamespace

from mujoco import _rollout

import omniq.sim.stepping as stepping_module
from omniq.sim.physics import OmniPhysics
from omniq.task.batch_training import train_batch
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig


class _Clock:
    seconds = 0.0


class _TimedRunner:
    """`mujoco._rollout.Rollout` with its `rollout` timed."""

    def __init__(self, nthread: int) -> None:
        self._runner = _rollout.Rollout(nthread=nthread)

    def rollout(self, *args) -> None:
        start = time.thread_time()
        self._runner.rollout(*args)
        _Clock.seconds += time.thread_time() - start


def _timed(label: str, run) -> dict:
    _Clock.seconds = 0.0
    steps, start = OmniPhysics.steps_taken, time.thread_time()
    run()
    cpu, steps = time.thread_time() - start, OmniPhysics.steps_taken - steps
    return {
        "run": label,
        "physics_steps": steps,
        "steps_per_s": round(steps / cpu),
        "mujoco_steps_per_s": round(steps / _Clock.seconds),
        "mujoco_share": round(_Clock.seconds / cpu, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=1500)
    parser.add_argument("--worlds", default="1,4,8")
    parser.add_argument("--method", default="fuzzy")
    args = parser.parse_args()
    sizes = [int(k) for k in args.worlds.split(",")]
    stepping_module._rollout = SimpleNamespace(Rollout=_TimedRunner)
    base = TrainingConfig(method=args.method, budget_steps=args.budget)
    for k in sizes:
        configs = [replace(base, seed=3 + i) for i in range(k)]
        print(
            json.dumps(
                _timed(f"train, {k} seeds one by one", lambda configs=configs: [train(c) for c in configs])
            )
        )
        print(json.dumps(_timed(f"train_batch, {k} worlds", lambda configs=configs: train_batch(configs))))


if __name__ == "__main__":
    main()
