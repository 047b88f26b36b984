"""The study's typed records: one test-set run, one job (a trained policy and its runs), a run of the
engine, the study.

These are what `jobs` produces and `analysis`, `figures` and `report` consume; dictionaries appear
only at the edge, where results.json is written (`to_dict`) and read (`from_dict`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

from omniq.logs.legs import LegShape
from omniq.logs.measures import PathMeasures
from omniq.task.training import CurvePoint

SCORE_LISTS = ("per_target_spl", "per_target_sct", "per_target_least_s")


@dataclass(frozen=True)
class SetRecord:
    """One policy's run through one test set, and the measures of its logged path (`paths`: None
    where the run was not logged, `--no-log`, or in results written before the measures existed).

    The per-leg scores (`omniq.task.legs`) are empty in results written before they existed; `sct`,
    `spl` and `success` are then None."""

    name: str
    elapsed_s: float
    reached: int
    targets: int
    per_target_s: tuple[float, ...]
    missed: tuple[int, ...]
    appeared_s: tuple[float, ...]
    log: str
    paths: PathMeasures | None = None
    per_target_spl: tuple[float, ...] = ()  # each leg's SPL; 0 where missed
    per_target_sct: tuple[float, ...] = ()  # each leg's SCT; 0 where missed
    per_target_least_s: tuple[float, ...] = ()  # each shown leg's t*
    reached_legs: LegShape | None = None  # the path's totals over the reached legs (None: not logged)
    missed_legs: LegShape | None = None  # and over the missed ones

    @property
    def has_leg_scores(self) -> bool:
        """Whether the record has its per-leg scores (results before them do not)."""
        return len(self.per_target_sct) == self.targets

    @property
    def success(self) -> float | None:
        """The share of the set's targets reached within their time limit."""
        return self.reached / self.targets if self.has_leg_scores else None

    @property
    def spl(self) -> float | None:
        """Mean SPL over the set's legs (a missed target counts 0)."""
        return sum(self.per_target_spl) / self.targets if self.has_leg_scores else None

    @property
    def sct(self) -> float | None:
        """Mean SCT over the set's legs (a missed target counts 0)."""
        return sum(self.per_target_sct) / self.targets if self.has_leg_scores else None

    @classmethod
    def from_dict(cls, data: dict) -> SetRecord:
        """Inverse of `to_dict`."""
        derived = ("smoothness", "success", "spl", "sct")  # older measures, gone; the scores, derived
        values = {k: v for k, v in data.items() if k not in derived}
        for name in ("per_target_s", "missed", "appeared_s", *SCORE_LISTS):
            values[name] = tuple(values.get(name, ()))
        paths = values.get("paths")
        values["paths"] = PathMeasures.from_dict(paths) if paths else None
        for name in ("reached_legs", "missed_legs"):
            values[name] = LegShape(**values[name]) if values.get(name) else None
        return cls(**values)

    def to_dict(self) -> dict:
        """JSON-ready form."""
        data = asdict(self)
        data["paths"] = None if self.paths is None else self.paths.as_dict()
        data.update(success=self.success, spl=self.spl, sct=self.sct)  # for readers of results.json
        return data


@dataclass(frozen=True)
class EpisodeHistory:
    """A training's episodes, one entry each: control steps taken, return, and whether it reached."""

    steps: list[int]
    returns: list[float]
    reached: list[bool]

    def to_dict(self) -> dict[str, list]:
        """JSON-ready form (a job record's "learning_curve": columns "steps", "return", "reached")."""
        return {"steps": list(self.steps), "return": list(self.returns), "reached": list(self.reached)}

    @classmethod
    def from_dict(cls, data: dict) -> EpisodeHistory:
        """Inverse of `to_dict` (a missing column is empty)."""
        return cls(list(data.get("steps", [])), list(data.get("return", [])), list(data.get("reached", [])))


@dataclass(frozen=True)
class TrainingRecord:
    """How one policy was trained."""

    policy: str  # its folder
    episodes: int
    curriculum_episodes: int
    curriculum_sweeps: int
    converged: bool
    training_wall_s: float
    learning_curve: EpisodeHistory  # per episode: steps, return, reached
    greedy_actions: list[int]  # argmax of the Q table per state
    curriculum_policy: str = ""  # the policy as it stood at the end of the curriculum (its folder)
    curriculum_greedy_actions: list[int] = field(default_factory=list)
    curve: list[CurvePoint] = field(
        default_factory=list
    )  # the checkpoints' points (curve.json); empty without

    @classmethod
    def from_dict(cls, data: dict) -> TrainingRecord:
        """Inverse of `asdict`, results.json's form."""
        curve = [CurvePoint(**p) for p in data.get("curve", [])]
        history = EpisodeHistory.from_dict(data.get("learning_curve", {}))
        return cls(**{**data, "curve": curve, "learning_curve": history})

    def to_dict(self) -> dict:
        """JSON-ready form (`from_dict`'s)."""
        return asdict(self) | {"learning_curve": self.learning_curve.to_dict()}


