"""`omniq reproduce`: the study end to end: jobs -> numbers -> figures -> report.md, results.json.

The jobs live in a job store (`<out>/store/` unless `--store DIR` names a shared one), which is
only ever added to: a rerun of the same command reuses every finished job and computes only what
is missing, so an interrupted study continues where it stopped. The report, results.json and the
figures are then assembled from the store, each file replaced in one step (an old copy stays
until the new one is complete). `<out>` must be new, empty or an omniq output (its `.omniq-output`
marker, or results.json and report.md); anything else is refused before the study starts, and
so is a second omniq process writing the same `<out>` or store.

results.json, the one place its schema is written down:

- `format_version` (`RESULTS_FORMAT_VERSION`; a reader refuses a newer one)
- the run summary of this run's computing, reused jobs aside: `physics_steps`, `bare_steps_per_s`,
  `bare_steps_per_s_end`, `workers`, `wall_time_s`, `efficiency`, `efficiency_end` (where
  BENCHMARKS.md and the scripts read them; `study.engine` holds them with the rest of the run).
  A re-analysis (a rerun that computed nothing: every job reused) keeps these costs from the
  results.json of the same study that it replaces in `--out` (`RunSummary.keep_costs`, and
  `study.engine.costs_kept` true), so they stay the computing run's; its counts (`computed` 0,
  `reused`) are its own. Without such a results.json (another study's, or none) they are 0, and
  `physics_steps_all_jobs` and `job_wall_s_all_jobs`, summed from the job records, say what the
  jobs cost wherever they were computed
- `analysis`: `omniq.study.analysis.results.Analysis.to_dict`, field for field
- `study`: `omniq.study.base.records.StudyRecord.to_dict` (`StudyRecord.from_dict` reads it back
  into records that give the identical analysis)
- `figures`: the PNG files beside it
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

from omniq.errors import OmniqError
from omniq.files import (
    OUTPUT_MARKER,
    TEMPORARIES,
    OutputKind,
    check_format_version,
    check_output_dir,
    output_lock,
    strict_json,
    write_text,
)
from omniq.inputs import read_json
from omniq.study.analysis.factorial import PlannedAnalysis, planned_analysis, planned_markdown
from omniq.study.analysis.summary import analyse
from omniq.study.base.jobspec import JobSpec, with_prerequisites
from omniq.study.base.records import JobRecord, RunSummary, StudyRecord
from omniq.study.design.plan import PLAN_FILE, StudyPlan
from omniq.study.design.study import StudyConfig, config_dict
from omniq.study.report.factorial import FACTORIAL_FIGURE, factorial_figure
from omniq.study.report.render import Rendered, render
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import STORE_FOLDER, JobStore

RESULTS_FORMAT_VERSION = 2
"""`format_version` of results.json; a reader refuses a newer one."""

FIGURES = (
    "headline_sct.png",
    "trajectories_*.png",
    "learning_curves.png",
    "elapsed_distribution.png",
    "learning_curves_sct.png",
    "learning_cost_by_states.png",
    FACTORIAL_FIGURE,
    "side_by_side_*.mp4",
)
LEGACY = ("policies", "logs")  # what studies wrote before the job store (a rerun leaves them as they are)
PLANNED_REPORT = "planned.md"  # a planned study's contrasts, confirmatory and exploratory
STUDY_OUTPUT = OutputKind(
    "a study output",
    (
        "results.json",
        "report.md",
        "report.html",
        STORE_FOLDER,
        PLAN_FILE,
        PLANNED_REPORT,
        *FIGURES,
        *LEGACY,
        *TEMPORARIES,
    ),
    ("results.json", STORE_FOLDER),
)
REPORT_OUTPUT = OutputKind(  # what `omniq report` may write into: a study output, also a findings folder
    "a study output", (*STUDY_OUTPUT.owns, "RUN.md"), ("results.json", "report.md")
)


def check_output(
    out: str | Path, store: str | Path | None = None, kind: OutputKind = STUDY_OUTPUT
) -> tuple[Path, Path]:
    """Refuse, before any work, an `--out` (or `--store`) that `reproduce` (or another writer of a `kind`
    of output with a store) may not write; returns the output folder and the store folder."""
    final = check_output_dir(out, kind)
    if store is not None and Path(store).resolve() == final.resolve():
        raise OmniqError(
            f"--store {store} is the --out folder: the job store needs a folder of its own "
            f"(leave --store out for {final / STORE_FOLDER})"
        )
    return final, JobStore(store or final / STORE_FOLDER).root


@dataclass(frozen=True)
class PlannedJob:
    """One job of a plan: its name, whether the store holds it, its estimated physics steps and the
    backend it steps on ("c", or e.g. "warp (cuda)")."""

    job: str
    stored: bool
    estimated_steps: int
    backend: str = "c"


def plan(specs: Sequence[JobSpec], store: str | Path) -> list[PlannedJob]:
    """Every job (with the policy jobs evaluation jobs need), whether the store holds it, and its
    estimated physics steps."""
    jobs = JobStore(store)
    return [
        PlannedJob(spec.name, jobs.has(spec), spec.estimated_steps(), spec.backend.describe())
        for spec in with_prerequisites(specs)
    ]


def run_study(config: StudyConfig, store: JobStore, options: EngineOptions) -> StudyRecord:
    """Every job of the study from `store` (computing what it lacks, as `options` say), as one record."""
    start = time.perf_counter()
    specs = config.specs()
    records, summary = run_specs(specs, store, options)
    oracle_spec = specs[-1]
    if oracle_spec.key not in records:
        raise OmniqError(f"the oracle's job failed ({summary.failed[-1].reason}); nothing to compare with")
    runs = [records[s.key] for s in specs[:-1] if s.key in records]
    order = [v.name for v in config.variants]
    runs.sort(key=lambda r: (order.index(r.variant), r.seed))
    summary.physics_steps_all_jobs = sum(r.physics_steps for r in records.values())
    summary.job_wall_s_all_jobs = round(sum(r.job_wall_s for r in records.values()), 2)
    study_wall = time.perf_counter() - start
    return StudyRecord(config_dict(config), study_wall, runs, records[oracle_spec.key], order, summary)


@contextmanager
def study_output(
    out: str | Path, store: str | Path | None = None, kind: OutputKind = STUDY_OUTPUT
) -> Iterator[tuple[Path, JobStore]]:
    """Hold `out` (and `store`, default `<out>/store`) for this process, marked as omniq's."""
    final, store_root = check_output(out, store, kind)
    with ExitStack() as locks:
        locks.enter_context(output_lock(final))
        if store_root != final / STORE_FOLDER:
            locks.enter_context(output_lock(store_root))
        created = not final.exists()
        final.mkdir(parents=True, exist_ok=True)
        (final / OUTPUT_MARKER).touch()
        try:
            yield final, JobStore(store_root)
        except BaseException:  # a run that wrote nothing (an engine that did not start) leaves no folder
            if created and [entry.name for entry in final.iterdir()] == [OUTPUT_MARKER]:
                shutil.rmtree(final, ignore_errors=True)
            raise


