"""What an engine gives the scheduler: a way to measure the bare rate, start a batch of jobs, await one."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from omniq.study.run.batches import Batch
from omniq.study.run.execute import Outcome


@dataclass(frozen=True)
class Executor:
    """The three things the engine does through local workers or Ray."""

    measure: Callable[[str | None, float], float]  # (model, seconds) -> bare steps/s per worker, all at once
    submit: Callable[[Batch], None]  # start one batch of jobs (`omniq.study.run.batches`)
    wait_one: Callable[[], tuple[Batch, list[Outcome]]]  # the next batch to finish, its jobs' outcomes
