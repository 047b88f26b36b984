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

The same measurement for the procedures that are not `inference`'s:

- `percentile_calibration`: the percentile bootstraps the analysis keeps (`omniq.study.analysis.
  percentile`: the normalised-IQM ratio, P(faster), the generated sets' two-way intervals), size as
  the share of null studies whose interval excludes the null value, coverage of the statistic of the
  data; `measured_percentile` is what results.json stores beside each (`<interval>_calibration`);
- `calibrate_paired`: the paired sign-flip test and paired t interval of `omniq.study.analysis.paired`
  (null studies flip each pair's sign at random); `paired_inference` is its results.json entry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniq.study.analysis import inference as inf
from omniq.study.analysis import paired
from omniq.study.analysis import percentile as pct
from omniq.study.analysis.results import MIN_SEEDS, Calibrated, RatioInference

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


PERCENTILE_REPLICATES = 1000  # simulated studies per measured percentile bootstrap
PERCENTILE_REPS = 500  # bootstrap draws within each simulated study (the analysis draws pct.REPS)
PAIRED_EXACT = 256  # sign patterns a simulated paired test enumerates (more: Monte Carlo)
CHUNK = 100  # simulated studies computed at once (bounds the memory of the batched draws)
NULLS = {"ratio_iqm": 1.0, "p_better": 0.5, "two_way": 1.0, "two_way_difference": 0.0}
PROCEDURES: dict[str, pct.Procedure] = {
    "ratio_iqm": pct.ratio_iqm,
    "p_better": pct.p_better,
    "two_way": pct.two_way,
    "two_way_difference": pct.two_way_difference,
}


def _study_draws(
    x: np.ndarray, y: np.ndarray, n_x: int, n_y: int, sets: bool, count: int, gen: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """`count` simulated studies: n_x rows of x and n_y of y drawn with replacement and, with `sets`,
    the columns drawn with replacement too, one draw shared by both methods."""
    rows_x = gen.integers(0, x.shape[0], (count, n_x, 1))
    rows_y = gen.integers(0, y.shape[0], (count, n_y, 1))
    every = np.arange(x.shape[1])[None, None, :]
    columns = gen.integers(0, x.shape[1], (count, 1, x.shape[1])) if sets else every
    return x[rows_x, columns], y[rows_y, columns]


def percentile_calibration(
    name: str,
    x: np.ndarray,
    y: np.ndarray,
    n_x: int,
    n_y: int | None = None,
    *,
    replicates: int | None = None,
    reps: int | None = None,
    rng: int = RNG_SEED,
) -> tuple[float, float]:
    """(size, coverage) of the percentile bootstrap `name` (a key of `PROCEDURES`) at n_x and n_y
    seeds, from two methods' (seeds, sets) matrices, the "empirical" model of `calibrate`: size is the
    share of simulated studies whose interval excludes the null value (`NULLS`) where both groups are
    drawn from the two methods' pooled policies; coverage the share whose interval contains the
    statistic of the data, which is the value of the distribution the studies are drawn from. The
    two-way procedures draw the sets of each simulated study too. `replicates` and `reps` default to
    `PERCENTILE_REPLICATES` and `PERCENTILE_REPS`, read at the call."""
    n_y = n_x if n_y is None else n_y
    replicates, reps = replicates or PERCENTILE_REPLICATES, reps or PERCENTILE_REPS
    procedure, sets = PROCEDURES[name], name.startswith("two_way")
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if min(x.shape[0], y.shape[0], n_x, n_y) < 2 or x.shape[1] != y.shape[1]:
        raise ValueError("calibration needs at least 2 seeds a side and the same sets for both methods")
    gen = np.random.default_rng(rng)
    truth = procedure(x, y, 1, np.random.default_rng(rng))[0]
    pooled = np.concatenate([x, y])
    rejected = covered = 0
    for start in range(0, replicates, CHUNK):
        count = min(CHUNK, replicates - start)
        _, low, high = procedure(*_study_draws(pooled, pooled, n_x, n_y, sets, count, gen), reps, gen)
        rejected += int(np.sum((low > NULLS[name]) | (high < NULLS[name])))
        _, low, high = procedure(*_study_draws(x, y, n_x, n_y, sets, count, gen), reps, gen)
        covered += int(np.sum((low <= truth) & (truth <= high)))
    return round(rejected / replicates, 4), round(covered / replicates, 4)


def measured_percentile(name: str, x: np.ndarray, y: np.ndarray) -> Calibrated:
    """The percentile bootstrap `name` of two methods' (seeds, sets) matrices, its size and coverage
    measured at their seed counts (None, with the reason, under `results.MIN_SEEDS` a side, where the
    report prints no interval)."""
    procedure = f"{pct.NAMES[name.removesuffix('_difference')]} ({pct.REPS} draws)"
    seeds = min(len(x), len(y))
    if seeds < MIN_SEEDS:
        reason = f"{seeds} seed(s) a side: no interval is reported under {MIN_SEEDS}, nor measured"
        return Calibrated(procedure, None, None, reason)
    size, coverage = percentile_calibration(name, x, y, len(x), len(y))
    if not np.isfinite(
        PROCEDURES[name](np.asarray(x, float), np.asarray(y, float), 1, np.random.default_rng())[0]
    ):
        return Calibrated(
            procedure, size, None, "the statistic is undefined (a baseline of 0), so is its coverage"
        )
    return Calibrated(procedure, size, coverage)


def calibrate_paired(
    d: np.ndarray,
    n: int,
    *,
    replicates: int = REPLICATES,
    resamples: int = CALIBRATION_RESAMPLES,
    rng: int = RNG_SEED,
) -> tuple[float, float]:
    """(size, coverage) of `paired`'s sign-flip test and paired t interval at n pairs, from the pairs'
    own log ratios `d`: size the share of simulated studies (n pairs drawn with replacement, each
    pair's two rules swapped at random, so d's sign flipped: a true null) rejected at ALPHA; coverage
    the share of studies of n pairs drawn from `d` whose interval contains mean d. The simulated
    tests are exact up to `PAIRED_EXACT` sign patterns, Monte Carlo over `resamples` above (valid at
    any count, as in `calibrate`), which bounds the memory of the batched test."""
    d = np.asarray(d, dtype=float)
    if d.size < 2 or n < 2:
        raise ValueError(
            "paired calibration needs at least 2 pairs, in the data and in the simulated studies"
        )
    gen = np.random.default_rng(rng)
    null = gen.choice(d, (replicates, n)) * gen.choice((-1.0, 1.0), (replicates, n))
    p = paired.sign_flip_p_value(null, resamples=resamples, rng=rng, limit=PAIRED_EXACT)
    _, low, high = paired.log_bounds(gen.choice(d, (replicates, n)))
    truth = d.mean()
    return round(float(np.mean(p <= inf.ALPHA)), 4), round(
        float(np.mean((low <= truth) & (truth <= high))), 4
    )


def paired_inference(d: np.ndarray) -> RatioInference:
    """The paired comparison's procedure, its size and coverage measured at its pairs on its own log
    ratios, and its minimum detectable effect (null with a reason under `inference.MIN_SEEDS` pairs)."""
    if d.size < inf.MIN_SEEDS:
        reason = f"{d.size} pair(s): size, coverage and effect need {inf.MIN_SEEDS}"
        return RatioInference(None, None, None, None, reason)
    size, coverage = calibrate_paired(d, d.size)
    mde = paired.mde_ratio(d)
    reason = None
    if mde is None:
        reason = (
            f"the sign-flip test cannot go below p = {paired.smallest_p_value(d.size):.3g} at {d.size} "
            f"pairs, so no effect is decidable at {inf.ALPHA}"
        )
    return RatioInference(f"{paired.test_name(d.size)}; {paired.INTERVAL}", size, coverage, mde, reason)