def reproduce(
    config: StudyConfig,
    out: str | Path,
    *,
    store: str | Path | None = None,
    options: EngineOptions | None = None,
    video: bool = True,
    study_plan: StudyPlan | None = None,
) -> Path:
    """Run the study (reusing the store's finished jobs) and write report.md, report.html, results.json
    and the figures into `out`, with the side-by-side video where there are logs and `video`. `options`
    default to `config.workers` local worker processes training `config.worlds` policy jobs each at once.
    Under `study_plan` (whose variants `config` runs), also planned.md and results.json's `planned`: its
    confirmatory contrasts, then the exploratory ones, the factorial effects and the dips
    (`omniq.study.analysis.factorial`)."""
    options = options or EngineOptions(workers=config.workers, worlds=config.worlds)
    options.check()
    with study_output(out, store) as (final, jobs):
        if config.plan_sha256 is not None:  # the plan this output is made under (omniq.study.design.plan)
            write_text(final / PLAN_FILE, config.plan_sha256 + "\n")
        earlier = computing_run(final, config)  # before results.json is replaced
        study = run_study(config, jobs, options)
        ran = study.engine
        if ran is not None and earlier is not None and not ran.computed and not ran.failed:
            ran.keep_costs(earlier)  # a re-analysis: the costs stay the computing run's
        analysis = analyse(study)
        figures = render(study, analysis, final, video=video).figures
        engine_keys = (  # this run's computing (a rerun that reuses every job computed nothing) ...
            "computed",
            "reused",
            "physics_steps",
            "bare_steps_per_s",
            "bare_steps_per_s_end",
            "workers",
            "worlds",
            "wall_time_s",
            "efficiency",
            "efficiency_end",
            "physics_steps_all_jobs",  # ... and every job's, wherever and whenever it was computed
            "job_wall_s_all_jobs",
        )
        engine = study.engine.as_dict()
        results = {
            "format_version": RESULTS_FORMAT_VERSION,
            **{key: engine.get(key) for key in engine_keys},
            "analysis": analysis.to_dict(),
            "study": study.to_dict(),
            "figures": [f.name for f in figures],
        }
        if study_plan is not None:
            planned = planned_analysis(
                study, study_plan.sha256, study_plan.contrasts, study_plan.exploratory(), study_plan.measures
            )
            results["planned"] = planned.to_dict()
            write_text(final / PLANNED_REPORT, planned_markdown(planned))
            drawn = factorial_figure(planned, final)
            results["figures"] += [drawn.name] if drawn else []
        write_text(final / "results.json", strict_json(results))
    return final


