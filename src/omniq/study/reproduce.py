"""`omniq reproduce`: the study end to end: jobs -> numbers -> figures -> report.md, results.json.

Everything is written into `<out>.partial/` and moved to `<out>/` only when complete, so an
interrupted run leaves no half-written results behind (a previous `<out>/` is replaced).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from omniq.study.analysis import analyse
from omniq.study.figures import all_figures
from omniq.study.jobs import StudyConfig, run_study
from omniq.study.report import write_report


def reproduce(
    config: StudyConfig, out: str | Path, progress: Callable[[int, int, str], None] | None = None
) -> Path:
    """Run the study and write report.md, results.json, figures, policies and logs into `out`."""
    final = Path(out)
    work = final.with_name(final.name + ".partial")
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    study = run_study(config, work, progress)
    analysis = analyse(study)
    figures = all_figures(study, analysis, work)
    results = {"analysis": analysis, "study": study.to_dict(), "figures": [f.name for f in figures]}
    (work / "results.json").write_text(json.dumps(results, indent=1))
    write_report(study, analysis, work, [f.name for f in figures])
    _relocate(work, final)
    if final.exists():
        shutil.rmtree(final)
    work.rename(final)
    return final


def _relocate(work: Path, final: Path) -> None:
    """Rewrite the paths stored in results.json from the partial folder to the final one."""
    path = work / "results.json"
    text = path.read_text().replace(str(work), str(final))
    path.write_text(text)
