"""What trainings cost (`omniq bench --cost budget|curve|batch`), read from the counters the code keeps:
`OmniPhysics.steps_taken` (physics steps), `Rollout.cpu_seconds` (thread CPU time inside MuJoCo's
rollouts) and `Checkpoints.seconds_taken` (wall time of the checkpoints' evaluations).

- budget: one budgeted training with checkpoints (default crisp Q-learning on the 256-state 8 x 32
  grid, 5,000 control steps, a checkpoint every 1,000 on 4 validation sets), its training and its
  checkpoints apart, and the resolution study (`omniq reproduce --variants resolution`: 5 variants x
  `seeds` jobs of `study_budget` control steps) extrapolated from it. On a loaded machine the wall
  rate says little: `physics_steps_per_cpu_s` (this process's CPU time) is what a free core does.
- curve: the default trainings of each learner (the learning-curve runs and the baselines), and fuzzy
  with checkpoints, whose physics steps are counted apart from training's.
- batch: MuJoCo's share of a training's thread CPU time, K seeds trained one after another (`train`)
  against the same K as one batch (`train_batch`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace

from omniq.sim.physics import OmniPhysics
from omniq.sim.stepping import Rollout
from omniq.task.batch_training import train_batch
from omniq.task.checkpoints import Checkpoints
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig

EVALUATION_STEPS = 2 * 4 * 7 * 14.0 / 0.004  # a job's two runs through the 4 test sets, 14 s a target
RESOLUTION_VARIANTS = 5


@dataclass(frozen=True)
class BudgetCost:
    """One budgeted training's cost and the resolution study's, extrapolated from it."""

    training: str
    control_steps: int
    episodes: int
    curriculum_episodes: int
    training_physics_steps: int
    checkpoints: int
    checkpoint_physics_steps: int
    wall_s: float
    checkpoint_wall_s: float
    cpu_s: float
    training_physics_steps_per_s: int
    study_physics_steps_per_job: int
    study_physics_steps: int
    physics_steps_per_cpu_s: int
    study_hours_on_workers_at_this_rate: float
    study_hours_on_free_cores: float

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return asdict(self)


def budget_cost(
    config: TrainingConfig,
    *,
    study_budget: int = 200_000,
    study_every: int = 10_000,
    seeds: int = 5,
    workers: int = 2,
) -> BudgetCost:
    """Train `config` (a budget and checkpoints) and time it; extrapolate the resolution study."""
    if config.budget_steps is None or config.checkpoint_every is None:
        raise ValueError("budget_cost needs a training with budget_steps and checkpoint_every")
    before, spent = OmniPhysics.steps_taken, Checkpoints.seconds_taken
    start, cpu = time.perf_counter(), time.process_time()
    result = train(config)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    physics, spent = OmniPhysics.steps_taken - before, Checkpoints.seconds_taken - spent
    training_steps = physics - result.checkpoint_steps
    rate = training_steps / max(wall - spent, 1e-9)  # physics steps per second of training
    points = len(result.curve or [])
    per_checkpoint = result.checkpoint_steps / max(points, 1) * 4 / config.checkpoint_sets  # at 4 sets
    job = study_budget * training_steps / config.budget_steps
    job += study_budget // study_every * per_checkpoint + EVALUATION_STEPS
    study = RESOLUTION_VARIANTS * seeds * job
    per_cpu_s = physics / max(cpu, 1e-9)
    return BudgetCost(
        f"{config.method} {config.n_distance}x{config.n_angle} seed {config.seed}",
        sum(h.steps for h in result.history),
        result.episodes,
        sum(h.phase == "curriculum" for h in result.history),
        training_steps,
        points,
        result.checkpoint_steps,
        round(wall, 1),
        round(spent, 1),
        round(cpu, 1),
        round(rate),
        round(job),
        round(study),
        round(per_cpu_s),
        round(study / (rate * workers) / 3600, 2),
        round(study / (per_cpu_s * workers) / 3600, 2),
    )


@dataclass(frozen=True)
class MujocoShare:
    """One training run's physics steps, its rate over its thread CPU time, MuJoCo's own rate inside it
    and MuJoCo's share of that time."""

    run: str
    physics_steps: int
    steps_per_s: int
    mujoco_steps_per_s: int
    mujoco_share: float

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return asdict(self)


def mujoco_share(label: str, work: Callable[[], object]) -> MujocoShare:
    """Run `work` on this thread and split its thread CPU time into MuJoCo's rollouts and the rest."""
    steps, inside, start = OmniPhysics.steps_taken, Rollout.cpu_seconds, time.thread_time()
    work()
    cpu, inside = time.thread_time() - start, Rollout.cpu_seconds - inside
    steps = OmniPhysics.steps_taken - steps
    return MujocoShare(
        label,
        steps,
        round(steps / max(cpu, 1e-9)),
        round(steps / max(inside, 1e-9)),
        round(inside / max(cpu, 1e-9), 3),
    )


def batch_cost(base: TrainingConfig, sizes: Sequence[int], first_seed: int = 3) -> list[MujocoShare]:
    """For each K in `sizes`: K seeds of `base` (from `first_seed`) trained one by one, then as one batch."""
    shares = []
    for k in sizes:
        configs = [replace(base, seed=first_seed + i) for i in range(k)]
        shares.append(mujoco_share(f"train, {k} seeds one by one", lambda c=configs: [train(x) for x in c]))
        shares.append(mujoco_share(f"train_batch, {k} worlds", lambda c=configs: train_batch(c)))
    return shares


CURVE_RUNS = {
    "conventional (6 actions)": TrainingConfig(method="conventional"),
    "conventional, --actions 10": TrainingConfig(method="conventional", n_actions=10),
    "tiles": TrainingConfig(method="tiles"),
    "fuzzy": TrainingConfig(method="fuzzy"),
}
"""The default trainings (the paper's curriculum, capped at 600 episodes, then 100 continuation)."""


@dataclass(frozen=True)
class TrainingCost:
    """One training's control steps, physics steps (the checkpoints' apart) and wall time."""

    run: str
    episodes: int
    control_steps: int
    training_physics_steps: int
    checkpoints: int
    checkpoint_physics_steps: int
    wall_s: float
    last_point: dict[str, float] | None  # the learning curve's last point (None: no checkpoints)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return asdict(self)


def training_cost(label: str, config: TrainingConfig) -> TrainingCost:
    """Train `config` once and count what it took."""
    before, start = OmniPhysics.steps_taken, time.perf_counter()
    result = train(config)
    wall = time.perf_counter() - start
    curve = result.curve or []
    return TrainingCost(
        label,
        result.episodes,
        sum(h.steps for h in result.history),
        OmniPhysics.steps_taken - before - result.checkpoint_steps,
        len(curve),
        result.checkpoint_steps,
        round(wall, 1),
        curve[-1].as_dict() if curve else None,
    )


def curve_cost(every: int = 2000, sets: int = 4, seed: int = 1) -> list[TrainingCost]:
    """What the learning-curve runs and the baselines cost: each of `CURVE_RUNS`, then fuzzy with a
    checkpoint every `every` control steps on `sets` validation sets."""
    runs = dict(CURVE_RUNS)
    runs[f"fuzzy, --checkpoint-every {every} ({sets} sets)"] = TrainingConfig(
        method="fuzzy", checkpoint_every=every, checkpoint_sets=sets
    )
    return [training_cost(name, replace(config, seed=seed)) for name, config in runs.items()]
