"""Speed-up of the study from 1 to 2 worker processes, measured in one run on the same small
configuration, with each run's physics-bound efficiency (physics steps / (bare steps/s x workers) /
wall time).

Run: python experiments/worker_speedup.py [SEEDS]   (default 2 seeds of conventional, fuzzy, fql)
"""

import sys
import tempfile
from dataclasses import replace

from omniq.study.design.study import MAIN, StudyConfig
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import JobStore

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 2
CONFIG = replace(
    StudyConfig(seeds=SEEDS, test_sets=("Test1", "Test2"), max_episodes=60, continuation_episodes=10),
    variants=MAIN,
)


def main() -> None:
    timings = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            _, summary = run_specs(CONFIG.specs(), JobStore(out), EngineOptions(workers=workers))
        timings[workers] = summary.wall_time_s
        print(
            f"{workers} worker(s): {summary.wall_time_s:.1f} s for {summary.computed} jobs, "
            f"{summary.physics_steps / 1e6:.2f} M physics steps, bare {summary.bare_steps_per_s:.0f} "
            f"steps/s per worker, efficiency {summary.efficiency:.2f} (at the end's bare rate, "
            f"{summary.bare_steps_per_s_end:.0f}: {summary.efficiency_end:.2f})"
        )
    print(f"speed-up 1 -> 2 workers: {timings[1] / timings[2]:.2f}x")


if __name__ == "__main__":  # worker processes import this file
    main()
