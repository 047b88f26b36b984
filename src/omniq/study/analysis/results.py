"""The analysis as typed values: per-variant summaries and comparisons built on `statistics.Interval`.

`omniq.study.analysis.summary.analyse` returns an `Analysis`; the report, the figures and the sweep
read its fields. `Analysis.to_dict` is results.json's "analysis" section: these classes are its
schema, field for field (an interval is {"point", "low", "high"}, an undefined measure null; a
variant's `scores` sit at the top level of its entry, and `n_states` is left out).

The failure-inclusive scores (`omniq.task.legs`) of every variant, the oracle included, and of both
protocols: `sct`, `spl` and `success` (mean over seeds x the paper's sets, whole-policy interval),
`sct_iqm`, `sct_median`, `seeds` and `reliable` (false under `MIN_SEEDS` seeds: the report then prints
"n < 5" instead of the interval), `legs`, `reached_legs` and `time_over_least` (the mean over reached
legs of the time taken over t*: speed apart from failure) in `analysis.variants.<name>` and
`analysis.paper_protocol.variants.<name>`; on the generated test sets `analysis.variants.<name>.generated`
(`sets`, `sct`, `spl`, `success`, two-way intervals over policies and sets); the runs that missed a
target re-evaluated at the longer limit in `long_limit` (`limit_s`, `runs`, `misses`, `recovered`, `new_misses`)
beside them. Against conventional, in `versus_conventional.<name>` and
`paper_protocol.versus_conventional.<name>`: `sct_ratio` (ratio of mean SCT) and `sct_difference`,
and `generated.sct_ratio` / `generated.sct_difference` (two-way); each percentile bootstrap's measured
size and coverage beside it (`<interval>_calibration`, `Calibrated`). Each evaluation-only variant against
its tables' own execution, paired by seed, in `execution.<name>` (`PairedComparison`). Their p-values and intervals
(`omniq.study.analysis.inference`): `sct_p_value` (two-sided permutation test), at the top level for
the SCT ratio `procedure`, `size_at_n`, `coverage_at_n`, `mde_ratio` and `reason`
(`RatioInference`); `smoothness_p_value` and `smoothness_holm_p_value`, the smoothness differences'
permutation p-values before and after Holm, and `smoothness_family` (whether Holm can decide
anything at these seeds).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from omniq.study.analysis.curves import CurveAnalysis
from omniq.study.analysis.statistics import Interval

Measures = dict[str, "Interval | None"]  # a smoothness measure's key -> its interval (None: undefined)


def _intervals(measures: Measures) -> dict[str, dict[str, float] | None]:
    return {k: None if v is None else v.as_dict() for k, v in measures.items()}


MIN_SEEDS = 5  # no interval is reported from fewer seeds (results.json keeps it, flagged)


def interval_side(interval: Interval, reference: float) -> str:
    """ "below" or "above" where the interval excludes `reference`, else "undecided"."""
    if interval.high < reference:
        return "below"
    if interval.low > reference:
        return "above"
    return "undecided"


def _json(value: object) -> object:
    if isinstance(value, Interval):
        return value.as_dict()
    return value.to_dict() if isinstance(value, Calibrated) else value


@dataclass(frozen=True)
class Scores:
    """A method's normalised IQM, share of complete runs and share of targets reached, and its
    failure-inclusive scores (None in results written before them)."""

    normalised_iqm: Interval
    complete_runs: Interval
    targets_reached: Interval
    seeds: int = 0
    sct: Interval | None = None
    spl: Interval | None = None
    success: Interval | None = None
    sct_iqm: Interval | None = None
    sct_median: Interval | None = None
    legs: int | None = None
    reached_legs: int | None = None
    time_over_least: Interval | None = None  # mean over reached legs of t / t*

    @property
    def reliable(self) -> bool:
        """Whether there are seeds enough for an interval."""
        return self.seeds >= MIN_SEEDS

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {**{k: _json(v) for k, v in vars(self).items()}, "reliable": self.reliable}


@dataclass(frozen=True)
class GeneratedScores:
    """A method's failure-inclusive scores on the generated test sets, intervals over policies and sets."""

    sets: int
    seeds: int
    sct: Interval
    spl: Interval
    success: Interval

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {k: _json(v) for k, v in vars(self).items()} | {"reliable": self.seeds >= MIN_SEEDS}


@dataclass(frozen=True)
class LongLimit:
    """The runs that missed a target at the task's limit, run again at a longer one."""

    limit_s: float
    runs: int  # (seed, set) runs with a miss at the task's limit
    misses: int  # their missed targets at the task's limit
    recovered: int  # of those, reached at the longer limit (the first miss's leg is the same run, longer)
    new_misses: int = 0  # targets reached at the task's limit but missed in the longer run (it diverged)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return dict(vars(self))


