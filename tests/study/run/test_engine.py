"""The study engine: jobs computed once, resumed after a kill, workers that die with the study, and
the same numbers from the local pool and from Ray. Jobs here are the smallest that exercise it:
two curriculum episodes, one continuation episode, one near target."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from omniq.errors import ConfigError, OmniqError
from omniq.study.base.jobspec import JobSpec
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import JobStore
from omniq.task import evaluation
from omniq.task.env import TaskConfig
from omniq.task.training import TrainingConfig

SRC = str(Path(__file__).resolve().parents[3] / "src")
NEAR = (evaluation.TestSet("near", ((0.7, 0.3),)),)
BARE = 0.05  # s of each bare-rate measurement (a study measures 2 s before and after its jobs)


def tiny_specs(seeds: int = 1, continuation: int = 1, log: bool = False) -> list[JobSpec]:
    task = TaskConfig()
    specs = [
        JobSpec(
            method,
            seed,
            task,
            NEAR,
            TrainingConfig(method=method, seed=seed, max_episodes=2, continuation_episodes=continuation),
            log=log,
        )
        for method in ("conventional", "fuzzy")
        for seed in range(seeds)
    ]
    return [*specs, JobSpec("oracle", 0, task, NEAR, log=log)]


def numbers(records: dict) -> dict:
    """What must not depend on how the jobs ran: Q tables, elapsed times, successes."""
    out = {}
    for key, record in records.items():
        q = None
        if record.training is not None:
            with np.load(Path(record.training.policy) / "q_table.npz") as archive:
                q = archive["q"].tolist()
        out[key] = (q, [(s.elapsed_s, s.reached) for s in record.sets + record.curriculum_sets])
    return out


def test_keys_follow_the_configuration() -> None:
    a, b = tiny_specs()[0], tiny_specs(continuation=2)[0]
    assert a.key == tiny_specs()[0].key and a.key != b.key
    assert tiny_specs(log=True)[0].key != a.key
    renamed = JobSpec("another-name", a.seed, a.task, a.test_sets, a.training, log=a.log)
    assert renamed.key == a.key  # the display name is not configuration


def test_jobs_are_computed_once_and_reused(tmp_path) -> None:
    store = JobStore(tmp_path / "store")
    specs = tiny_specs()
    first, summary = run_specs(specs, store, EngineOptions(workers=1, bare_seconds=BARE))
    assert summary.computed == 3 and summary.reused == 0 and summary.physics_steps > 0
    job_files = sorted(store.jobs_dir.glob("*/job.json"))
    stamps = [p.stat().st_mtime_ns for p in job_files]
    seen: list[str] = []
    options = EngineOptions(workers=1, progress=lambda d, t, what: seen.append(what), bare_seconds=BARE)
    again, summary = run_specs(specs, store, options)
    assert summary.computed == 0 and summary.reused == 3 and all(w.endswith("(reused)") for w in seen)
    assert [p.stat().st_mtime_ns for p in sorted(store.jobs_dir.glob("*/job.json"))] == stamps
    assert numbers(again) == numbers(first)
    # a changed configuration is computed, never served by a job that does not match it
    changed = tiny_specs(continuation=2)
    _, summary = run_specs(changed, store, EngineOptions(workers=1, bare_seconds=BARE))
    assert summary.computed == 2 and summary.reused == 1  # the oracle does not train


def test_a_store_moved_elsewhere_still_finds_every_policy(tmp_path) -> None:
    """job.json keeps no absolute path, an evaluation job's policies included (as ../<policy job>):
    a store copied to another machine's mount point loads with every path inside it."""
    from dataclasses import replace

    from omniq.sim.faults import Faults

    policy = tiny_specs()[1]
    slippery = replace(policy.task, faults=Faults(floor_friction=0.5))
    deployed = JobSpec("fuzzy", policy.seed, slippery, NEAR, policy.training, log=False, policy=policy)
    before, _ = run_specs(
        [deployed], JobStore(tmp_path / "store"), EngineOptions(workers=1, bare_seconds=BARE)
    )
    want = numbers({deployed.key: before[deployed.key]})
    for job in (tmp_path / "store" / "jobs").glob("*/job.json"):
        record = json.loads(job.read_text())["record"]
        assert not Path(record["training"]["policy"]).is_absolute(), job
    (tmp_path / "store").rename(tmp_path / "moved")
    moved = JobStore(tmp_path / "moved")
    for spec in (policy, deployed):
        training = moved.load(spec).training
        for path in (training.policy, training.curriculum_policy):
            assert Path(path).is_relative_to(tmp_path / "moved") and (Path(path) / "q_table.npz").is_file()
    assert numbers({deployed.key: moved.load(deployed)}) == want


def test_a_job_folder_holding_another_job_is_refused(tmp_path) -> None:
    store = JobStore(tmp_path / "store")
    spec = tiny_specs()[-1]
    run_specs([spec], store, EngineOptions(bare_seconds=BARE))
    path = store.folder(spec) / "job.json"
    data = json.loads(path.read_text())
    data["identity"]["task"]["max_speed"] = 0.4
    path.write_text(json.dumps(data))
    with pytest.raises(OmniqError, match="another job"):
        store.load(spec)


