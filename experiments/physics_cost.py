"""Where a study job's time goes, on one core: MuJoCo's own stepping versus the Python around it.

Runs one default policy job (fuzzy, seed 0: the curriculum, 100 continuation episodes, both
protocols through the 4 test sets, MCAP logs) in this process with MuJoCo's stepping timed (thread
CPU time inside the rollouts of `omniq.sim.stepping`, its `Rollout.cpu_seconds`; no other stepping
happens in a job), and the bare loop of `omniq.sim.steprate` before and after. It prints, in steps/s:

- bare: `bare_step_rate`, the robot driving a settled twist (the study's physics bound);
- in-job mj_step: the job's physics steps / the CPU time spent stepping in MuJoCo (the same
  robot, but accelerating, turning and stopping as the policies command);
- job: the job's physics steps / its CPU time (everything: learning, goal checks, logs).

bare / in-job mj_step is what the robot's own motion costs beyond the bound; in-job mj_step / job
is the share of the job's time that is MuJoCo. Run it on an idle machine:

    PYTHONPATH=src python experiments/physics_cost.py [--no-log]
"""

import json
import sys
import tempfile
import time
from pathlib import Path

from omniq.sim.stepping import Rollout
from omniq.sim.steprate import bare_step_rate
from omniq.study.design.study import MAIN, StudyConfig
from omniq.study.run.execute import execute


def main() -> None:
    log = "--no-log" not in sys.argv
    before = bare_step_rate(seconds=5.0)
    spec = StudyConfig(seeds=1, variants=MAIN[1:2], log=log).specs()[0]
    with tempfile.TemporaryDirectory() as folder:
        inside, start = Rollout.cpu_seconds, time.thread_time()
        record = execute(spec, Path(folder))
        cpu, inside = time.thread_time() - start, Rollout.cpu_seconds - inside
    after = bare_step_rate(seconds=5.0)
    steps = record.physics_steps
    result = {
        "log": log,
        "physics_steps": steps,
        "bare_steps_per_s": round((before + after) / 2),
        "bare_drift": round(after / before - 1, 3),
        "in_job_mj_step_steps_per_s": round(steps / inside),
        "job_steps_per_s": round(steps / cpu),
        "mj_step_share_of_job": round(inside / cpu, 3),
        "motion_cost": round((before + after) / 2 / (steps / inside), 3),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
