"""Main effects and interactions of a two-level factorial on per-seed scores (the factorial resolution
study, issue 36: states x actions x method).

A cell is one combination of the factors' levels (e.g. crisp, 16 states, 6 actions); its data are one
score per seed (the unit is the policy: one trained policy, one score). With each factor at two levels
(low, high; for the method crisp, fuzzy) and every cell present, an effect is a linear contrast
L = sum_j c_j m_j of the cell means m_j:

- a **main effect** of X: the mean of the cells at X's high level minus the mean at its low level
  (c_j = +-1/4 in a 2 x 2 x 2 design), e.g. "states": 256 states minus 16, averaged over actions and
  method; "method": fuzzy minus crisp;
- an **interaction** X x Y: X's effect at Y's high level minus X's effect at Y's low level, each averaged
  over the other factors (c_j = +-1/2), e.g. "states x method": how much more (or less) refining the
  state grid changes the measure under fuzzy than under crisp;
- the three-way X x Y x Z likewise: the X x Y interaction at Z's high level minus at its low one.

Intervals: Welch's t on the contrast, its variance sum_j c_j^2 s_j^2 / n_j with the
Welch-Satterthwaite degrees of freedom (two cells and c = +-1 give the study's two-sample Welch
interval, `omniq.study.analysis.inference.difference_bounds`). Its coverage at the cells' seed counts is
measured beside it (`coverage_at_n`): simulated studies drawn from normal cells with the observed means
and standard deviations, the share of their intervals that contain the contrast of those means.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
REPLICATES = 4000  # simulated studies of the coverage measurement
RNG_SEED = 0

Cell = tuple  # one level of each factor, in the factors' order, e.g. ("crisp", 16, 6)


@dataclass(frozen=True)
class Factor:
    """A factor and its two levels, low first (an effect is high minus low)."""

    name: str
    low: object
    high: object


@dataclass(frozen=True)
class Effect:
    """One main effect or interaction on one measure, with its Welch t interval."""

    name: str  # "states", "method", "states x method", ...
    measure: str
    estimate: float
    low: float
    high: float
    df: float
    seeds: int  # scored seeds over all the cells used
    coverage_at_n: float | None  # measured coverage of the interval at the cells' seed counts

    @property
    def excludes_zero(self) -> bool:
        """Whether the interval lies on one side of 0 (exploratory: not a decision of a family)."""
        return self.low > 0 or self.high < 0

    def to_dict(self) -> dict:
        """JSON-ready form, with `interval` as {"point", "low", "high"} for the findings templates."""
        interval = {"point": self.estimate, "low": self.low, "high": self.high}
        return {**asdict(self), "interval": interval, "excludes_zero": self.excludes_zero}

    @classmethod
    def from_dict(cls, data: Mapping) -> Effect:
        """Inverse of `to_dict`."""
        return cls(**{k: data[k] for k in cls.__dataclass_fields__})


def coefficients(cells: Sequence[Cell], factors: Sequence[Factor], chosen: Sequence[int]) -> np.ndarray:
    """The contrast coefficients c_j of the effect of the factors at indices `chosen` (one: a main
    effect; more: their interaction) over `cells`, a full two-level design over `factors`."""
    sign = np.array([math.prod(1 if cell[i] == factors[i].high else -1 for i in chosen) for cell in cells])
    return sign / 2 ** (len(factors) - len(chosen))


def welch_contrast(
    c: np.ndarray,
    means: np.ndarray,
    variances: np.ndarray,
    counts: np.ndarray,
    confidence: float = CONFIDENCE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(estimate, low, high, df) of sum c_j m_j with Welch-Satterthwaite t, the cells along the last
    axis of `means` and `variances` (the per-seed scores' sample variances; leading axes: replicates)."""
    terms = c**2 * variances / counts
    total = terms.sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        df = total**2 / (terms**2 / (counts - 1)).sum(axis=-1)
    df = np.where(total > 0, df, float(counts.min() - 1))
    estimate = (c * means).sum(axis=-1)
    half = stats.t.ppf(0.5 + confidence / 2, df) * np.sqrt(total)
    return estimate, estimate - half, estimate + half, df


def contrast_coverage(
    c: np.ndarray,
    means: np.ndarray,
    sds: np.ndarray,
    counts: np.ndarray,
    replicates: int = REPLICATES,
    rng: int = RNG_SEED,
) -> float:
    """The share of `replicates` simulated studies (normal cells with these means, standard deviations
    and seed counts) whose Welch interval contains sum c_j mean_j."""
    gen = np.random.default_rng(rng)
    truth = float((c * means).sum())
    sim_means = np.empty((replicates, means.size))
    sim_vars = np.empty((replicates, means.size))
    for j, (m, s, n) in enumerate(zip(means, sds, counts)):
        draws = gen.normal(m, s, size=(replicates, int(n)))
        sim_means[:, j], sim_vars[:, j] = draws.mean(axis=1), draws.var(axis=1, ddof=1)
    _, low, high, _ = welch_contrast(c, sim_means, sim_vars, counts)
    return round(float(np.mean((low <= truth) & (truth <= high))), 4)


def effect_names(factors: Sequence[Factor]) -> list[tuple[str, tuple[int, ...]]]:
    """Every main effect and interaction of `factors`, main effects first: (name, factor indices)."""
    return [
        (" x ".join(factors[i].name for i in chosen), chosen)
        for order in range(1, len(factors) + 1)
        for chosen in itertools.combinations(range(len(factors)), order)
    ]


def factorial_effects(
    scores: Mapping[Cell, Sequence[float]], factors: Sequence[Factor], measure: str
) -> list[Effect]:
    """Every main effect and interaction of `factors` on `measure`, from the per-seed `scores` of each
    cell of the full two-level design (non-finite scores left out). ValueError where a cell is missing
    or has fewer than 2 scored seeds."""
    cells = list(itertools.product(*((f.low, f.high) for f in factors)))
    data = []
    for cell in cells:
        values = np.asarray(scores.get(cell, ()), dtype=float)
        values = values[np.isfinite(values)]
        if values.size < 2:
            raise ValueError(f"cell {cell} has {values.size} scored seed(s) on {measure}: effects need 2")
        data.append(values)
    means = np.array([v.mean() for v in data])
    variances = np.array([v.var(ddof=1) for v in data])
    counts = np.array([v.size for v in data], dtype=float)
    found = []
    for name, chosen in effect_names(factors):
        c = coefficients(cells, factors, chosen)
        estimate, low, high, df = (float(x) for x in welch_contrast(c, means, variances, counts))
        coverage = contrast_coverage(c, means, np.sqrt(variances), counts) if variances.any() else None
        found.append(Effect(name, measure, estimate, low, high, df, int(counts.sum()), coverage))
    return found