def test_a_foreign_folder_is_not_a_store(tmp_path) -> None:
    (tmp_path / "thesis").mkdir()
    (tmp_path / "thesis" / "tmp").mkdir()
    with pytest.raises(OmniqError, match="not an omniq job store"):
        JobStore(tmp_path / "thesis")


def test_engine_options_are_checked() -> None:
    with pytest.raises(ConfigError, match="--address needs --engine ray"):
        run_specs([], JobStore("/tmp/unused-store"), EngineOptions(address="auto"))
    with pytest.raises(ConfigError, match="unknown engine"):
        run_specs([], JobStore("/tmp/unused-store"), EngineOptions(engine="slurm"))


STUDY_SCRIPT = """
import sys
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import JobStore
sys.path.insert(0, {tests!r})
from test_engine import tiny_specs
run_specs(tiny_specs(seeds=2), JobStore({store!r}), EngineOptions(workers=2, bare_seconds={bare!r}))
"""


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads child processes from /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_a_killed_study_leaves_no_worker_and_resumes_to_the_same_numbers(tmp_path, sig) -> None:
    store_dir = tmp_path / "store"
    script = STUDY_SCRIPT.format(tests=str(Path(__file__).parent), store=str(store_dir), bare=BARE)
    env = {**os.environ, "PYTHONPATH": SRC}
    study = subprocess.Popen([sys.executable, "-c", script], env=env, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list(store_dir.glob("jobs/*/job.json")):
        assert study.poll() is None and time.monotonic() < deadline, "no job finished"
        time.sleep(0.2)
    workers = _children(study.pid)
    assert workers, "the study runs no worker processes"
    study.send_signal(sig)
    study.wait(timeout=30)
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), f"workers outlived the study after {sig!r}"
    finished = len(list(store_dir.glob("jobs/*/job.json")))
    assert 1 <= finished < 5

    store = JobStore(store_dir)
    resumed, summary = run_specs(tiny_specs(seeds=2), store, EngineOptions(workers=1, bare_seconds=BARE))
    assert summary.reused == finished and summary.computed == 5 - finished
    assert not list(store.tmp_dir.iterdir())  # the killed run's half-done work is gone
    fresh, _ = run_specs(
        tiny_specs(seeds=2), JobStore(tmp_path / "fresh"), EngineOptions(workers=1, bare_seconds=BARE)
    )
    assert numbers(resumed) == numbers(fresh)


@pytest.mark.slow
def test_ray_gives_the_numbers_of_the_local_engine(tmp_path, monkeypatch) -> None:
    pytest.importorskip("ray")
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")  # a private instance ignores it
    specs = tiny_specs()
    local, _ = run_specs(specs, JobStore(tmp_path / "local"), EngineOptions(workers=2, bare_seconds=BARE))
    on_ray, summary = run_specs(
        specs, JobStore(tmp_path / "ray"), EngineOptions(workers=2, engine="ray", bare_seconds=BARE)
    )
    assert summary.engine == "ray" and summary.computed == 3 and summary.bare_steps_per_s > 0
    assert numbers(on_ray) == numbers(local)


@pytest.mark.slow
def test_workers_use_one_thread_per_numeric_library(tmp_path) -> None:
    """The pool's workers see the thread limits (what numpy's BLAS reads when it loads)."""
    code = textwrap.dedent(
        """
        import multiprocessing, os
        from omniq.study.run.local_pool import thread_limits
        with thread_limits():
            pool = multiprocessing.get_context("spawn").Pool(1)
        print(pool.apply(os.getenv, ("OPENBLAS_NUM_THREADS",)), os.getenv("OPENBLAS_NUM_THREADS"))
        pool.close()
        """
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    result = subprocess.run(
        [sys.executable, "-c", code],
        env={**env, "PYTHONPATH": SRC},
        capture_output=True,
        text=True,
        check=True,
    )
    assert result.stdout.split() == ["1", "None"]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads child processes from /proc")
def test_a_killed_omniq_reproduce_leaves_no_worker(tmp_path) -> None:
    """The command itself, SIGKILLed once its first job is stored: no worker keeps running."""
    out = tmp_path / "study"
    env = {**os.environ, "PYTHONPATH": SRC}
    command = [sys.executable, "-m", "omniq", "reproduce", "--quick", "--workers", "2", "--no-log", "--quiet"]
    study = subprocess.Popen([*command, "--out", str(out)], env=env, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 180
    while not list(out.glob("store/jobs/*/job.json")):
        assert study.poll() is None and time.monotonic() < deadline, "no job finished"
        time.sleep(0.2)
    workers = _children(study.pid)
    study.kill()
    study.wait(timeout=30)
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert workers and not any(_alive(w) for w in workers)


@pytest.mark.slow
def test_workers_share_an_existing_empty_store(tmp_path) -> None:
    """An existing empty folder as the store, two workers opening it at once: one writability probe
    (a .omniq-probe.* file for a moment) must not make the other take it for a foreign folder."""
    (tmp_path / ".omniq-probe.x").touch()  # what another process's probe looks like, mid-probe
    JobStore(tmp_path)
    records, summary = run_specs(
        tiny_specs(seeds=2), JobStore(tmp_path), EngineOptions(workers=2, bare_seconds=BARE)
    )
    assert summary.computed == 5 and not summary.failed and len(records) == 5
