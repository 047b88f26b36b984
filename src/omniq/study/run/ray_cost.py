"""What Ray costs the engine on this machine (`omniq bench --cost ray`, the `ray` extra): the start-up of
a private local instance to its first finished task, and the overhead of an empty task, many in flight
and one at a time (what a job pays beyond its own work)."""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass

from omniq.errors import ConfigError


@dataclass(frozen=True)
class RayCost:
    """Ray's start-up and per-task overhead, in seconds and milliseconds."""

    cpus: int
    tasks: int
    start_up_s: float  # ray.init of a private local instance to the first finished task
    per_task_in_flight_ms: float  # `tasks` empty tasks submitted at once
    per_task_one_at_a_time_ms: float  # submit, wait, get, a quarter as many

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return asdict(self)


def _noop(x: int) -> int:
    return x


def ray_cost(tasks: int = 200, cpus: int = 2) -> RayCost:
    """Start a private local Ray instance of `cpus` CPUs (whatever RAY_ADDRESS says) and time empty tasks."""
    try:
        import ray
    except ImportError:
        raise ConfigError('--cost ray needs Ray: pip install -e ".[ray]"') from None
    os.environ.pop("RAY_ADDRESS", None)
    start = time.perf_counter()
    ray.init(address="local", num_cpus=cpus, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(_noop)
        ray.get(remote.remote(0))  # the first task starts the workers
        started = time.perf_counter() - start
        begin = time.perf_counter()
        ray.get([remote.remote(k) for k in range(tasks)])
        batch = (time.perf_counter() - begin) / tasks
        serial_tasks = max(tasks // 4, 1)
        begin = time.perf_counter()
        for k in range(serial_tasks):
            ray.get(remote.remote(k))
        serial = (time.perf_counter() - begin) / serial_tasks
    finally:
        ray.shutdown()
    return RayCost(cpus, tasks, round(started, 2), round(batch * 1e3, 2), round(serial * 1e3, 2))
