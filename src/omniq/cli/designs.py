"""How `omniq reproduce` picks its design: a named variant set (`--variants`, `--only`), the factorial
set with its own checkpoints, or a pre-registered plan (`--plan`) that fixes variants, seeds and budget."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omniq.study.design.plan import StudyPlan
    from omniq.study.design.study import StudyConfig


def add_plan_argument(parser: argparse.ArgumentParser) -> None:
    """reproduce's --plan."""
    parser.add_argument(
        "--plan",
        default=None,
        metavar="PLAN",
        help="run the pre-registered plan PLAN (e.g. experiments/factorial/plan.json): its variants of the "
        "factorial set, seeds and budget; the results record its SHA-256, and an --out made under another "
        "plan is refused (--dry-run included)",
    )


def load_design(args: argparse.Namespace) -> StudyPlan | None:
    """The plan of --plan, checked against the flags it fixes and against --out's earlier plan (OmniqError,
    before any work); None without --plan."""
    from omniq.errors import OmniqError
    from omniq.study.design.study import DEFAULT_SET

    if args.plan is not None and (
        args.variants != DEFAULT_SET
        or args.only
        or args.seeds
        or args.budget_steps
        or args.first_seed
        or args.checkpoint_sets
    ):
        raise OmniqError(
            "--plan fixes the variants, seeds and budget: leave out --variants, --only, --seeds, "
            "--first-seed and --budget-steps"
        )
    given = args.checkpoint_every is not None or args.checkpoint_at is not None
    if (args.plan is not None or args.variants == "factorial") and given:
        raise OmniqError(
            "the factorial set has its own log-spaced checkpoints: leave out --checkpoint-every and --checkpoint-at"
        )
    if args.plan is None:
        return None
    from omniq.study.design.plan import check_plan_output, load_study_plan

    plan = load_study_plan(args.plan)
    check_plan_output(args.out, plan)
    return plan


def with_design(config: StudyConfig, args: argparse.Namespace, plan: StudyPlan | None) -> StudyConfig:
    """`config` running the factorial set (`--variants factorial`, `--only`, `--budget-steps`,
    `--first-seed`) or `plan`: variants, log-spaced checkpoints, budget, seeds."""
    from dataclasses import replace

    from omniq.cli.variants import only
    from omniq.study.design.factorial import BUDGET_STEPS, factorial_config

    if plan is not None:
        return plan.config(config)
    config = factorial_config(config, args.budget_steps or BUDGET_STEPS)
    if args.only is not None:
        config = replace(config, variants=only(config.variants, args.only, args.variants))
    return replace(config, first_seed=args.first_seed)
