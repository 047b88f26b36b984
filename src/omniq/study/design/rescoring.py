"""The trials a tuning runs beside its sampler's (`omniq.study.design.tuning`): each method's trial at
`QLearningConfig`'s defaults, always scored, and the re-scoring of each method's top trials.

The defaults' trial has the space's hyperparameters at their defaults (so its configuration is
`QLearningConfig()`). The grid sampler runs it first of each method's trials, unless the grid holds
it already; the tpe sampler has it enqueued as each method's first trial (one of its `trials`).

Re-scoring: each method's `RESCORE_TOP` trials with the highest selection score are trained and
scored again on the same validation sets with `RESCORE_SEEDS` seeds no trial used, the spec's
`seeds` onward (seeds N..N+4 for a spec of N seeds); the best is the highest re-score
(`omniq.study.analysis.tuning.best_trials`).
"""

from __future__ import annotations

from collections.abc import Mapping

from omniq.learning.config import QLearningConfig
from omniq.study.design.tuning import RESCORE_SEEDS, RESCORE_TOP, Trial, TuneSpec


def default_values(spec: TuneSpec) -> dict[str, float]:
    """The space's hyperparameters at `QLearningConfig`'s defaults."""
    defaults = QLearningConfig()
    return {name: float(getattr(defaults, name)) for name in spec.space}


def tuning_trials(spec: TuneSpec) -> list[Trial]:
    """The grid sampler's trials: per method (in the spec's order) the defaults' trial, unless the
    grid holds it, then the grid's combinations (`TuneSpec.grid_trials`)."""
    grid = spec.grid_trials()
    trials: list[Trial] = []
    for method in spec.methods:
        own = [t for t in grid if t.method == method]
        default = spec.trial(method, default_values(spec))
        trials += own if any(t.key == default.key for t in own) else [default, *own]
    return trials


def rescore_seeds(spec: TuneSpec) -> range:
    """The re-scoring's seeds: `RESCORE_SEEDS` from the spec's `seeds` on (no trial used them)."""
    return range(spec.seeds, spec.seeds + RESCORE_SEEDS)


def rescore_trial(spec: TuneSpec, method: str, values: Mapping[str, float]) -> Trial:
    """`method` at `values` on the re-scoring seeds."""
    return spec.trial(method, dict(values), rescore_seeds(spec))


def rescore_jobs(spec: TuneSpec, trials_per_method: int) -> int:
    """How many jobs the re-scoring runs at most (each method's top trials x the re-scoring seeds)."""
    return len(spec.methods) * min(RESCORE_TOP, trials_per_method) * RESCORE_SEEDS
