"""What the study engine costs (`omniq bench --cost job|engine|workers`), read from the counters the code
keeps (a job record's physics steps, `Rollout.cpu_seconds`) and from the engine's own `RunSummary`.

- job: where one default policy job's time goes, on this thread: fuzzy, seed 0, the curriculum, 100
  continuation episodes, both protocols through the 4 test sets (MCAP logs unless `log=False`),
  with the bare `mj_step` loop of `omniq.sim.steprate` before and after. bare / in-job mj_step is
  what the robot's own motion costs beyond the bound; in-job mj_step / job is MuJoCo's share.
- engine: the physics-bound efficiency of a small study (6 jobs: conventional, fuzzy and fql, seeds
  0-1, 15 curriculum and 3 continuation episodes, one test set) on `workers` processes, in a fresh store.
- workers: the speed-up from 1 to 2 worker processes on one small study (conventional, fuzzy and fql,
  `seeds` seeds, 60 + 10 episodes, two test sets, and the oracle), measured in one run.

Ray's own overhead (`--cost ray`) is the run room's: `omniq.study.run.ray_cost`.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from omniq.sim.stepping import Rollout
from omniq.sim.steprate import bare_step_rate
from omniq.study.base.jobspec import JobSpec
from omniq.study.design.study import MAIN, StudyConfig
from omniq.study.run.engine import BARE_SECONDS, EngineOptions, run_specs
from omniq.study.run.execute import execute
from omniq.study.run.store import JobStore
from omniq.task.env import TaskConfig
from omniq.task.evaluation import shipped_test_sets
from omniq.task.training import TrainingConfig


@dataclass(frozen=True)
class JobCost:
    """One default policy job: its physics steps and rates, MuJoCo's share, the motion's cost."""

    log: bool
    physics_steps: int
    bare_steps_per_s: int  # the mean of the bare rate before and after the job
    bare_drift: float  # after / before - 1
    in_job_mj_step_steps_per_s: int  # physics steps / the thread CPU time inside MuJoCo's rollouts
    job_steps_per_s: int  # physics steps / the job's thread CPU time
    mj_step_share_of_job: float
    motion_cost: float  # bare / in-job mj_step

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return asdict(self)


def job_cost(log: bool = True, bare_seconds: float = 5.0, spec: JobSpec | None = None) -> JobCost:
    """Run one policy job in this process, its MuJoCo stepping timed apart: the default fuzzy job
    (seed 0), or `spec` (whose own `log` then stands)."""
    before = bare_step_rate(seconds=bare_seconds)
    spec = spec or StudyConfig(seeds=1, variants=MAIN[1:2], log=log).specs()[0]
    with tempfile.TemporaryDirectory() as folder:
        inside, start = Rollout.cpu_seconds, time.thread_time()
        steps = execute(spec, Path(folder)).physics_steps
        cpu, inside = time.thread_time() - start, Rollout.cpu_seconds - inside
    after = bare_step_rate(seconds=bare_seconds)
    bare = (before + after) / 2
    inside, cpu = max(inside, 1e-9), max(cpu, 1e-9)
    return JobCost(
        spec.log,
        steps,
        round(bare),
        round(after / before - 1, 3),
        round(steps / inside),
        round(steps / cpu),
        round(inside / cpu, 3),
        round(bare / (steps / inside), 3),
    )


@dataclass(frozen=True)
class StudyCost:
    """One run of the engine over a small study in a fresh store (`RunSummary`'s numbers)."""

    run: str
    workers: int
    computed: int
    physics_steps: int
    bare_steps_per_s: float
    bare_steps_per_s_end: float
    wall_time_s: float
    efficiency: float | None  # physics steps / (bare steps/s x workers) / wall time, the start's rate
    efficiency_end: float | None  # the same at the end's bare rate
    speedup: float | None = None  # the 1-worker run's wall time / this run's (--cost workers)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return asdict(self)


def study_cost(
    label: str, specs: Sequence[JobSpec], workers: int, bare_seconds: float = BARE_SECONDS
) -> StudyCost:
    """Run `specs` on `workers` processes into a fresh, temporary store (each bare-rate measurement
    `bare_seconds` long, the engine's default)."""
    options = EngineOptions(workers=workers, bare_seconds=bare_seconds)
    with tempfile.TemporaryDirectory() as root:
        _, summary = run_specs(list(specs), JobStore(Path(root) / "store"), options)
    numbers = summary.as_dict()
    shown = ("computed", "physics_steps", "bare_steps_per_s", "bare_steps_per_s_end", "wall_time_s")
    return StudyCost(
        label, workers, *(numbers[k] for k in shown), numbers["efficiency"], numbers["efficiency_end"]
    )


def engine_specs() -> list[JobSpec]:
    """The engine cost's 6 jobs: conventional, fuzzy and fql, seeds 0-1, 15 + 3 episodes, one test set."""
    task, sets = TaskConfig(), tuple(shipped_test_sets()[:1])
    return [
        JobSpec(m, s, task, sets, TrainingConfig(method=m, seed=s, max_episodes=15, continuation_episodes=3))
        for m in ("conventional", "fuzzy", "fql")
        for s in (0, 1)
    ]


def engine_cost(workers: int = 2) -> StudyCost:
    """The physics-bound efficiency of `engine_specs` on `workers` processes."""
    return study_cost(f"6 small jobs on {workers} worker(s)", engine_specs(), workers)


def worker_speedup(seeds: int = 2) -> list[StudyCost]:
    """The same small study (`seeds` seeds of MAIN, 60 + 10 episodes, Test1-2, the oracle) on 1, then on
    2 worker processes; the second run's `speedup` is the first's wall time over its own."""
    config = StudyConfig(seeds=seeds, test_sets=("Test1", "Test2"), max_episodes=60, continuation_episodes=10)
    specs = replace(config, variants=MAIN).specs()
    one = study_cost(f"{len(specs)} jobs on 1 worker", specs, 1)
    two = study_cost(f"{len(specs)} jobs on 2 workers", specs, 2)
    return [replace(one, speedup=1.0), replace(two, speedup=round(one.wall_time_s / two.wall_time_s, 2))]
