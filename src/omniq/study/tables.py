"""Text tables in the paper's layout (Tables V-VIII)."""

from __future__ import annotations

from collections.abc import Sequence

from omniq.errors import OmniqError
from omniq.learning.agents import greedy_table
from omniq.learning.fuzzy import FuzzyPartition
from omniq.task.training import Policy


def policy_label(policy: Policy) -> str:
    """Short column header: method, blend where it matters, seed."""
    c = policy.config
    blend = "" if c.method == "conventional" else f"/{c.blend}"
    return f"{c.method}{blend} s{c.seed}"


def policy_table(policies: Sequence[Policy]) -> str:
    """Greedy action per state, one column per policy (Markdown), FIN for S1."""
    partitions = {p.config.partition() for p in policies}
    if len(partitions) != 1:
        raise OmniqError("policies with different state grids cannot share one table")
    partition: FuzzyPartition = partitions.pop()
    columns = [greedy_table(p.q) for p in policies]
    header = "| state | " + " | ".join(policy_label(p) for p in policies) + " |"
    rule = "|---|" + "---|" * len(policies)
    rows = [
        f"| {partition.state_name(s)} | " + " | ".join(col[s] for col in columns) + " |"
        for s in range(partition.n_states)
    ]
    return "\n".join([header, rule, *rows])