@dataclass(frozen=True)
class JobRecord:
    """One job of the study: a variant and seed, its training (None for the oracle) and its runs."""

    variant: str
    seed: int
    sets: list[SetRecord]
    training: TrainingRecord | None = None
    job_wall_s: float = 0.0
    curriculum_sets: list[SetRecord] = field(default_factory=list)  # the paper's protocol: no continuation
    physics_steps: int = 0  # mj_step calls the job made
    generated_sets: list[SetRecord] = field(default_factory=list)  # the final policy on the generated sets
    long_sets: list[SetRecord] = field(default_factory=list)  # sets with a miss, again at the longer limit
    curriculum_long_sets: list[SetRecord] = field(default_factory=list)  # the same, curriculum only
    batch_size: int = 1  # worlds its training ran beside (omniq.task.batch_training); 1: alone
    backend: str = "c"  # the physics that stepped it: "c" (MuJoCo C) or "warp" (MuJoCo Warp) ...
    device: str = "cpu"  # ... on this device (omniq.sim.backends)

    @classmethod
    def from_dict(cls, data: dict) -> JobRecord:
        """Inverse of `to_dict`."""
        training = data.get("training")
        return cls(
            data["variant"],
            data["seed"],
            [SetRecord.from_dict(s) for s in data["sets"]],
            TrainingRecord.from_dict(training) if training else None,
            data.get("job_wall_s", 0.0),
            [SetRecord.from_dict(s) for s in data.get("curriculum_sets", [])],
            data.get("physics_steps", 0),
            *([SetRecord.from_dict(s) for s in data.get(name, [])] for name in EXTRA_SETS),
            data.get("batch_size", 1),  # records before batches trained alone
            data.get("backend", "c"),  # records before the Warp backend are MuJoCo C's
            data.get("device", "cpu"),
        )

    def to_dict(self) -> dict:
        """JSON-ready form."""
        data = asdict(self)
        data["training"] = None if self.training is None else self.training.to_dict()
        for name in ("sets", "curriculum_sets", *EXTRA_SETS):
            data[name] = [s.to_dict() for s in getattr(self, name)]
        return data


EXTRA_SETS = ("generated_sets", "long_sets", "curriculum_long_sets")


@dataclass(frozen=True)
class FailedJob:
    """A job the engine could not compute, and why (the next run computes it again)."""

    job: str  # what it is: "<label> seed <seed>", or "oracle"
    reason: str


@dataclass
class RunSummary:
    """How a run of the engine went: what it reused and computed, and how close to the bound; for a
    study also every job's totals, wherever and whenever they were computed."""

    engine: str
    workers: int
    worlds: int = 1  # policy jobs a worker trains at once
    jobs: int = 0
    reused: int = 0
    computed: int = 0
    failed: list[FailedJob] = field(default_factory=list)
    physics_steps: int = 0  # steps of the jobs computed in this run
    bare_steps_per_s: float = 0.0  # per worker, all workers measuring at once, at the start
    bare_steps_per_s_end: float = 0.0  # the same measurement once every job has finished
    wall_time_s: float = 0.0  # of the computing (from the first bare measurement's end to the second's start)
    store: str | None = None  # the job store's folder
    physics_steps_all_jobs: int | None = None  # a study's: the steps of all its jobs, reused ones included
    job_wall_s_all_jobs: float | None = None  # and their jobs' wall time
    costs_kept: bool = (
        False  # a re-analysis: the cost fields (COMPUTING_RUN) are the earlier run's that computed
    )

    def _efficiency(self, bare: float) -> float | None:
        if not self.physics_steps or not self.wall_time_s or not bare:
            return None
        return self.physics_steps / (bare * self.workers) / self.wall_time_s

    @property
    def efficiency(self) -> float | None:
        """Physics-bound time / wall time of this run's computing, at the bare rate measured at the
        start (None when nothing was computed)."""
        return self._efficiency(self.bare_steps_per_s)

    @property
    def efficiency_end(self) -> float | None:
        """The same at the bare rate measured at the end: the two bracket a machine whose speed
        drifts during the run (these machines' bare rate moves by 10-30 % within minutes)."""
        return self._efficiency(self.bare_steps_per_s_end)

    def as_dict(self) -> dict:
        """JSON-ready form (results.json's and sweep.json's "engine"): the optional fields where set."""
        efficiency, efficiency_end = self.efficiency, self.efficiency_end
        data = {
            "engine": self.engine,
            "workers": self.workers,
            "worlds": self.worlds,
            "jobs": self.jobs,
            "reused": self.reused,
            "computed": self.computed,
            "failed": [asdict(f) for f in self.failed],
            "physics_steps": self.physics_steps,
            "bare_steps_per_s": round(self.bare_steps_per_s, 1),
            "bare_steps_per_s_end": round(self.bare_steps_per_s_end, 1),
            "wall_time_s": round(self.wall_time_s, 2),
            "efficiency": None if efficiency is None else round(efficiency, 4),
            "efficiency_end": None if efficiency_end is None else round(efficiency_end, 4),
        }
        optional = ("store", "physics_steps_all_jobs", "job_wall_s_all_jobs")
        data |= {k: getattr(self, k) for k in optional if getattr(self, k) is not None}
        return data | ({"costs_kept": True} if self.costs_kept else {})

    def keep_costs(self, earlier: RunSummary) -> None:
        """For a run that computed nothing (every job reused): take the cost fields (`COMPUTING_RUN`:
        physics steps, bare rates, wall time, workers) of `earlier`, the run that computed the jobs,
        and say so (`costs_kept`); the counts (jobs, reused, computed, failed) stay this run's."""
        for name in COMPUTING_RUN:
            setattr(self, name, getattr(earlier, name))
        self.costs_kept = True

    @classmethod
    def from_dict(cls, data: dict) -> RunSummary:
        """Inverse of `as_dict` (the efficiencies are derived; a key older results lack takes its default)."""
        kept = {f.name for f in fields(cls)} - {"failed"}
        values = {k: v for k, v in data.items() if k in kept}
        return cls(**values, failed=[FailedJob(**f) for f in data.get("failed", [])])


