"""A pre-registered study plan (`omniq reproduce --plan PLAN`, e.g. experiments/factorial/plan.json).

A plan names, before anything runs, what the study trains and how its results are read:

- `variants`: names of the factorial set (`omniq.study.design.factorial.FACTORIAL`), in order;
- `seeds`: consecutive seeds, every variant trained with each (no pilot seed among them);
- `budget_steps`: control steps of every policy (the checkpoints are the factorial set's, from it);
- `primary_measures` (at most 4), `contrasts` (the confirmatory family), `test`, `correction`,
  `equivalence` and `cost`: read by the analysis and the reader, not by the run.

Its identity is the SHA-256 of the file's bytes (`plan_digest`): the results record it, and
`--plan` refuses an `--out` whose results were made under another digest, so a plan changed in any
field cannot continue a run. Every check here raises OmniqError with one line.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path

from omniq.errors import OmniqError
from omniq.inputs import read_json
from omniq.study.design.factorial import FACTORIAL, factorial_config
from omniq.study.design.study import StudyConfig

PLAN_FILE = "plan.sha256"  # written into a study's --out by a run under a plan: the plan's digest
MAX_PRIMARY = 4
REQUIRED = ("variants", "seeds", "budget_steps", "primary_measures", "contrasts", "test", "correction")


@dataclass(frozen=True)
class StudyPlan:
    """What a plan fixes for the run (the rest of the file is for the analysis)."""

    variants: tuple[str, ...]
    seeds: tuple[int, ...]
    budget_steps: int
    sha256: str
    contrasts: tuple[tuple[str, str, str, str], ...] = ()  # the confirmatory family: (id, a, b, measure)
    measures: tuple[str, ...] = ()  # the primary measures

    def exploratory(self) -> list[tuple[str, str, str, str]]:
        """Every other pair of the plan's variants that differ in one setting (method, states, actions,
        curriculum, learning-rate decay), on every primary measure: the exploratory contrasts."""
        by_name = {v.name: v for v in FACTORIAL}

        def settings(name: str) -> tuple:
            v = by_name[name]
            return (v.method, v.n_states, v.n_actions, v.curriculum, v.alpha_decay)

        taken = {(a, b, m) for _, a, b, m in self.contrasts} | {(b, a, m) for _, a, b, m in self.contrasts}
        pairs = []
        for i, a in enumerate(self.variants):
            for b in self.variants[i + 1 :]:
                if sum(x != y for x, y in zip(settings(a), settings(b))) == 1:
                    pairs += [(a, b, m) for m in self.measures if (a, b, m) not in taken]
        return [(f"E{k + 1}", a, b, m) for k, (a, b, m) in enumerate(pairs)]

    def config(self, base: StudyConfig) -> StudyConfig:
        """`base` running this plan: its variants, seeds and budget, its digest recorded."""
        by_name = {v.name: v for v in FACTORIAL}
        variants = tuple(by_name[name] for name in self.variants)
        config = factorial_config(base, self.budget_steps, variants)
        return replace(config, seeds=len(self.seeds), first_seed=self.seeds[0], plan_sha256=self.sha256)


def plan_digest(path: str | Path) -> str:
    """SHA-256 (hex) of the plan file's bytes."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise OmniqError(f"--plan {path}: cannot read it ({exc.strerror or exc})") from None


def load_study_plan(path: str | Path) -> StudyPlan:
    """Read and check a plan file (see the module docstring)."""
    data = read_json(path, "plan file")
    where = f"--plan {path}"
    if not isinstance(data, dict):
        raise OmniqError(f"{where}: expected a JSON object")
    missing = [key for key in REQUIRED if key not in data]
    if missing:
        raise OmniqError(f"{where}: {missing[0]!r} is missing")
    known = [v.name for v in FACTORIAL]
    variants = data["variants"]
    if not isinstance(variants, list) or not variants or len(set(map(str, variants))) != len(variants):
        raise OmniqError(f"{where}: 'variants' must be a non-empty list of distinct names")
    unknown = [name for name in variants if name not in known]
    if unknown:
        raise OmniqError(f"{where}: variant {unknown[0]!r} is not one of the factorial set's")
    seeds = data["seeds"]
    if (
        not isinstance(seeds, list)
        or not seeds
        or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)
        or seeds != list(range(seeds[0], seeds[0] + len(seeds)))
    ):
        raise OmniqError(f"{where}: 'seeds' must be consecutive non-negative integers, e.g. [100, 101, 102]")
    budget = data["budget_steps"]
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise OmniqError(f"{where}: 'budget_steps' must be a positive number of control steps")
    measures = data["primary_measures"]
    if not isinstance(measures, list) or not 1 <= len(measures) <= MAX_PRIMARY:
        raise OmniqError(f"{where}: 'primary_measures' must list 1 to {MAX_PRIMARY} measures")
    for contrast in data["contrasts"] if isinstance(data["contrasts"], list) else [None]:
        if not isinstance(contrast, dict) or not {"a", "b", "measure"} <= set(contrast):
            raise OmniqError(f"{where}: every contrast needs 'a', 'b' and 'measure'")
        for side in ("a", "b"):
            if contrast[side] not in variants:
                raise OmniqError(
                    f"{where}: contrast variant {contrast[side]!r} is not among the plan's variants"
                )
        if contrast["measure"] not in measures:
            raise OmniqError(f"{where}: contrast measure {contrast['measure']!r} is not a primary measure")
    contrasts = tuple(
        (str(c.get("id", f"C{i + 1}")), c["a"], c["b"], c["measure"]) for i, c in enumerate(data["contrasts"])
    )
    return StudyPlan(tuple(variants), tuple(seeds), budget, plan_digest(path), contrasts, tuple(measures))


def recorded_digest(out: str | Path) -> str | None:
    """The plan digest an existing study output was made under: its PLAN_FILE, else its results.json's
    config (None for a study run without a plan); None where `out` holds no study yet."""
    out = Path(out)
    if (out / PLAN_FILE).is_file():
        return (out / PLAN_FILE).read_text().strip()
    results = out / "results.json"
    if results.is_file():
        try:
            config = json.loads(results.read_text()).get("study", {}).get("config", {})
        except (OSError, ValueError, AttributeError):
            config = {}
        return config.get("plan_sha256") or "none (a study run without a plan)"
    return None


def check_plan_output(out: str | Path, plan: StudyPlan) -> None:
    """OmniqError where `out` holds results made under another plan (or none)."""
    recorded = recorded_digest(out)
    if recorded is not None and recorded != plan.sha256:
        raise OmniqError(
            f"--out {out} was made under plan {recorded[:16]}, not this plan's {plan.sha256[:16]}: "
            "a changed plan cannot continue a run (a new --out starts one)"
        )
