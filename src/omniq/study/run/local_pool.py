"""The local engine's executor: jobs on spawned worker processes that die with the study.

Each worker watches its parent and exits when it is gone (on Linux also by the kernel's
parent-death signal), and runs with numeric libraries limited to one thread.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue
import threading
import time
from collections.abc import Iterator

from omniq.interrupts import sigint_blocked
from omniq.sim.steprate import bare_step_rate
from omniq.study.run.batches import Batch, compute_batch
from omniq.study.run.execute import Outcome
from omniq.study.run.executor import Executor
from omniq.study.run.store import JobStore

THREAD_LIMITS = {
    name: "1"
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")
}


def _watch_parent(parent: int) -> None:
    """Worker initializer: exit as soon as the study process that started this worker is gone."""
    with contextlib.suppress(OSError, AttributeError):
        import ctypes
        import signal

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: the kernel kills us with the parent
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="omniq-parent-watch").start()


def _compute_item(item: tuple[int, Batch, str]) -> tuple[int, list[Outcome]]:
    index, batch, root = item
    return index, compute_batch(batch, root)


def _bare_rate(item: tuple[str | None, float]) -> float:
    return bare_step_rate(*item)


@contextlib.contextmanager
def thread_limits() -> Iterator[None]:
    """Numeric libraries in the workers started within use one thread each."""
    saved = {name: os.environ.get(name) for name in THREAD_LIMITS}
    os.environ.update(THREAD_LIMITS)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


@contextlib.contextmanager
def in_process(store: JobStore) -> Iterator[Executor]:
    """One worker: every batch computed in this process, one after the other."""
    finished: list[tuple[Batch, list[Outcome]]] = []

    def submit(batch: Batch) -> None:
        finished.append((batch, compute_batch(batch, str(store.root))))

    yield Executor(lambda model, seconds: bare_step_rate(model, seconds), submit, finished.pop)


@contextlib.contextmanager
def local_pool(store: JobStore, workers: int) -> Iterator[Executor]:
    """`workers` spawned processes; the bare rate is measured on all of them at once."""
    context = multiprocessing.get_context("spawn")
    with thread_limits(), sigint_blocked():  # workers never see Ctrl-C: the study stops them
        pool = context.Pool(workers, initializer=_watch_parent, initargs=(os.getpid(),))
    finished: queue.Queue = queue.Queue()
    by_index: list[Batch] = []

    def submit(batch: Batch) -> None:
        by_index.append(batch)
        item = (len(by_index) - 1, batch, str(store.root))
        pool.apply_async(_compute_item, (item,), callback=finished.put, error_callback=finished.put)

    def wait_one() -> tuple[Batch, list[Outcome]]:
        result = finished.get()
        if isinstance(result, BaseException):
            raise result
        index, outcome = result
        return by_index[index], outcome

    def measure(model: str | None, seconds: float) -> float:
        rates = pool.map(_bare_rate, [(model, seconds)] * workers, chunksize=1)
        return sum(rates) / len(rates)

    try:
        yield Executor(measure, submit, wait_one)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