@dataclass(frozen=True)
class SetsComparison:
    """One method against conventional on the generated sets (two-way intervals), each interval's
    size and coverage at n beside it."""

    sct_ratio: Interval
    sct_difference: Interval
    sct_ratio_calibration: Calibrated | None = None
    sct_difference_calibration: Calibrated | None = None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {k: _json(v) for k, v in vars(self).items() if v is not None}


@dataclass(frozen=True)
class FiveSeedSpread:
    """How random 5-seed groups (the paper's size) scatter the ratio of means."""

    p5: float
    median: float
    p95: float
    share_not_faster: float


@dataclass(frozen=True)
class RatioInference:
    """How a comparison's SCT ratio was decided and how well that holds at its seeds: the procedure,
    the test's size and the interval's coverage measured at its seed counts on its own per-seed
    scores (`omniq.study.analysis.calibration`), and the smallest ratio it could have decided with
    80 % power; all None, with the `reason`, where they cannot be computed (under 3 seeds a side)."""

    procedure: str | None
    size_at_n: float | None
    coverage_at_n: float | None
    mde_ratio: float | None
    reason: str | None = None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return dict(vars(self))


@dataclass(frozen=True)
class Calibrated:
    """An interval's procedure with its size (rejections of a true null at 5 %) and coverage (of the
    95 % interval) measured at the comparison's seed counts on its own per-seed data
    (`omniq.study.analysis.calibration`); None, with the `reason`, where they cannot be measured."""

    procedure: str
    size_at_n: float | None
    coverage_at_n: float | None
    reason: str | None = None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return dict(vars(self))