ENGINE_SETTINGS = ("workers", "worlds")  # of a study's config: how it ran, not which jobs it has


def _jobs_of(config: dict) -> dict:
    """A study's config (results.json's form) without how it ran: what decides its jobs."""
    return {k: v for k, v in config.items() if k not in ENGINE_SETTINGS}


def computing_run(folder: Path, config: StudyConfig) -> RunSummary | None:
    """The engine summary in `folder`'s results.json where it is of the same study as `config` (its
    jobs' settings; workers aside) and says what computing them cost (physics steps): the summary a
    re-analysis keeps. None where there is none, it is unreadable, or of another study."""
    if not (folder / "results.json").is_file():
        return None
    try:
        study = load_results(folder)["study"]
        earlier = RunSummary.from_dict(study["engine"])
        same = _jobs_of(study["config"]) == _jobs_of(json.loads(strict_json(config_dict(config))))
    except (OmniqError, KeyError, TypeError, ValueError, AttributeError):
        return None
    return earlier if same and earlier.physics_steps else None


def _found_log(log: str, folder: Path) -> str:
    """`log`, or where it lies in `folder`'s own store when the study was moved (results.json keeps
    each log's path in the store it was computed in: <store>/jobs/<job>/logs/<set>.mcap)."""
    path = Path(log)
    if not log or path.is_file() or len(path.parts) < 4 or path.parts[-4] != "jobs":
        return log
    moved = folder / STORE_FOLDER / Path(*path.parts[-4:])
    return str(moved) if moved.is_file() else log


def _relocated(study: StudyRecord, folder: Path) -> StudyRecord:
    def job(record: JobRecord) -> JobRecord:
        return replace(record, sets=[replace(s, log=_found_log(s.log, folder)) for s in record.sets])

    return replace(study, runs=[job(r) for r in study.runs], oracle=job(study.oracle))


def load_results(folder: str | Path) -> dict:
    """The decoded results.json of the study output `folder`, its format version checked; OmniqError
    for a folder that holds none."""
    folder = Path(folder)
    path = folder / "results.json"
    if not folder.is_dir():
        raise OmniqError(f"{folder}: no such folder (give a study's output folder, with its results.json)")
    if not path.is_file():
        raise OmniqError(
            f"{folder} holds no results.json: not a study's output (omniq reproduce --out writes one)"
        )
    data = read_json(path, "study results")
    check_format_version(data, RESULTS_FORMAT_VERSION, path)
    return data


def load_study(folder: str | Path) -> StudyRecord:
    """The records of the study whose output `folder` holds (its results.json, with the logs of its
    own store where it was moved); OmniqError for a folder that holds no readable study."""
    folder = Path(folder)
    path = folder / "results.json"
    data = load_results(folder)
    try:
        study = StudyRecord.from_dict(data["study"])
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise OmniqError(f"{path}: not a study's results.json ({type(e).__name__}: {e})") from None
    return _relocated(study, folder)


def check_report_output(out: str | Path) -> Path:
    """Refuse, before any work, a folder `omniq report` may not write into."""
    return check_output_dir(out, REPORT_OUTPUT)


def report(
    source: str | Path, out: str | Path | None = None, *, video: bool = False
) -> tuple[Path, Rendered]:
    """Re-render the report (figures, report.md, report.html; with `video` the side-by-side video where
    the logs are) of the study in `source` into `out` (default: `source` itself), from its results.json:
    no training, no physics. A copy of results.json goes along into another `out`. A planned study's
    figure is drawn from results.json's `planned` as it stands (its analysis needs the plan)."""
    study = load_study(source)
    data = read_json(Path(source) / "results.json", "study results")
    final = check_report_output(source if out is None else out)
    elsewhere = final.resolve() != Path(source).resolve()
    with output_lock(final):
        final.mkdir(parents=True, exist_ok=True)
        if elsewhere:  # marked as omniq's (the study's own folder is one already: its results.json)
            (final / OUTPUT_MARKER).touch()
        rendered = render(study, analyse(study), final, video=video)
        if "planned" in data:
            drawn = factorial_figure(PlannedAnalysis.from_dict(data["planned"]), final)
            rendered = replace(rendered, figures=[*rendered.figures, *([drawn] if drawn else [])])
        if elsewhere:
            write_text(
                final / "results.json", strict_json({**data, "figures": [f.name for f in rendered.figures]})
            )
    return final, rendered
