"""`omniq policy-table`: the greedy action per state of several policies side by side (Tables V, VI)."""

from __future__ import annotations

from collections.abc import Sequence

from omniq.errors import OmniqError
from omniq.learning.fuzzy import FuzzyPartition
from omniq.task.training import Policy


def policy_label(policy: Policy) -> str:
    """Short column header: method, blend where it matters, seed."""
    c = policy.config
    blend = "" if c.method in ("conventional", "tiles") else f"/{c.blend}"
    return f"{c.method}{blend}{'' if c.n_actions == 6 else f' {c.n_actions}a'} s{c.seed}"


def action_table(
    labels: Sequence[str], columns: Sequence[Sequence[str]], partition: FuzzyPartition
) -> list[str]:
    """Markdown rows: one row per state, one column of greedy action names per policy."""
    header = "| state | " + " | ".join(labels) + " |"
    rule = "|---|" + "---|" * len(labels)
    rows = [
        f"| {partition.state_name(s)} | " + " | ".join(col[s] for col in columns) + " |"
        for s in range(partition.n_states)
    ]
    return [header, rule, *rows]


def policy_table(policies: Sequence[Policy]) -> str:
    """Greedy action per state, one column per policy (Markdown), FIN for S1."""
    partitions = {p.config.partition() for p in policies}
    if len(partitions) != 1:
        raise OmniqError("policies with different state grids cannot share one table")
    partition: FuzzyPartition = partitions.pop()
    columns = [p.greedy_names() for p in policies]  # per state (tiles: at the cell centres)
    return "\n".join(action_table([policy_label(p) for p in policies], columns, partition))
