"""A findings page for a pre-registered run still in progress (`omniq findings`).

A long planned run (`omniq reproduce --plan PLAN`, e.g. the factorial study) ships its finished job
records into `findings/<name>/store/jobs/` as it goes, beside its `RUN.md`; its results file exists only
when it ends. Until then its page says so, with numbers computed, not typed: how many of the plan's jobs
the folder stores (each `store/jobs/*/job.json` whose record is one of the plan's variants at one of its
seeds, or the oracle: `len(variants) x len(seeds) + 1` in all), the plan's SHA-256 and its confirmatory
contrasts as the plan states them. The drift check compares the page with the store, so a commit of new
job records that does not regenerate the page fails it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from omniq.errors import OmniqError
from omniq.inputs import read_json

STORE_JOBS = Path("store/jobs")
IN_PROGRESS = "```{admonition} Run in progress"


@dataclass(frozen=True)
class PlanProgress:
    """How far a planned run has got: its plan, the jobs it plans and the jobs a folder stores."""

    plan: Path  # relative to the checkout
    sha256: str
    planned: int
    stored: int
    question: str
    contrasts: tuple[tuple[str, str, str, str, str], ...]  # (id, a, b, measure, question)


def _stored(jobs: Path) -> set[tuple[str, int]]:
    """(variant, seed) of every finished job record under `jobs`."""
    found = set()
    for path in sorted(jobs.glob("*/job.json")):
        try:
            record = json.loads(path.read_text()).get("record", {})
            found.add((str(record["variant"]), int(record["seed"])))
        except (OSError, ValueError, TypeError, KeyError, AttributeError):
            raise OmniqError(f"{path}: not a job record (a 'record' with 'variant' and 'seed')") from None
    return found


def plan_progress(root: Path, folder: Path, plan: str) -> PlanProgress:
    """The progress of the run of `plan` (a path under `root`) whose records `folder` stores."""
    path = root / plan
    data = read_json(path, "plan file")
    try:
        variants, seeds = [str(v) for v in data["variants"]], [int(s) for s in data["seeds"]]
        contrasts = tuple(
            (str(c.get("id", f"C{i + 1}")), c["a"], c["b"], c["measure"], str(c.get("question", "")))
            for i, c in enumerate(data["contrasts"])
        )
    except (KeyError, TypeError, ValueError, AttributeError):
        raise OmniqError(f"{path}: not a study plan (variants, seeds and contrasts)") from None
    stored = _stored(folder / STORE_JOBS)
    planned = {(v, s) for v in variants for s in seeds}
    count = len(stored & planned) + any(variant == "oracle" for variant, _ in stored)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return PlanProgress(Path(plan), digest, len(planned) + 1, count, str(data.get("question", "")), contrasts)


def progress_text(title: str, name: str, regenerate: str, progress: PlanProgress) -> str:
    """The page of the finding `name` while its run is in progress (its RUN.md included by the caller)."""
    lines = [
        f"# {title}",
        "",
        IN_PROGRESS,
        ":class: note",
        "",
        f"The run is in progress: {progress.stored} of {progress.planned} jobs of the pre-registered plan "
        f"(`{progress.plan}`, sha256 `{progress.sha256}`) are stored in `findings/{name}/{STORE_JOBS}/`. "
        f"Its numbers and figure come from `findings/{name}/results.json`, which exists when the run ends: "
        f"{regenerate}; `omniq findings` then generates this page from it.",
        "```",
        "",
        "## The plan",
        "",
        progress.question,
        "",
        "The confirmatory contrasts, fixed before any job ran (everything else the report shows is "
        "exploratory, and marked so):",
        "",
        "| contrast | a | b | measure | question |",
        "|---|---|---|---|---|",
        *(f"| {i} | {a} | {b} | {m} | {q} |" for i, a, b, m, q in progress.contrasts),
    ]
    return "\n".join(lines) + "\n"


def progress_summary(progress: PlanProgress) -> str:
    """The README's line while the run is in progress."""
    return f"run in progress: {progress.stored} of {progress.planned} jobs of the pre-registered plan stored *(in progress)*"
