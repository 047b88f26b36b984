"""Ray's cost to omniq's engine on this machine: start-up of a private local instance, and the
per-task overhead of an empty task (what a job pays beyond its own work).

Run: python experiments/ray_overhead.py   (needs the ray extra: pip install -e ".[ray]")
"""

import os
import time

import ray


def noop(x: int) -> int:
    return x


def main(tasks: int = 200) -> None:
    os.environ.pop("RAY_ADDRESS", None)
    start = time.perf_counter()
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(noop)
    ray.get(remote.remote(0))  # the first task starts the workers
    started = time.perf_counter() - start
    begin = time.perf_counter()
    ray.get([remote.remote(k) for k in range(tasks)])
    batch = (time.perf_counter() - begin) / tasks
    begin = time.perf_counter()
    for k in range(tasks // 4):
        ray.get(remote.remote(k))
    serial = (time.perf_counter() - begin) / (tasks // 4)
    ray.shutdown()
    print(f"start-up to the first finished task: {started:.2f} s")
    print(f"per empty task, {tasks} in flight on 2 CPUs: {batch * 1e3:.2f} ms")
    print(f"per empty task, one at a time (submit, wait, get): {serial * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
