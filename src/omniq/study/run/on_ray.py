"""The Ray engine's executor: the same jobs as Ray tasks, on a private local instance or a cluster."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

from omniq.errors import OmniqError
from omniq.sim.steprate import bare_step_rate
from omniq.study.run.batches import Batch, compute_batch
from omniq.study.run.execute import Outcome
from omniq.study.run.executor import Executor
from omniq.study.run.local_pool import THREAD_LIMITS
from omniq.study.run.ray_address import RAY_LOGS
from omniq.study.run.store import JobStore


@contextlib.contextmanager
def on_ray(store: JobStore, workers: int, address: str | None) -> Iterator[Executor]:
    """Ray tasks of one CPU each (the scheduler keeps at most `workers` in flight); without
    `address` a private local instance, whatever RAY_ADDRESS or an earlier `ray start` says."""
    import ray

    runtime_env = {"env_vars": dict(THREAD_LIMITS)}
    quiet = {"runtime_env": runtime_env, "log_to_driver": False, "logging_level": logging.ERROR}
    try:  # Ray's own lines go to its log folder, not the terminal
        if address:
            ray.init(address=address, **quiet)
        else:
            os.environ.pop("RAY_ADDRESS", None)
            ray.init(address="local", num_cpus=workers, include_dashboard=False, **quiet)
    except Exception as exc:  # noqa: BLE001 - ConnectionError, AuthenticationError, RuntimeError, ...
        ray.shutdown()
        where = f"the Ray cluster at --address {address}" if address else "a private local Ray instance"
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:240]
        if address and address.strip() == "auto" and isinstance(exc, ConnectionError):
            reason = "no Ray cluster runs on this machine (`ray start --head` starts one; without --address omniq starts its own)"
        raise OmniqError(f"cannot use {where}: {reason} (Ray's logs: {RAY_LOGS})") from None
    try:
        rate_task = ray.remote(num_cpus=1)(bare_step_rate)
        task = ray.remote(num_cpus=1, max_retries=0)(compute_batch)
        pending: dict = {}

        def measure(model: str | None, seconds: float) -> float:
            rates = ray.get([rate_task.remote(model, seconds) for _ in range(workers)])
            return sum(rates) / len(rates)

        def submit(batch: Batch) -> None:
            pending[task.remote(batch, str(store.root))] = batch

        def wait_one() -> tuple[Batch, list[Outcome]]:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            return pending.pop(ref), ray.get(ref)

        yield Executor(measure, submit, wait_one)
    finally:
        ray.shutdown()
