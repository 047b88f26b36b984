"""A study's whole report from its records and analysis: the figures, report.md and report.html (and,
where asked and the logs are there, the side-by-side video), as `omniq reproduce` and `omniq report`
write it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omniq.study.analysis.results import Analysis
from omniq.study.base.records import StudyRecord
from omniq.study.report.figures import all_figures
from omniq.study.report.page import write_page
from omniq.study.report.study import write_report
from omniq.study.report.video import NO_LOGS, missing_logs, side_by_side_video, video_name


@dataclass(frozen=True)
class Rendered:
    """What a render wrote: the figures, the video (None: none), and lines on what it could not draw."""

    figures: list[Path]
    video: Path | None
    notes: list[str]


def render(study: StudyRecord, analysis: Analysis, out: str | Path, *, video: bool = True) -> Rendered:
    """Draw every figure, write report.md and report.html into `out`; with `video` also render the
    side-by-side video where the logs exist (without, link one already in `out`)."""
    out = Path(out)
    figures = all_figures(study, analysis, out)
    notes = []
    if not any(f.name.startswith("trajectories_") for f in figures):
        notes.append("no trajectory figures: the study's MCAP logs are not here")
    if video:
        movie, line = side_by_side_video(study, out)
    else:
        kept = out / video_name(study)
        movie = kept if kept.is_file() else None
        line = NO_LOGS if movie is None and missing_logs(study) else ""
    notes += [line] if line else []
    write_report(study, analysis, out, [f.name for f in figures])
    write_page(
        study, analysis, out, figures, video=movie.name if movie else None, notes=[line] if line else []
    )
    return Rendered(figures, movie, notes)
