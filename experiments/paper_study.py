"""The paper's study end to end, step by step: what `omniq reproduce` runs (omniq.study.reproduce).

Run: python experiments/paper_study.py [SEEDS] [OUT]   (defaults: 5 seeds, results/)
"""

import json
import sys
from pathlib import Path

from omniq.study.analysis.summary import analyse
from omniq.study.design.study import StudyConfig
from omniq.study.report.figures import all_figures
from omniq.study.report.study import write_report
from omniq.study.reproduce import run_study
from omniq.study.run.store import JobStore

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 5
OUT = Path(sys.argv[2] if len(sys.argv) > 2 else "results")


def main() -> None:
    # 1. The study: conventional, fuzzy and FQL (fixed-speed blend) on SEEDS seeds; the literal blend of
    #    eq. (2) and fuzzy's max-component blend on 2; conventional Q-learning on finer crisp grids
    #    (64, 256 states) on 1.
    if OUT.exists():
        sys.exit(f"{OUT} exists: remove it or name another folder (omniq reproduce replaces it safely)")
    config = StudyConfig(seeds=SEEDS)
    print(f"{len(config.jobs())} policies on {config.workers} workers")

    # 2. Every policy: curriculum training, the 4 test sets with MCAP logs (at the end of the curriculum
    #    and after the continuation), smoothness from the logs; each job kept in a job store.
    store = JobStore(OUT / "store")
    study = run_study(config, store, progress=lambda done, total, what: print(f"[{done}/{total}] {what}"))

    # 3. Statistics: per method the score normalised by the oracle (IQM over seeds x sets) with
    #    whole-policy bootstrap intervals, ratios and probability of improvement against conventional,
    #    success rates, smoothness with intervals, the spread of 5-seed studies.
    analysis = analyse(study)

    # 4. Figures and the report (Tables V-VIII beside the paper's numbers).
    figures = all_figures(study, analysis, OUT)
    (OUT / "results.json").write_text(
        json.dumps(
            {"analysis": analysis.to_dict(), "study": study.to_dict(), "figures": [f.name for f in figures]},
            indent=1,
        )
    )
    print(write_report(study, analysis, OUT, [f.name for f in figures]))


if __name__ == "__main__":  # worker processes import this file; only the main process runs the study
    main()
