"""`omniq reproduce`: the study end to end: jobs -> numbers -> figures -> report.md, results.json.

Everything is written into `<out>.partial/` and moved to `<out>/` only when complete, so an
interrupted run leaves no half-written results behind. A previous `<out>/` is replaced only if
omniq wrote it (its `.omniq-output` marker, or results.json and report.md), and by a swap that
never leaves neither the old nor the new one; any other non-empty folder is refused before the
study starts, and so is a second omniq process writing the same `<out>`.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from omniq.errors import OmniqError
from omniq.files import (
    OUTPUT_MARKER,
    check_replaceable_dir,
    is_omniq_output,
    output_lock,
    replace_dir,
    write_text,
)
from omniq.study.analysis import analyse
from omniq.study.figures import all_figures
from omniq.study.jobs import StudyConfig, run_study
from omniq.study.report import write_report

RESULTS_FORMAT_VERSION = 1
"""`format_version` of results.json; a reader refuses a newer one."""


def partial_folder(out: str | Path) -> Path:
    """Where `reproduce` writes before the output is complete."""
    final = Path(out)
    return final.with_name(final.name + ".partial")


def check_output(out: str | Path) -> Path:
    """Refuse, before any work, an `--out` that `reproduce` may not write or replace."""
    final = check_replaceable_dir(out)
    work = partial_folder(final)
    if work.exists() and not (work.is_dir() and (is_omniq_output(work) or not any(work.iterdir()))):
        raise OmniqError(
            f"refusing to remove {work}: omniq did not write it; move it or choose another --out"
        )
    return final


def reproduce(
    config: StudyConfig, out: str | Path, progress: Callable[[int, int, str], None] | None = None
) -> Path:
    """Run the study and write report.md, results.json, figures, policies and logs into `out`."""
    final = check_output(out)
    with output_lock(final):
        work = partial_folder(final)
        if work.exists():
            shutil.rmtree(work)  # an interrupted run of omniq's own (check_output made sure)
        work.mkdir(parents=True)
        (work / OUTPUT_MARKER).touch()
        study = run_study(config, work, progress)
        analysis = analyse(study)
        figures = all_figures(study, analysis, work)
        results = {
            "format_version": RESULTS_FORMAT_VERSION,
            "analysis": analysis,
            "study": study.to_dict(),
            "figures": [f.name for f in figures],
        }
        text = json.dumps(results, indent=1).replace(str(work), str(final))
        write_text(work / "results.json", text)
        write_report(study, analysis, work, [f.name for f in figures])
        replace_dir(work, final)
    return final
