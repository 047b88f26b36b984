"""The "smoother paths" claim on the path's geometry, against the oracle as the floor (issue 36).

Per seed, the mean over the test sets of a geometric measure of the whole run (`omniq.logs.geometry`:
`curvature_per_m`, `midleg_heading_change_per_m`), less the oracle's mean on the same sets: what a
learner bends beyond the straight-line pursuit every controller could drive. The claim, fuzzy against
conventional, is decided by TOST (`omniq.study.analysis.equivalence`) within a margin that is a share
of conventional's excess (`MARGIN_SHARE`, plan.json's): "smaller" (the claim holds), "larger" (it
fails the other way), "equivalent" (no difference within the margin) or "undecided".
"""

from __future__ import annotations

import numpy as np

from omniq.study.analysis.equivalence import Equivalence, relative_margin, tost
from omniq.study.base.records import JobRecord

GEOMETRY = ("curvature_per_m", "midleg_heading_change_per_m")
MARGIN_SHARE = 0.15  # experiments/factorial/plan.json, "equivalence"


def _set_mean(record: JobRecord, key: str) -> float:
    values = [getattr(s.paths, key) for s in record.sets if s.paths is not None]
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else float("nan")


def over_floor(runs: list[JobRecord], oracle: JobRecord, key: str) -> np.ndarray:
    """Per seed, the mean of `key` over the test sets less the oracle's (nan where undefined)."""
    if key not in GEOMETRY:
        raise ValueError(f"not a geometric measure: {key!r} (one of {', '.join(GEOMETRY)})")
    return np.array([_set_mean(run, key) for run in runs]) - _set_mean(oracle, key)


def paths_claim(
    fuzzy: list[JobRecord],
    conventional: list[JobRecord],
    oracle: JobRecord,
    key: str,
    share: float = MARGIN_SHARE,
) -> Equivalence:
    """TOST of fuzzy's excess over the oracle against conventional's, within `share` of conventional's
    excess; ValueError with fewer than 2 measured seeds a side."""
    a, b = over_floor(fuzzy, oracle, key), over_floor(conventional, oracle, key)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    return tost(a, b, relative_margin(b, 0.0, share))
