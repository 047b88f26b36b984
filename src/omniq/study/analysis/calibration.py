"""How well the study's comparisons hold their level at a given seed count, measured on a study's
own per-seed scores.

`calibrate(x, y, n_x, n_y)` simulates many studies of n_x and n_y seeds from two methods' per-seed
scores and runs `omniq.study.analysis.inference`'s procedures on each:

- **size**: the share of simulated studies in which the permutation test rejects at `ALPHA` a null
  that is true by construction: both methods' seeds pooled and each simulated study's two groups
  drawn from the pool (relabelled), so that they come from one distribution;
- **coverage**: the share in which the 95 % interval of the ratio of means (and apart, of the
  difference) contains the value of the distributions the studies were drawn from.

`model` says how a simulated seed is drawn: "empirical" resamples the observed seeds (with
replacement), "normal" draws from a normal distribution with each group's mean and standard
deviation. The replicates are computed at once (the permutation test batched over them); with
Monte Carlo relabellings the calibration uses `resamples` of them (499 by default: a Monte Carlo
p-value (k + 1) / (R + 1) is valid at every R, so its size does not depend on R beyond its
granularity), the analysis `inference.RESAMPLES`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniq.study.analysis import inference as inf
from omniq.study.analysis.results import RatioInference

MODELS = ("empirical", "normal")
REPLICATES = 4000
CALIBRATION_RESAMPLES = 499
RNG_SEED = 0


@dataclass(frozen=True)
class Calibration:
    """The measured size of the test and coverage of the intervals at n_x and n_y seeds."""

    n_x: int
    n_y: int
    size: float  # share of rejections at ALPHA of a true null
    coverage: float  # of the ratio of means' interval
    difference_coverage: float  # of the difference of means' interval
    replicates: int
    model: str

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return dict(vars(self))


def _draws(values: np.ndarray, shape: tuple[int, int], model: str, gen: np.random.Generator) -> np.ndarray:
    if model == "empirical":
        return gen.choice(values, size=shape, replace=True)
    return gen.normal(values.mean(), values.std(ddof=1), size=shape)


def calibrate(
    x: np.ndarray,
    y: np.ndarray,
    n_x: int,
    n_y: int | None = None,
    *,
    replicates: int = REPLICATES,
    model: str = "empirical",
    resamples: int = CALIBRATION_RESAMPLES,
    rng: int = RNG_SEED,
) -> Calibration:
    """Size and coverage of the study's procedures at `n_x` and `n_y` (default `n_x`) seeds, from
    the per-seed scores `x` and `y` (1-D, or (seeds, sets) matrices made per seed) of two methods."""
    n_y = n_x if n_y is None else n_y
    a, b = inf.per_seed(x), inf.per_seed(y)
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
    if min(a.size, b.size) < 2 or min(n_x, n_y) < 2:
        raise ValueError(
            "calibration needs at least 2 seeds a side, in the data and in the simulated studies"
        )
    gen = np.random.default_rng(rng)
    pooled = np.concatenate([a, b])
    null_x = _draws(pooled, (replicates, n_x), model, gen)
    null_y = _draws(pooled, (replicates, n_y), model, gen)
    p = inf.permutation_p_value(null_x, null_y, resamples=resamples, rng=rng)
    draw_x, draw_y = _draws(a, (replicates, n_x), model, gen), _draws(b, (replicates, n_y), model, gen)
    _, low, high = inf.ratio_bounds(draw_x, draw_y)
    _, d_low, d_high = inf.difference_bounds(draw_x, draw_y)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio, difference = a.mean() / b.mean(), a.mean() - b.mean()
    return Calibration(
        n_x=n_x,
        n_y=n_y,
        size=round(float(np.mean(p <= inf.ALPHA)), 4),
        coverage=round(float(np.mean((low <= ratio) & (ratio <= high))), 4),
        difference_coverage=round(float(np.mean((d_low <= difference) & (difference <= d_high))), 4),
        replicates=replicates,
        model=model,
    )


def ratio_inference(x: np.ndarray, y: np.ndarray) -> RatioInference:
    """The SCT ratio's procedure, its size and coverage measured at the comparison's seed counts on
    its own per-seed scores, and its minimum detectable effect (null with a reason under
    `inference.MIN_SEEDS` seeds a side)."""
    a, b = inf.per_seed(x), inf.per_seed(y)
    if min(a.size, b.size) < inf.MIN_SEEDS:
        reason = f"{min(a.size, b.size)} seed(s) a side: size, coverage and effect need {inf.MIN_SEEDS}"
        return RatioInference(None, None, None, None, reason)
    measured = calibrate(a, b, a.size, b.size)
    procedure = f"{inf.test_name(a.size, b.size)}; {inf.RATIO_INTERVAL}"
    if b.mean() <= 0:  # every baseline seed scored 0: no ratio, though the test still has its size
        reason = "conventional's mean is 0, so the ratio, its coverage and effect are undefined"
        return RatioInference(procedure, measured.size, None, None, reason)
    mde = inf.mde_ratio(inf.Spread.of(a), inf.Spread.of(b))
    reason = None
    if mde is None:
        reason = (
            f"the permutation test cannot go below p = {inf.smallest_p_value(a.size, b.size):.3g} at "
            f"{a.size} and {b.size} seeds, so no effect is decidable at {inf.ALPHA}"
        )
    return RatioInference(
        procedure=procedure,
        size_at_n=measured.size,
        coverage_at_n=measured.coverage,
        mde_ratio=mde,
        reason=reason,
    )
