"""Which states make a policy fail: put one state's Q row of a failing policy into a working one of
the same learner and partition, state by state, and score each result on the validation sets.

For every state whose greedy action differs between the two, the working policy gets that state's
row from the failing one and runs greedily through the first --sets validation sets (seed 2, the
learning curves' sets: `omniq.task.target_sets`); the table gives the score (mean SCT) and the
targets reached, and each row's spread (its largest minus its smallest Q value), so a state whose
values have flattened shows. Used for the README's dip of fuzzy-16 (seed 2 at 120,000 steps):

    omniq train --method fuzzy --seed 2 --budget-steps 120000 --checkpoint-every 10000 --no-log \\
        --out dip-120k
    python experiments/archive/swap_rows.py dip-120k study-store/jobs/fuzzy-16-seed2-.../policy

Tabular policies only (conventional, fuzzy, fql). Prints a markdown table; about 4 s per state
on a free core.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from omniq.errors import OmniqError
from omniq.learning.agents import Agent
from omniq.task.evaluation import TestSet, evaluate
from omniq.task.target_sets import shipped_generated_sets
from omniq.task.training import Policy, load_policy


def score(agent: Agent, sets: list[TestSet], policy: Policy) -> tuple[float, int, int]:
    """Mean SCT over `sets`, targets reached and shown, greedily, on the policy's task."""
    task, model = policy.config.task, policy.config.model
    results = [evaluate(agent, s, task=task, model=model, seed=policy.config.seed) for s in sets]
    return (
        float(np.mean([r.sct for r in results])),
        sum(r.reached for r in results),
        sum(r.targets for r in results),
    )


def swap_table(failing: Policy, working: Policy, sets: list[TestSet]) -> list[str]:
    """The markdown table: the two policies, then the working one with each differing row swapped in."""
    names = working.agent().actions.names
    bad, good = failing.q, working.q
    lines = [
        "| policy | greedy (working -> failing) | row spread (working / failing) | score | reached |",
        "|---|---|---|---:|---:|",
    ]
    for label, policy in (("working", working), ("failing", failing)):
        value, reached, shown = score(policy.agent(), sets, policy)
        lines.append(f"| {label} | | | {value:.3f} | {reached}/{shown} |")
    for state in np.flatnonzero(bad.argmax(axis=1) != good.argmax(axis=1)):
        agent = working.agent()
        agent.q[state] = bad[state]
        value, reached, shown = score(agent, sets, working)
        flip = f"{names[good[state].argmax()]} -> {names[bad[state].argmax()]}"
        spread = f"{np.ptp(good[state]):.2f} / {np.ptp(bad[state]):.2f}"
        lines.append(
            f"| working with S{state + 1}'s failing row | {flip} | {spread} | {value:.3f} | {reached}/{shown} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("failing", help="policy folder of the failing policy")
    parser.add_argument("working", help="policy folder of a working one (the same learner and partition)")
    parser.add_argument(
        "--sets", type=int, default=4, help="validation sets to score on, in [1, 16] (default 4)"
    )
    args = parser.parse_args(argv)
    if not 1 <= args.sets <= 16:
        print(f"swap_rows: --sets must be in [1, 16], got {args.sets}", file=sys.stderr)
        return 2
    try:
        failing, working = load_policy(args.failing), load_policy(args.working)
    except OmniqError as exc:
        print(f"swap_rows: {exc}", file=sys.stderr)
        return 2
    if failing.config.parameters_file != "q_table.npz" or failing.q.shape != working.q.shape:
        print(
            "swap_rows: needs two Q tables of one shape (tabular policies of one partition)", file=sys.stderr
        )
        return 2
    sets = shipped_generated_sets("validation")[: args.sets]
    print("\n".join(swap_table(failing, working, sets)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
