"""Physics-bound efficiency of a small study: 6 jobs on 2 worker processes, in a fresh job store.

Run: PYTHONPATH=src python experiments/study_efficiency.py [LABEL]
(run it alternately from two checkouts to compare them; it prints one JSON line)
"""

import json
import sys
import tempfile
from pathlib import Path

from omniq.study.base.jobspec import JobSpec
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import JobStore
from omniq.task.env import TaskConfig
from omniq.task.evaluation import shipped_test_sets
from omniq.task.training import TrainingConfig


def main() -> None:
    task, sets = TaskConfig(), tuple(shipped_test_sets()[:1])
    specs = [
        JobSpec(m, s, task, sets, TrainingConfig(method=m, seed=s, max_episodes=15, continuation_episodes=3))
        for m in ("conventional", "fuzzy", "fql")
        for s in (0, 1)
    ]
    with tempfile.TemporaryDirectory() as root:
        _, summary = run_specs(specs, JobStore(Path(root) / "store"), EngineOptions(workers=2))
    shown = ("computed", "physics_steps", "bare_steps_per_s", "wall_time_s", "efficiency")
    print(sys.argv[1] if len(sys.argv) > 1 else "", json.dumps({k: summary.as_dict()[k] for k in shown}))


if __name__ == "__main__":
    main()
