"""Speed-up of the study from 1 to 2 worker processes, measured on the same small configuration.

Run: python experiments/worker_speedup.py
"""

import tempfile
import time
from dataclasses import replace

from omniq.study.jobs import MAIN, StudyConfig, run_study

CONFIG = replace(
    StudyConfig(seeds=2, test_sets=("Test1",), max_episodes=60, continuation_episodes=10), variants=MAIN
)


def main() -> None:
    timings = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            run_study(replace(CONFIG, workers=workers), out)
            timings[workers] = time.perf_counter() - start
        print(f"{workers} worker(s): {timings[workers]:.1f} s for {len(CONFIG.jobs())} policies")
    print(f"speed-up 1 -> 2 workers: {timings[1] / timings[2]:.2f}x")


if __name__ == "__main__":  # worker processes import this file
    main()
