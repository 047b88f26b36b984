"""What a training run is and what it leaves: `TrainingConfig`, the `TrainingResult` with its
`EpisodeRecord`s, and the policy folder (`save_policy`, `load_policy`, `Policy`). The run itself,
the paper's curriculum and the continuation, is `omniq.task.trainer.train`.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from omniq.errors import ConfigError, OmniqError
from omniq.files import OutputKind, atomic_dir, atomic_path, check_format_version, write_text
from omniq.inputs import BUDGET_STEPS, SEED, check_instance, check_model, json_number, read_fields, read_json
from omniq.learning.actions import DEFAULT_ACTIONS, action_set
from omniq.learning.agents import (
    Agent,
    Blend,
    Method,
    QLearningConfig,
    decision_names,
    greedy_table,
    make_agent,
    parse_enum,
)
from omniq.learning.config import MAX_EPISODES
from omniq.learning.fuzzy import FuzzyPartition, crisp_grid
from omniq.provenance import provenance
from omniq.sim.backends import backend_record
from omniq.task.env import TaskConfig

Q_FILE = "q_table.npz"  # the tabular learners' Q table (key "q")
TILE_FILE = "tile_weights.npz"  # the tile-coded learner's weights (key "weights")
META_FILE = "policy.json"
CURVE_FILE = "curve.json"  # the checkpoints' learning curve, where training had checkpoints
POLICY_FORMAT_VERSION = 2
"""`format_version` of policy.json; a reader refuses a newer one (older files have none: version 1).
2: the config names its action set (`n_actions`; a version 1 policy has Table IV's six) and the
method may be "tiles" (weights in TILE_FILE)."""
POLICY_OUTPUT = OutputKind(
    "a policy folder", owns=(META_FILE, Q_FILE, TILE_FILE, CURVE_FILE), proof=(META_FILE, Q_FILE, TILE_FILE)
)
"""What `train --out` writes: a folder holding anything else is never replaced."""
_ARRAY_KEYS = {Q_FILE: "q", TILE_FILE: "weights"}  # the array's name inside each file
VALIDATION_SETS = 16  # shipped validation sets a checkpoint may evaluate on (omniq.task.target_sets)


@dataclass(frozen=True)
class TrainingConfig:
    """Every hyperparameter of one training run, in one place."""

    method: Method = Method.FUZZY
    seed: int = 0
    blend: Blend = Blend.FIXED_SPEED
    q: QLearningConfig = field(default_factory=QLearningConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    n_distance: int = 2  # the learner's state grid (the task's goal always uses the paper's 16)
    n_angle: int = 8
    # the learner's distance sets (FuzzyPartition.distance_breakpoints, in robot radii; n_distance of
    # them): None for the paper's (2, 6) on the 2 x 8 grid and crisp_grid's spacing on finer ones
    distance_breakpoints: tuple[float, ...] | None = None
    max_episodes: int = 600  # cap on curriculum episodes
    continuation_episodes: int = 100  # random-target episodes after the curriculum
    model: str | None = None
    n_actions: int = DEFAULT_ACTIONS  # the learner's action set (omniq.learning.actions): 6, 10 or 18
    checkpoint_every: int | None = None  # control steps between checkpoints (omniq.task.checkpoints)
    checkpoint_sets: int = 4  # validation sets (the first of the 16 shipped) each checkpoint runs
    checkpoint_at: tuple[int, ...] | None = None  # or checkpoints at these control steps (increasing)
    checkpoint_first_set: int = 0  # the checkpoints' sets start at this validation set (0-based)
    # a budget of control steps for the whole training (None: the curriculum, then
    # `continuation_episodes`); with one, the continuation fills the budget and its count is ignored
    budget_steps: int | None = None
    # False: no curriculum; the training is the random-target episodes alone (one target per episode,
    # `omniq.task.curriculum.random_target`), explored on the curriculum's schedule from epsilon_start
    curriculum: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.curriculum, bool):
            raise ConfigError(f"curriculum must be true or false, got {self.curriculum!r}")
        object.__setattr__(self, "method", parse_enum(Method, self.method, "method"))
        object.__setattr__(self, "blend", parse_enum(Blend, self.blend, "blend"))
        for name, low in (("max_episodes", 1), ("continuation_episodes", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= MAX_EPISODES:
                raise ConfigError(f"{name} must be a whole number in [{low}, {MAX_EPISODES}], got {value!r}")
        action_set(self.n_actions)  # ConfigError for a count with no action set
        every, sets = self.checkpoint_every, self.checkpoint_sets
        if every is not None and (isinstance(every, bool) or not isinstance(every, int) or every < 1):
            raise ConfigError(f"checkpoint_every must be a positive number of control steps, got {every!r}")
        at = self.checkpoint_at
        if at is not None:
            if every is not None:
                raise ConfigError("checkpoint_at and checkpoint_every exclude each other: give one")
            if not isinstance(at, (list, tuple)) or not at:
                raise ConfigError(f"checkpoint_at must be a non-empty list of control steps, got {at!r}")
            steps = tuple(int(json_number(a, "checkpoint_at", integer=True)) for a in at)
            if steps[0] < 1 or any(b <= a for a, b in zip(steps, steps[1:])):
                raise ConfigError(f"checkpoint_at must be positive and increasing, got {list(steps)}")
            object.__setattr__(self, "checkpoint_at", steps)
        if self.budget_steps is not None:
            BUDGET_STEPS.check(self.budget_steps, "budget_steps")  # the command line's bound
        if isinstance(sets, bool) or not isinstance(sets, int) or not 1 <= sets <= VALIDATION_SETS:
            raise ConfigError(f"checkpoint_sets must be 1..{VALIDATION_SETS}, got {sets!r}")
        first = self.checkpoint_first_set
        if isinstance(first, bool) or not isinstance(first, int) or not 0 <= first <= VALIDATION_SETS - sets:
            raise ConfigError(
                f"checkpoint_first_set must be 0..{VALIDATION_SETS - sets} ({sets} checkpoint sets of "
                f"{VALIDATION_SETS}), got {first!r}"
            )
        SEED.check(self.seed, "seed")
        check_instance(self.task, TaskConfig, "task", "a TaskConfig")
        check_instance(self.q, QLearningConfig, "q", "a QLearningConfig")
        check_model(self.model)
        if self.n_distance < 1 or self.n_angle < 1:
            raise ConfigError("the state grid needs at least one distance and one angle set")
        if self.distance_breakpoints is not None:
            breakpoints = self.distance_breakpoints
            if not isinstance(breakpoints, (list, tuple)) or len(breakpoints) != self.n_distance:
                raise ConfigError(
                    f"distance_breakpoints must be {self.n_distance} numbers (one per distance set), "
                    f"got {breakpoints!r}"
                )
            breakpoints = tuple(float(json_number(b, "distance_breakpoints")) for b in breakpoints)
            object.__setattr__(self, "distance_breakpoints", breakpoints)
            self.partition()  # FuzzyPartition's own checks (increasing, inside D_max)
            if breakpoints == replace(self, distance_breakpoints=None).partition().distance_breakpoints:
                object.__setattr__(self, "distance_breakpoints", None)  # the default, said explicitly

    def partition(self) -> FuzzyPartition:
        """The learner's state partition."""
        if self.distance_breakpoints is not None:
            return FuzzyPartition(distance_breakpoints=self.distance_breakpoints, n_angle=self.n_angle)
        if (self.n_distance, self.n_angle) == (2, 8):
            return FuzzyPartition()
        return crisp_grid(self.n_distance, self.n_angle)

    def agent(self) -> Agent:
        """A fresh learner of this configuration (its parameters at zero)."""
        return make_agent(self.method, self.partition(), self.q, self.blend, self.n_actions)

    @property
    def has_checkpoints(self) -> bool:
        """Whether training measures the greedy policy along the way (`omniq.task.checkpoints`)."""
        return self.checkpoint_every is not None or self.checkpoint_at is not None

    @property
    def parameters_file(self) -> str:
        """The file of the policy folder holding the learner's parameters."""
        return TILE_FILE if self.method is Method.TILES else Q_FILE

    def to_dict(self) -> dict:
        """JSON-ready form (all nested dataclasses expanded, enums as their values)."""
        return {**asdict(self), "method": self.method.value, "blend": self.blend.value}

    @classmethod
    def from_dict(cls, data: dict) -> TrainingConfig:
        """Inverse of `to_dict` (a key left out takes its default), read by `omniq.inputs.Spec`: a key
        that is no field, or a value of the wrong type, is a ConfigError naming it ("config.q.discount
        must be a number, got 'high'"); the values' ranges are the configs' own checks."""
        settings = read_fields(cls, data, "", "config.")
        for key, kind in (("q", QLearningConfig), ("task", TaskConfig)):
            if key in settings:
                settings[key] = kind(**read_fields(kind, settings[key], "", f"config.{key}."))
        return cls(**settings)


@dataclass(frozen=True)
class EpisodeRecord:
    """One training episode, for learning curves."""

    episode: int
    phase: str  # "curriculum" or "continuation"
    state: int  # target's state (curriculum) or -1
    epsilon: float
    steps: int
    elapsed_s: float
    episode_return: float
    reached: bool


@dataclass(frozen=True)
class CurvePoint:
    """One checkpoint: how much experience, and how good the greedy policy was then."""

    control_steps: int
    sim_seconds: float
    episode: int
    score: float  # mean SCT over the validation sets
    success: float  # share of the validation targets reached

    def as_dict(self) -> dict:
        """JSON-ready form (one entry of CURVE_FILE, `omniq.task.checkpoints`)."""
        return asdict(self)


@dataclass
class TrainingResult:
    """A trained policy and how it came to be."""

    config: TrainingConfig
    q: np.ndarray
    history: list[EpisodeRecord]
    sweeps: int
    converged: bool  # a sweep reached every target on the first try
    wall_time_s: float
    curriculum_q: np.ndarray | None = None  # the Q table at the end of the curriculum
    curve: list[CurvePoint] | None = None  # the checkpoints' points (omniq.task.checkpoints), if it had any
    checkpoint_steps: int = 0  # physics steps the checkpoints took (not training's)
    physics_steps: int | None = None  # the training's own and its checkpoints' (where counted: batches)

    def curriculum_only(self) -> TrainingResult:
        """The policy as it stood at the end of the curriculum (the paper's protocol): what training
        with `continuation_episodes=0` (with a budget: a budget of the curriculum's own control steps)
        gives, since the continuation comes after the curriculum."""
        if self.curriculum_q is None:
            raise OmniqError("this training result holds no end-of-curriculum Q table")
        history = [h for h in self.history if h.phase == "curriculum"]
        config = replace(self.config, continuation_episodes=0)
        if config.budget_steps is not None:  # a budget of the curriculum's own steps leaves no continuation
            # (none without a curriculum: no episodes at all, the table at zero)
            config = replace(config, budget_steps=sum(h.steps for h in history) or None)
        curve = None if self.curve is None else [p for p in self.curve if p.episode < len(history)]
        return TrainingResult(
            config, self.curriculum_q, history, self.sweeps, self.converged, self.wall_time_s, None, curve
        )

    @property
    def episodes(self) -> int:
        return len(self.history)

    def greedy_actions(self) -> list[int]:
        """The greedy action per state of the learner's partition (at cell centres for tiles)."""
        agent = self.config.agent()
        agent.q[:] = self.q
        return np.argmax(agent.state_table(), axis=1).tolist()


def training_metadata(config: TrainingConfig) -> dict[str, object]:
    """What a log or a policy file says about how it was trained."""
    return {
        "method": config.method.value,
        "seed": config.seed,
        "blend": config.blend.value,
        "config": config.to_dict(),
        "faults": config.task.faults.to_dict(),  # trained under (evaluation logs: evaluated under)
        **provenance(),
        **backend_record(),  # MuJoCo Warp, where it trained on it
        **decision_names(config.partition(), config.n_actions),
        "state_vector": "tiles" if config.method is Method.TILES else "memberships",  # /state's memberships
    }


def save_policy(result: TrainingResult, out_dir: str | Path) -> Path:
    """Write the learner's parameters (.npz, no pickle: `TrainingConfig.parameters_file`), its
    metadata (JSON) and, with checkpoints, the learning curve (CURVE_FILE) into `out_dir` as one set:
    they go into a temporary folder that replaces `out_dir` in one step (an existing `out_dir` only if
    omniq wrote it), so a Q table never sits beside another training's policy.json."""
    out = Path(out_dir)
    meta = {
        "format_version": POLICY_FORMAT_VERSION,
        **training_metadata(result.config),
        "episodes": result.episodes,
        "curriculum_sweeps": result.sweeps,
        "converged": result.converged,
        "wall_time_s": result.wall_time_s,
        "history": [asdict(h) for h in result.history],
    }
    if result.curve is not None:
        meta["checkpoint_physics_steps"] = result.checkpoint_steps
    name = result.config.parameters_file
    with atomic_dir(out, POLICY_OUTPUT) as work:
        with atomic_path(work / name) as tmp_q:
            with open(tmp_q, "wb") as f:
                np.savez(f, **{_ARRAY_KEYS[name]: result.q})
        write_text(work / META_FILE, json.dumps(meta, indent=1))
        if result.curve is not None:
            write_text(work / CURVE_FILE, json.dumps([p.as_dict() for p in result.curve], indent=1))
    return out


@dataclass(frozen=True)
class Policy:
    """A trained policy loaded from disk."""

    config: TrainingConfig
    q: np.ndarray
    metadata: dict

    def agent(self, blend: Blend | str | None = None, method: Method | str | None = None) -> Agent:
        """The learner holding this Q table, optionally with another blend or executed by another
        method's rule ("fuzzy" blends the active states' greedy actions, "conventional" takes the dominant's)."""
        config = self.config if blend is None else replace(self.config, blend=blend)
        if method is not None:
            config = replace(config, method=Method(method))
        agent = config.agent()
        agent.q[:] = self.q
        return agent

    def greedy_names(self) -> list[str]:
        """The greedy action name per state of its partition (FIN for S1), as in Tables V and VI."""
        agent = self.agent()
        return greedy_table(agent.state_table(), agent.actions.names)


def load_policy(policy_dir: str | Path) -> Policy:
    """Read a policy written by `save_policy`; OmniqError if it is missing or malformed."""
    folder = Path(policy_dir)
    meta_path = folder / META_FILE
    if not meta_path.is_file():
        raise OmniqError(f"policy file not found: {meta_path}")
    meta = read_json(meta_path, "policy file")
    try:
        check_format_version(meta, POLICY_FORMAT_VERSION, meta_path)
        config = TrainingConfig.from_dict(meta["config"])
    except OmniqError as exc:  # a field named by the config's own checks
        message = str(exc)
        raise OmniqError(message if str(meta_path) in message else f"{meta_path}: {message}") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise OmniqError(f"cannot read policy in {folder}: {exc}") from exc
    q_path = folder / config.parameters_file
    if not q_path.is_file():
        raise OmniqError(f"policy file not found: {q_path}")
    try:
        with np.load(q_path, allow_pickle=False) as archive:
            raw = archive[_ARRAY_KEYS[config.parameters_file]]
    except (ValueError, KeyError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise OmniqError(f"cannot read policy in {folder}: {exc}") from exc
    if raw.dtype.kind not in "iuf":  # a complex table would lose its imaginary part unnoticed
        raise OmniqError(f"{q_path}: Q table must hold real numbers, got {raw.dtype}")
    q = np.array(raw, dtype=float)
    expected = config.agent().parameter_shape()
    if q.shape != expected:
        raise OmniqError(f"{q_path}: Q table has shape {q.shape}, expected {expected}")
    if not np.isfinite(q).all():
        raise OmniqError(
            f"{q_path}: Q table holds {int(np.sum(~np.isfinite(q)))} non-finite values (NaN or inf)"
        )
    return Policy(config, q, meta)
