"""What names a job's result: the key of a JobSpec (omniq.study.base.jobspec)."""

from __future__ import annotations

from dataclasses import replace


def test_later_settings_keep_the_keys_of_jobs_stored_before_them() -> None:
    from omniq.study.design.study import StudyConfig
    from omniq.task.env import TaskConfig

    spec = StudyConfig().specs()[0]
    identity = spec.identity()
    assert "goal_radius" not in identity["task"] and "distance_breakpoints" not in identity["training"]
    wider = replace(spec, training=replace(spec.training, distance_breakpoints=(3, 7)))
    tighter = replace(spec, task=TaskConfig(goal_radius=0.4))
    assert len({spec.key, wider.key, tighter.key}) == 3
    assert wider.identity()["training"]["distance_breakpoints"] == [3.0, 7.0]


def test_the_shipped_default_studys_jobs_keep_their_keys() -> None:
    """Every job of today's default study is found in findings/default/store under the name it was
    stored with, its identity that job.json's, and each job.json's key is the hash of its identity."""
    import hashlib
    import json
    from pathlib import Path

    from omniq.study.base.jobspec import KEY_LENGTH
    from omniq.study.design.study import StudyConfig

    jobs = Path(__file__).resolve().parents[3] / "findings" / "default" / "store" / "jobs"
    stored = {folder.name: json.loads((folder / "job.json").read_text()) for folder in jobs.iterdir()}
    specs = StudyConfig().specs()
    assert {spec.name for spec in specs} == set(stored)  # 5 variants x 12 seeds and the oracle
    for spec in specs:
        identity = stored[spec.name]["identity"]
        assert spec.identity() == identity and "backend" not in identity
        text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
        assert spec.name.endswith("-" + hashlib.sha256(text.encode()).hexdigest()[:KEY_LENGTH])


def test_a_warp_job_has_a_key_of_its_own_on_each_device() -> None:
    from omniq.sim.backends import Backend
    from omniq.study.design.study import StudyConfig

    spec, oracle = StudyConfig().specs()[0], StudyConfig().specs()[-1]
    for job in (spec, oracle):
        on_cpu, on_cuda = replace(job, backend=Backend("warp")), replace(job, backend=Backend("warp", "cuda"))
        assert len({job.key, on_cpu.key, on_cuda.key}) == 3
        assert on_cuda.identity()["backend"] == {"name": "warp", "device": "cuda"}
        assert replace(job, backend=Backend("c", "cpu")).key == job.key
    config = replace(StudyConfig(), backend=Backend("warp"))
    assert {s.backend for s in config.specs()} == {Backend("warp")}
    evaluation = next(s for s in config.specs() if s.policy is not None)
    assert evaluation.policy.backend == Backend("warp")  # the tables it runs were trained on Warp too
