"""Jobs packed into batches (`--worlds`): the same records as one job at a time (their unlogged
runs in lockstep), `batch_size` in each, grouping by what a batch must share, and a store that a
batch fills job by job once its evaluations are done."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from test_engine import BARE, NEAR, numbers, tiny_specs  # the engine tests' smallest jobs (same folder)

from omniq.errors import ConfigError
from omniq.study.run.batches import group_jobs
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import JobStore
from omniq.task.evaluation import TestSet as Targets  # (not a test class)


def test_worlds_give_the_numbers_of_one_job_at_a_time(tmp_path) -> None:
    specs = tiny_specs(seeds=3, continuation=0)
    alone, _ = run_specs(specs, JobStore(tmp_path / "alone"), EngineOptions(bare_seconds=BARE))
    batched, summary = run_specs(
        specs, JobStore(tmp_path / "batched"), EngineOptions(bare_seconds=BARE, worlds=2)
    )
    assert numbers(batched) == numbers(alone)
    assert summary.as_dict()["worlds"] == 2 and summary.computed == len(specs)
    sizes = sorted(record.batch_size for record in batched.values())
    assert sizes == [1, 1, 1, 2, 2, 2, 2]  # the oracle and one seed of each method alone
    assert {(r.backend, r.device) for r in batched.values()} == {("c", "cpu")}
    for key, record in batched.items():
        assert record.physics_steps == alone[key].physics_steps
    reused, again = run_specs(
        specs, JobStore(tmp_path / "batched"), EngineOptions(bare_seconds=BARE, worlds=2)
    )
    assert again.computed == 0 and numbers(reused) == numbers(alone)


def test_only_compatible_policy_jobs_share_a_batch() -> None:
    specs = tiny_specs(seeds=3)
    fast = replace(specs[0], training=replace(specs[0].training, budget_steps=7))
    batches = group_jobs([*specs, fast], worlds=4)
    assert [[s.label for s in b] for b in batches] == [
        ["conventional"] * 3,
        ["fuzzy"] * 3,
        ["oracle"],
        ["conventional"],  # another budget: another batch
    ]
    assert [len(b) for b in group_jobs(specs, worlds=2)] == [2, 1, 2, 1, 1]
    assert all(len(b) == 1 for b in group_jobs(specs, worlds=1))


@pytest.mark.parametrize("worlds", [0, -1, 1.5, True])
def test_bad_worlds_are_refused_before_any_work(tmp_path, worlds) -> None:
    with pytest.raises(ConfigError, match="worlds"):
        run_specs(tiny_specs(), JobStore(tmp_path / "store"), EngineOptions(bare_seconds=BARE, worlds=worlds))
    assert not (tmp_path / "store").exists()


def test_a_batch_killed_midway_leaves_the_jobs_it_had_stored(tmp_path, monkeypatch) -> None:
    """Killed in its evaluations, a batch stores none of its jobs; killed storing its second job, it
    leaves the first stored: the rerun computes only the other, and every number is what one job at
    a time gives."""
    import omniq.study.run.batches as batches

    specs = [s for s in tiny_specs(seeds=2, continuation=0) if s.label == "fuzzy"]
    store = JobStore(tmp_path / "store")

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(batches, "execute_batch", interrupt)
        with pytest.raises(KeyboardInterrupt):
            run_specs(specs, store, EngineOptions(bare_seconds=BARE, worlds=2))
    assert [store.has(s) for s in specs] == [False, False]
    real, calls = JobStore.commit, []

    def dying(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    with monkeypatch.context() as patch:
        patch.setattr(JobStore, "commit", dying)
        with pytest.raises(KeyboardInterrupt):
            run_specs(specs, store, EngineOptions(bare_seconds=BARE, worlds=2))
    assert [store.has(s) for s in specs] == [True, False]
    records, summary = run_specs(specs, store, EngineOptions(bare_seconds=BARE, worlds=2))
    assert (summary.reused, summary.computed) == (1, 1)
    alone, _ = run_specs(specs, JobStore(tmp_path / "alone"), EngineOptions(bare_seconds=BARE))
    assert numbers(records) == numbers(alone)


def _comparable(records: dict, root) -> dict:
    """Each record as JSON, but for its wall times, with the store's folder named ROOT."""
    out = {}
    for key, record in records.items():
        data = record.to_dict()
        data.pop("job_wall_s"), data.pop("batch_size")
        if data["training"] is not None:
            data["training"].pop("training_wall_s")
        out[key] = json.loads(json.dumps(data).replace(str(root), "ROOT"))
    return out


def test_a_batchs_unlogged_runs_go_together_and_give_each_jobs_record_alone(tmp_path) -> None:
    """Generated sets and the re-runs of the sets with a miss at a longer limit, for every job of a
    batch in lockstep: each record (every set's numbers, the physics steps) is the one of the job
    computed alone."""
    generated = (Targets("g1", ((0.9, -0.4), (-0.5, 0.6))), Targets("g2", ((1.4, 1.1),)))
    far = (*NEAR, Targets("far", ((-1.9, -1.9),)))  # too far for 2 s: a miss, run again
    specs = [
        replace(
            s,
            task=replace(s.task, target_time_limit=2.0),
            test_sets=far,
            generated_sets=generated,
            long_limit=4.0,
        )
        for s in tiny_specs(seeds=2, continuation=0)
    ]
    stores = {name: JobStore(tmp_path / name) for name in ("alone", "batched")}
    alone, _ = run_specs(specs, stores["alone"], EngineOptions(bare_seconds=BARE))
    batched, _ = run_specs(specs, stores["batched"], EngineOptions(bare_seconds=BARE, worlds=2))
    assert _comparable(batched, stores["batched"].root) == _comparable(alone, stores["alone"].root)
    assert sorted(r.batch_size for r in batched.values()) == [1, 2, 2, 2, 2]
    assert all(r.long_sets and len(r.generated_sets) == 2 for r in alone.values())


def test_jobs_of_another_backend_or_device_never_share_a_batch() -> None:
    from omniq.sim.backends import Backend

    specs = [s for s in tiny_specs(seeds=2) if s.label == "conventional"]
    on = [replace(s, backend=b) for b in (Backend(), Backend("warp"), Backend("warp", "cuda")) for s in specs]
    batches = group_jobs(on, worlds=8)
    assert [[s.backend for s in b] for b in batches] == [
        [Backend()] * 2,
        [Backend("warp")] * 2,
        [Backend("warp", "cuda")] * 2,
    ]


def test_a_batch_runs_on_its_jobs_backend(tmp_path, monkeypatch) -> None:
    """A worker computes a Warp job with MuJoCo Warp selected, and leaves the backend as it was."""
    import omniq.study.run.batches as batches
    from omniq.sim import backends
    from omniq.sim.backends import Backend

    monkeypatch.setattr(backends, "warp_installed", lambda: True)
    seen = []
    monkeypatch.setattr(batches, "compute", lambda spec, root: seen.append(backends.selected()) or "x")
    warp, before = replace(tiny_specs()[0], backend=Backend("warp")), backends.selected()
    assert batches.compute_batch((warp,), str(tmp_path)) == ["x"]
    assert seen == [Backend("warp")] and backends.selected() == before
