"""Studies side by side (`omniq compare LABEL=FOLDER ...`): per variant of each `omniq reproduce`
output its SCT, success and SPL, its SCT ratio to the same study's conventional Q-learning and its
command variation per metre, each with the study's own whole-policy 95 % interval, read from the
folder's results.json (`omniq.study.reproduce.load_results`; the JSON edge: `StudyVariant` holds what the table prints).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from omniq.errors import OmniqError
from omniq.study.analysis.statistics import Interval


@dataclass(frozen=True)
class StudyVariant:
    """One variant of one study; `seeds` 0 marks the deterministic reference (the oracle)."""

    study: str
    variant: str
    seeds: int
    sct: Interval
    success: Interval
    spl: Interval
    sct_ratio: Interval | None  # to the same study's conventional Q-learning (None: not measured)
    command_variation_per_m: Interval | None  # None: not logged, or no leg reached

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        data: dict[str, object] = {"study": self.study, "variant": self.variant, "seeds": self.seeds}
        for key in ("sct", "success", "spl", "sct_ratio", "command_variation_per_m"):
            value = getattr(self, key)
            data[key] = None if value is None else value.as_dict()
        return data


def _number(value: object) -> float:
    """A number of results.json; null is an undefined one (nan: e.g. a ratio to a baseline that scored 0)."""
    return math.nan if value is None else float(value)


def _read_interval(data: Mapping | None) -> Interval | None:
    """An interval from results.json's {"point", "low", "high"} (None: not measured)."""
    return None if not data else Interval(*(_number(data[k]) for k in ("point", "low", "high")))


def study_variants(label: str, results: Mapping, source: str = "results.json") -> list[StudyVariant]:
    """Every variant of one results.json's analysis, in its order, labelled `label`; OmniqError
    naming `source` where it holds no analysis or a number the table needs is missing."""
    try:
        analysis = results["analysis"]
        versus = analysis.get("versus_conventional", {})
        return [
            StudyVariant(
                label,
                name,
                0 if name == "oracle" else int(v["seeds"]),
                _read_interval(v["sct"]),
                _read_interval(v["success"]),
                _read_interval(v["spl"]),
                _read_interval(versus.get(name, {}).get("sct_ratio")),
                _read_interval(v.get("smoothness", {}).get("command_variation_per_m")),
            )
            for name, v in analysis["variants"].items()
        ]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise OmniqError(
            f"{source}: not a study analysis omniq can read ({exc!r} missing or malformed)"
        ) from None