@dataclass(frozen=True)
class PairedComparison:
    """An evaluation-only variant against the variant whose trained tables it runs by another rule,
    seed by seed (`omniq.study.analysis.paired`): the ratio of geometric means over seeds of their
    per-seed SCT (the variant's over its tables' own execution), its sign-flip p-value, and the
    procedure's size and coverage measured at its pairs."""

    tables: str  # the variant whose tables both rules run
    pairs: int  # seeds in both, with a positive mean SCT in both
    left_out: int  # seeds in both left out (a mean SCT of 0)
    sct_ratio: Interval | None
    sct_p_value: float | None
    inference: RatioInference

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form (the inference's keys at the top level, as in `Comparison`)."""
        return {
            "tables": self.tables,
            "pairs": self.pairs,
            "left_out": self.left_out,
            "sct_ratio": _json(self.sct_ratio),
            "sct_p_value": self.sct_p_value,
            **self.inference.to_dict(),
        }


@dataclass(frozen=True)
class Family:
    """A family of tests corrected together (Holm): whether its smallest attainable p-value times
    its size can reach ALPHA at all."""

    size: int
    smallest_p_value: float
    decidable: bool

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return dict(vars(self))


@dataclass(frozen=True)
class Comparison:
    """One method against conventional Q-learning (lower time is better)."""

    ratio_normalised_iqm: Interval
    p_better: Interval
    ratio_of_means: float  # raw seconds, as the paper compares
    five_seed_ratio_of_means: FiveSeedSpread | None = None  # with more than 5 seeds per method
    smoothness_difference: Measures | None = None  # not for the paper's protocol
    sct_ratio: Interval | None = None  # mean SCT over conventional's (higher is better)
    sct_difference: Interval | None = None
    smoothness_holm: dict[str, float | None] | None = None  # Holm-corrected p-values of the differences
    generated: SetsComparison | None = None  # on the generated test sets
    seeds: int = 0  # the fewer of the two methods' seeds
    sct_p_value: float | None = None  # permutation test of no difference (the ratio's and the difference's)
    sct_inference: RatioInference | None = None
    smoothness_p_value: dict[str, float | None] | None = None  # uncorrected permutation p-values
    smoothness_family: Family | None = None
    ratio_normalised_iqm_calibration: Calibrated | None = None
    p_better_calibration: Calibrated | None = None

    def to_dict(self) -> dict:
        """JSON-ready form (absent parts left out)."""
        data: dict = {
            "ratio_normalised_iqm": self.ratio_normalised_iqm.as_dict(),
            "p_better": self.p_better.as_dict(),
            "ratio_of_means": self.ratio_of_means,
        }
        for name in ("ratio_normalised_iqm_calibration", "p_better_calibration"):
            if getattr(self, name) is not None:
                data[name] = getattr(self, name).to_dict()
        if self.five_seed_ratio_of_means is not None:
            data["five_seed_ratio_of_means"] = asdict(self.five_seed_ratio_of_means)
        if self.smoothness_difference is not None:
            data["smoothness_difference"] = _intervals(self.smoothness_difference)
        for name in ("sct_ratio", "sct_difference"):
            if getattr(self, name) is not None:
                data[name] = getattr(self, name).as_dict()
        if self.sct_p_value is not None:
            data["sct_p_value"] = self.sct_p_value
        if self.sct_inference is not None:
            data.update(self.sct_inference.to_dict())
        if self.smoothness_p_value is not None:
            data["smoothness_p_value"] = dict(self.smoothness_p_value)
        if self.smoothness_holm is not None:
            data["smoothness_holm_p_value"] = dict(self.smoothness_holm)
        if self.smoothness_family is not None:
            data["smoothness_family"] = self.smoothness_family.to_dict()
        if self.generated is not None:
            data["generated"] = self.generated.to_dict()
        data["reliable"] = self.seeds >= MIN_SEEDS
        return data


@dataclass(frozen=True)
class TrainingCost:
    """How long a variant's policies trained."""

    episodes_mean: float
    curriculum_episodes_mean: float
    curriculum_episodes_range: tuple[int, int]
    converged: int
    wall_s_mean: float


@dataclass(frozen=True)
class VariantSummary:
    """Every number of one variant (or the oracle)."""

    seeds: int
    elapsed_s: list[list[float]]  # (seeds, test sets)
    mean_per_set: list[float]
    std_per_set: list[float]
    min_per_set: list[float]
    max_per_set: list[float]
    missed_targets: int
    mean: float
    iqm_s: Interval
    scores: Scores
    smoothness: Measures = field(default_factory=dict)  # empty without logged paths
    smoothness_missed_legs: Measures = field(default_factory=dict)  # the leg rates over missed legs
    path_shape: dict[str, float | None] = field(default_factory=dict)
    generated: GeneratedScores | None = None
    long_limit: LongLimit | None = None
    training: TrainingCost | None = None
    n_states: int | None = None  # of its learner's state grid (None for the oracle; not in results.json,
    # which has the variants' grids in its "config")

    def to_dict(self) -> dict:
        """JSON-ready form (the method scores at the top level, as results.json always had them)."""
        data = {
            "seeds": self.seeds,
            "elapsed_s": self.elapsed_s,
            "mean_per_set": self.mean_per_set,
            "std_per_set": self.std_per_set,
            "min_per_set": self.min_per_set,
            "max_per_set": self.max_per_set,
            "missed_targets": self.missed_targets,
            "mean": self.mean,
            "iqm_s": self.iqm_s.as_dict(),
            **self.scores.to_dict(),
            "smoothness": _intervals(self.smoothness),
            "smoothness_missed_legs": _intervals(self.smoothness_missed_legs),
            "path_shape": dict(self.path_shape),
        }
        if self.generated is not None:
            data["generated"] = self.generated.to_dict()
        if self.long_limit is not None:
            data["long_limit"] = self.long_limit.to_dict()
        if self.training is not None:
            data["training"] = asdict(self.training)
            data["training"]["curriculum_episodes_range"] = list(self.training.curriculum_episodes_range)
        return data


@dataclass(frozen=True)
class Protocol:
    """The paper's protocol: every policy as it stood at the end of the curriculum."""

    variants: dict[str, Scores]
    versus_conventional: dict[str, Comparison]
    long_limit: dict[str, LongLimit] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready form (each variant's `long_limit` inside its entry)."""
        variants = {k: v.to_dict() for k, v in self.variants.items()}
        for name, long in self.long_limit.items():
            variants[name]["long_limit"] = long.to_dict()
        return {
            "variants": variants,
            "versus_conventional": {k: v.to_dict() for k, v in self.versus_conventional.items()},
        }


@dataclass(frozen=True)
class PaperMethod:
    """One method's elapsed times in the paper's Tables VII and VIII."""

    mean_per_set: list[float]
    mean: float


@dataclass(frozen=True)
class Paper:
    """The paper's numbers, for comparison."""

    conventional: PaperMethod
    fuzzy: PaperMethod
    ratio_of_means: float
    p_better: float


@dataclass(frozen=True)
class Analysis:
    """Every number the report shows."""

    test_sets: list[str]
    variants: dict[str, VariantSummary]  # the study's variants in order, then "oracle"
    versus_conventional: dict[str, Comparison]
    paper_protocol: Protocol
    paper: Paper
    curves: CurveAnalysis | None = None  # learning curves by experience, where jobs had checkpoints
    execution: dict[str, PairedComparison] = field(default_factory=dict)  # paired, by seed

    def to_dict(self) -> dict:
        """results.json's "analysis"."""
        data = {
            "test_sets": list(self.test_sets),
            "variants": {k: v.to_dict() for k, v in self.variants.items()},
            "versus_conventional": {k: v.to_dict() for k, v in self.versus_conventional.items()},
            "paper_protocol": self.paper_protocol.to_dict(),
            "paper": asdict(self.paper),
        }
        if self.execution:
            data["execution"] = {k: v.to_dict() for k, v in self.execution.items()}
        if self.curves is not None:
            data["curves"] = self.curves.to_dict()
        return data
