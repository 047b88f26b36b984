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
