"""`omniq tune`: each method's Q-learning hyperparameters tuned on the validation sets."""

from __future__ import annotations

import argparse

from omniq.cli.common import backend_option, chosen_backend, model_option
from omniq.cli.study import WARP_ESTIMATE, _job_bar, add_engine_arguments, cost_estimate, engine_options
from omniq.files import strict_json


def _describe(spec, store, workers: int) -> str:  # spec: TuneSpec (imported late: no mujoco at startup)
    """--dry-run: every trial (grid) or the rounds (tpe), what the store holds, an estimate of the rest."""
    from omniq.study.design.rescoring import tuning_trials
    from omniq.study.run.store import JobStore

    jobs = JobStore(store)
    methods = f"{len(spec.methods)} method{'s' if len(spec.methods) > 1 else ''}"
    if spec.sampler == "grid":
        trials = tuning_trials(spec)
        head = (
            f"{len(trials)} trials ({methods} x {len(trials) // len(spec.methods)}, the defaults' among them)"
        )
    else:
        from omniq.study.tuning import first_round

        trials = first_round(spec)
        rounds = -(-spec.trials // spec.batch)
        head = (
            f"tpe (seed {spec.seed}): the first of {rounds} round(s), {len(trials)} trials "
            f"({methods} x {min(spec.batch, spec.trials)}); the later rounds follow the scores"
        )
    lines = [f"backend: {spec.backend.describe()} (every job)"]
    lines.append(f"{'trial':<70} {'key':<16} {'stored':>7} {'est. steps':>12}")
    steps, stored, total = 0, 0, 0
    seen: set[str] = set()
    for trial in trials:
        held = sum(jobs.has(j) for j in trial.jobs)
        todo = sum(j.estimated_steps() for j in trial.jobs if not jobs.has(j) and j.key not in seen)
        seen.update(j.key for j in trial.jobs)
        steps, stored, total = steps + todo, stored + held, total + len(trial.jobs)
        lines.append(f"{trial.label:<70} {trial.key:<16} {held:>3}/{len(trial.jobs):<3} {todo:>12,}")
    lines.append(
        f"{head}, {total} jobs, {stored} already in the store; to compute: "
        + cost_estimate(steps, workers, spec.model)
    )
    if spec.sampler == "tpe":
        per_job = trials[0].jobs[0].estimated_steps()
        whole = len(spec.methods) * spec.trials * spec.seeds
        lines.append(
            f"all {spec.trials} trials per method: {whole} jobs at most, "
            + cost_estimate(per_job * whole, workers, spec.model)
        )
    lines.append(_rescoring(spec, trials, workers))
    if not spec.backend.is_c:
        lines.append(WARP_ESTIMATE)
    return "\n".join(lines)


def _rescoring(spec, trials: list, workers: int) -> str:
    """--dry-run's line on the re-scoring: its seeds, its jobs (at most: the trials follow the scores), its cost."""
    from omniq.study.design.rescoring import RESCORE_SEEDS, RESCORE_TOP, rescore_jobs, rescore_seeds

    per_method = len(trials) // len(spec.methods) if spec.sampler == "grid" else spec.trials
    jobs = rescore_jobs(spec, per_method)
    seeds = rescore_seeds(spec)
    return (
        f"then re-scoring: each method's top {RESCORE_TOP} on {RESCORE_SEEDS} fresh seeds ({seeds[0]}..{seeds[-1]}), "
        f"{jobs} jobs at most, "
        + cost_estimate(jobs * trials[0].jobs[0].estimated_steps(), workers, spec.model)
    )


def _cmd_tune(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from omniq.study.design.tuning import load_tune
    from omniq.study.report.tuning import write_tuning
    from omniq.study.reproduce import check_output, study_output
    from omniq.study.run.tuning import check_optuna
    from omniq.study.tuning import TUNE_OUTPUT, planned_jobs, run_tuning

    options = engine_options(args)
    _, store = check_output(args.out, args.store, TUNE_OUTPUT)
    spec = replace(load_tune(args.spec, args.model), backend=chosen_backend(args))
    if spec.sampler == "tpe":
        check_optuna()
    if args.dry_run:
        print(_describe(spec, store, options.workers))
        return 0
    with _job_bar(planned_jobs(spec), f"tune {spec.name}", args.quiet or args.json) as progress:
        with study_output(args.out, args.store, TUNE_OUTPUT) as (out, jobs):
            results = run_tuning(spec, jobs, options.with_progress(progress))
            write_tuning(results, out)
    if args.json:
        methods = {method: entry.to_dict() for method, entry in results.methods.items()}
        print(strict_json({"tune": str(out / "tune.json"), "methods": methods}, indent=None))
        return 0
    for method, entry in results.methods.items():
        best = entry.best
        if best is None:
            print(f"{method}: no trial scored")
            continue
        values = ", ".join(f"{k}={v:.4g}" for k, v in best.trial.values.items())
        values += " (the defaults)" if best.trial.is_default else ""
        interval, again = best.interval, best.rescore
        shown = f" [{interval.low:.3f}, {interval.high:.3f}]" if interval else f" ({best.interval_note})"
        default = entry.default
        versus = f"; the defaults' selection score {default.score:.3f}" if default else ""
        print(
            f"{method}: {values}: re-score {again.score:.3f}{shown}, success {again.success:.0%} "
            f"(selection score {best.trial.score:.3f}{versus})"
        )
    print(f"tune: {out / 'tune.json'}")
    return 0


def add_tune(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tune",
        parents=[model_option(), backend_option()],
        help="tune each method's learning rate, discount and exploration on the validation sets",
        description="Tune the Q-learning hyperparameters (learning rate, discount, the epsilon schedule) of "
        "each method SPEC names, with the same training settings (so the same budget) for every method: a trial "
        "is one method with one set of values, trained with every seed of the spec and scored on the validation "
        "sets (seed 2, disjoint from the test sets) by its mean SCT over seeds x sets. The grid sampler runs "
        "every combination; the tpe sampler (Optuna, pip install -e '.[tune]') proposes trials in rounds. Every "
        "job goes through the study's job store (an interrupted tuning resumes; the same spec gives the same "
        "trials) and engine. Each method's defaults are always one of its trials, and its top 3 trials are "
        "re-scored on 5 fresh seeds: its best is the highest re-score. Writes trials.json (every trial), "
        "tune.json (each method's best values, selection score and re-score) "
        "and sensitivity.png into --out. The spec's format: omniq.study.design.tuning's docstring; shipped "
        "specs: experiments/tune/.",
    )
    p.add_argument("spec", help="the tuning spec file (JSON, or TOML on Python 3.11+)")
    p.add_argument(
        "--out",
        default="tune",
        help="output folder (default tune/): trials.json, tune.json, sensitivity.png, and the job store "
        "unless --store says otherwise",
    )
    p.add_argument(
        "--store",
        default=None,
        help="job store to read finished jobs from and add new ones to (default <out>/store); it may be "
        "shared with studies and sweeps",
    )
    add_engine_arguments(p)
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the trials (the grid's; tpe's rounds), what the store holds, and an estimate; run nothing",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--json", action="store_true", help="print one JSON object (tune.json's methods) instead of text"
    )
    p.set_defaults(run=_cmd_tune)
