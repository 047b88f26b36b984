"""Env steps/s of the native vector env (`omniq.gym.OmniqVectorEnv`) against Gymnasium's vectorisers.

Makes `omniq/TargetReaching-v1` with ``gymnasium.make_vec(..., vectorization_mode=MODE)`` for each
mode asked for (``vector_entry_point``: the native one, one batched physics call per control
period, on the process's cores; ``vector_entry_point:K``: the same on K threads; ``sync``: N single
envs one after another in this process; ``async``: N single envs in N worker processes), resets it
(seed 0), takes `--warmup` steps, then times `--steps` steps of uniform random actions (the same
for every mode, autoresets included). The modes take turns for `--rounds` rounds, so a change of
the machine's load spreads over all of them. Prints one JSON line per run: env steps/s (num_envs x
steps / wall time), env steps per CPU second (this process's and the async workers' CPU time: what
a loaded machine distorts least), the load average before and after, and for the in-process modes
MuJoCo's share of the process's CPU time (thread CPU time inside the rollouts of
`omniq.sim.stepping`). Each env step is 125 physics steps (0.5 s at 4 ms): the physics is the floor.

    PYTHONPATH=src python experiments/vector_env_cost.py [--envs 16] [--steps 60] [--rounds 2]
        [--modes vector_entry_point,vector_entry_point:1,async,sync]
"""

import argparse
import json
import os
import time

import gymnasium
import numpy as np

import omniq.gym
from omniq.sim.stepping import Rollout


def _cpu_seconds(envs) -> float:
    """CPU time of this process and of the vector env's worker processes (async), so far."""
    total = time.process_time()
    for process in getattr(envs, "processes", ()):
        with open(f"/proc/{process.pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()  # from the state on: utime, stime at 11, 12
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def measure(mode: str, num_envs: int, warmup: int, steps: int, seed: int = 0) -> dict:
    """One run of `mode` (``vector_entry_point:K``: the native env on K threads): env steps/s over
    `steps` steps of random actions after `warmup` steps."""
    mode, _, threads = mode.partition(":")
    options = {"threads": int(threads)} if threads else {}
    envs = gymnasium.make_vec(omniq.gym.REACHING_ID, num_envs=num_envs, vectorization_mode=mode, **options)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (warmup + steps, num_envs, 3)).astype(np.float32)
    try:
        envs.reset(seed=seed)
        for batch in actions[:warmup]:
            envs.step(batch)
        load = os.getloadavg()[0]
        inside, start, cpu, own = (
            Rollout.cpu_seconds,
            time.perf_counter(),
            _cpu_seconds(envs),
            time.process_time(),
        )
        for batch in actions[warmup:]:
            envs.step(batch)
        wall, cpu, own = time.perf_counter() - start, _cpu_seconds(envs) - cpu, time.process_time() - own
        inside = Rollout.cpu_seconds - inside  # MuJoCo's rollouts in this process (its counter)
    finally:
        envs.close()
    run = {
        "mode": mode,
        "threads": getattr(envs, "threads", None),
        "num_envs": num_envs,
        "env_steps": num_envs * steps,
        "env_steps_per_s": round(num_envs * steps / wall, 1),
        "env_steps_per_cpu_s": round(num_envs * steps / cpu, 1),
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        "load_before": round(load, 2),
        "load_after": round(os.getloadavg()[0], 2),
    }
    if mode != "async":  # the physics runs in this process: its share of the CPU time
        run["mujoco_share"] = round(inside / own, 3)
    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--modes", default="vector_entry_point,vector_entry_point:1,async,sync")
    args = parser.parse_args()
    if min(args.envs, args.steps, args.rounds) < 1 or args.warmup < 0:
        parser.error("--envs, --steps and --rounds must be at least 1, --warmup at least 0")
    print(json.dumps({"cpus": os.cpu_count(), "load_average": os.getloadavg()}))
    for _ in range(args.rounds):
        for mode in args.modes.split(","):
            print(json.dumps(measure(mode, args.envs, args.warmup, args.steps)), flush=True)


if __name__ == "__main__":
    main()
