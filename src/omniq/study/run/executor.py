"""What an engine gives the scheduler: a way to measure the bare rate, start a job, await one."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from omniq.study.base.jobspec import JobSpec
from omniq.study.run.execute import Outcome


@dataclass(frozen=True)
class Executor:
    """The three things the engine does through local workers or Ray."""

    measure: Callable[[str | None, float], float]  # (model, seconds) -> bare steps/s per worker, all at once
    submit: Callable[[JobSpec], None]  # start one job
    wait_one: Callable[[], tuple[JobSpec, Outcome]]  # the next job to finish, and its outcome