COMPUTING_RUN = (
    "engine",
    "workers",
    "worlds",
    "physics_steps",
    "bare_steps_per_s",
    "bare_steps_per_s_end",
    "wall_time_s",
)
"""The fields of a `RunSummary` that say what computing its jobs cost (a re-analysis keeps an earlier run's)."""


@dataclass
class RunTotals:
    """Several runs of the engine summed (a tuning's rounds): what they reused, computed and failed."""

    engine: str
    workers: int
    store: str
    jobs: int = 0
    reused: int = 0
    computed: int = 0
    failed: list[FailedJob] = field(default_factory=list)
    physics_steps: int = 0
    wall_time_s: float = 0.0  # each run's, rounded as its summary writes it, summed
    rounds: int = 0

    def add(self, run: RunSummary) -> None:
        """Count one more run of the engine."""
        self.jobs += run.jobs
        self.reused += run.reused
        self.computed += run.computed
        self.physics_steps += run.physics_steps
        self.failed += run.failed
        self.wall_time_s = round(self.wall_time_s + round(run.wall_time_s, 2), 2)
        self.rounds += 1

    def as_dict(self) -> dict:
        """JSON-ready form (trials.json's "engine")."""
        counts = ("jobs", "reused", "computed", "failed", "physics_steps", "wall_time_s", "rounds")
        data = {k: getattr(self, k) for k in counts}
        data["failed"] = [asdict(f) for f in self.failed]
        return data | {"engine": self.engine, "workers": self.workers, "store": self.store}


@dataclass(frozen=True)
class StudyRecord:
    """Every job of a study and the oracle's runs, with the study's configuration."""

    config: dict
    wall_time_s: float
    runs: list[JobRecord]
    oracle: JobRecord
    variant_order: list[str] = field(default_factory=list)
    engine: RunSummary | None = None  # how it ran (None: not recorded)

    def by_variant(self) -> dict[str, list[JobRecord]]:
        """The runs grouped by variant, in the study's variant order, seeds ascending."""
        groups: dict[str, list[JobRecord]] = {name: [] for name in self.variant_order}
        for run in sorted(self.runs, key=lambda r: r.seed):
            groups.setdefault(run.variant, []).append(run)
        return {name: runs for name, runs in groups.items() if runs}

    @property
    def set_names(self) -> list[str]:
        """The test sets every job ran, in order."""
        return [s.name for s in self.oracle.sets]

    @classmethod
    def from_dict(cls, data: dict) -> StudyRecord:
        """Inverse of `to_dict`."""
        return cls(
            data["config"],
            data["wall_time_s"],
            [JobRecord.from_dict(r) for r in data["runs"]],
            JobRecord.from_dict(data["oracle"]),
            list(data.get("variant_order", [])),
            RunSummary.from_dict(data["engine"]) if data.get("engine") else None,
        )

    def to_dict(self) -> dict:
        """JSON-ready form."""
        data = asdict(self)
        data["runs"] = [r.to_dict() for r in self.runs]
        data["oracle"] = self.oracle.to_dict()
        data["engine"] = {} if self.engine is None else self.engine.as_dict()
        return data
