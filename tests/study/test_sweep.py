"""`omniq sweep`: specs refused naming the field, cells, a small sweep that resumes after an interruption
and gives the same numbers on Ray, and a cell whose physics fails shown as failed, never as a result.
The sweeps here are the smallest that exercise it: one seed, three curriculum episodes, one continuation
episode, test set 1 with a 2 s limit per target."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from omniq.errors import ConfigError
from omniq.study.design.sweep import Cell, load_sweep, parse_sweep
from omniq.study.report.sweep import write_sweep
from omniq.study.run.engine import EngineOptions
from omniq.study.run.store import JobStore
from omniq.study.sweeping import run_sweep

BARE = 0.05  # s of each bare-rate measurement (a sweep measures 2 s before and after its jobs)
SRC = str(Path(__file__).resolve().parents[2] / "src")
FIXED = {"max_episodes": 3, "continuation_episodes": 1, "target_time_limit": 2.0}


def small(**changes) -> dict:
    spec = {
        "name": "small",
        "methods": ["conventional", "fuzzy"],
        "seeds": 1,
        "test_sets": ["Test1"],
        "fixed": dict(FIXED),
        "grids": [{"eval.floor_friction": [0.3]}],
    }
    return {**spec, **changes}


def write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(data))
    return path


def numbers(results: dict) -> list:
    return [(c["label"], c["methods"], c["failed"]) for c in results["cells"]]


@pytest.mark.parametrize(
    "change, message",
    [
        ({"methods": ["bogus"]}, "methods must be a non-empty list of conventional, fuzzy"),
        ({"methods": ["fuzzy", "fuzzy"]}, "methods names 'fuzzy' twice"),
        ({"seeds": 0}, r"seeds must lie in \[1, 100\], got 0"),
        ({"seeds": True}, r"seeds must be a whole number in \[1, 100\], got True"),
        ({"grids": [{"warp_speed": [1]}]}, "unknown key 'grids\\[0\\].warp_speed'; known: control_period"),
        ({"grids": [{"eval.max_speed": [0.4]}]}, "unknown key 'grids\\[0\\].eval.max_speed'"),
        ({"grids": [{"control_period": []}]}, r"grids\[0\].control_period must be a non-empty list"),
        (
            {"grids": [{"control_period": ["slow"]}]},
            r"grids\[0\].control_period must be a number, got 'slow'",
        ),
        ({"fixed": {"max_episodes": 2.5}}, "fixed.max_episodes must be a whole number, got 2.5"),
        ({"grid": {"control_period": [0.5]}}, "either grid or grids"),
        ({"colour": "red"}, "unknown key 'colour'"),
        ({"test_sets": ["Test9"]}, "test_sets must be a non-empty list of Test1"),
        ({"log": "yes"}, "log must be true or false, got 'yes'"),
    ],
)
def test_bad_specs_are_refused_naming_the_field(change, message) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_sweep(small(**change), "spec.json")


def test_a_setting_the_simulator_refuses_fails_before_any_work(tmp_path) -> None:
    load_sweep(write(tmp_path, small(grids=[{"control_period": [0.24, 0.3]}])))  # 60 and 75 steps of 4 ms
    path = write(tmp_path, small(grids=[{"control_period": [0.25]}]))  # 62.5 steps
    with pytest.raises(ConfigError, match="whole number of physics steps"):
        load_sweep(path)
    path = write(tmp_path, small(grids=[{"floor_friction": [9.0]}]))
    with pytest.raises(ConfigError, match="floor_friction"):
        load_sweep(path)


def test_cells_are_the_union_of_grid_products() -> None:
    spec = parse_sweep(
        small(grids=[{"control_period": [0.24, 0.5], "continuation_episodes": [0, 1]}, {"latency_s": [0.1]}]),
        "spec.json",
    )
    labels = [c.label for c in spec.cells()]
    # the fixed continuation (1) is no change; the default control period (0.5) neither, but the
    # cell stays apart where another parameter changes
    assert labels == [
        "nominal",
        "control_period=0.24, continuation_episodes=0",
        "control_period=0.24",
        "continuation_episodes=0",
        "latency_s=0.1",
    ]
    assert Cell((("latency_s", 0.1),)).value("control_period", spec.fixed) == 0.5


def test_membership_functions_and_the_goal_radius_are_parameters() -> None:
    spec = parse_sweep(
        small(grids=[{"distance_breakpoints": [[2, 6], [3, 8]]}, {"goal_radius": [0.4]}]), "spec.json"
    )
    assert [c.label for c in spec.cells()] == ["nominal", "distance_breakpoints=3,8", "goal_radius=0.4"]
    nominal, wider, tighter = (spec.cell_specs(c)[0]["fuzzy"][0] for c in spec.cells())
    assert wider.training.partition().distance_breakpoints == (3.0, 8.0)
    assert tighter.task.goal_radius == 0.4 and tighter.training.task.goal_radius == 0.4
    assert len({nominal.key, wider.key, tighter.key}) == 3
    with pytest.raises(ConfigError, match="distance_breakpoints must be 2 numbers"):
        parse_sweep(small(grids=[{"distance_breakpoints": [[2, 4, 6]]}]), "spec.json").all_specs()


def test_deployment_cells_evaluate_the_nominal_policies() -> None:
    spec = parse_sweep(small(), "spec.json")
    nominal, faulty = spec.cells()
    (base,), _ = (spec.cell_specs(nominal)[0]["fuzzy"], None)
    (evaluation,) = spec.cell_specs(faulty)[0]["fuzzy"]
    assert evaluation.kind == "evaluation" and evaluation.policy.key == base.key
    assert (
        evaluation.task.faults.floor_friction == 0.3 and evaluation.training.task.faults.floor_friction == 1.0
    )


@pytest.mark.slow
def test_a_small_sweep_resumes_and_gives_the_same_numbers_on_ray(tmp_path) -> None:
    spec = load_sweep(write(tmp_path, small()))
    result = run_sweep(spec, JobStore(tmp_path / "whole"), EngineOptions(workers=1, bare_seconds=BARE))
    whole = result.to_dict()
    assert whole["engine"]["computed"] == 6  # 2 policies, 2 evaluations on the faulty robot, 2 oracles
    nominal, faulty = whole["cells"]
    ratio = nominal["methods"]["fuzzy"]["continued"]["ratio_to_conventional"]
    expected = "faster" if ratio["high"] < 1 else "slower" if ratio["low"] > 1 else "undecided"
    assert ratio["decision"] == expected and ratio["low"] <= ratio["point"] <= ratio["high"]
    assert faulty["methods"]["oracle"]["continued"]["normalised_iqm"]["point"] == 1.0

    interrupted = JobStore(tmp_path / "resumed")

    def stop_after_two(done: int, total: int, what: str) -> None:
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, interrupted, EngineOptions(workers=1, progress=stop_after_two, bare_seconds=BARE))
    resumed = run_sweep(spec, interrupted, EngineOptions(workers=1, bare_seconds=BARE)).to_dict()
    assert resumed["engine"]["reused"] == 2 and resumed["engine"]["computed"] == 4
    assert numbers(resumed) == numbers(whole)

    pytest.importorskip("ray")
    on_ray = run_sweep(
        spec, JobStore(tmp_path / "ray"), EngineOptions(workers=2, engine="ray", bare_seconds=BARE)
    ).to_dict()
    assert on_ray["engine"]["engine"] == "ray" and numbers(on_ray) == numbers(whole)

    figures = write_sweep(result, tmp_path / "out")
    assert (tmp_path / "out" / "sweep.md").is_file() and all(f.stat().st_size > 10_000 for f in figures)
    assert "re-evaluate the same policies" in (tmp_path / "out" / "sweep.md").read_text()  # eval. cells


@pytest.mark.slow
def test_a_cell_whose_physics_fails_is_shown_failed_and_computed_again(tmp_path) -> None:
    """3 kg 0.1 m off centre moves the centre of mass outside the wheels' triangle: the robot tips."""
    tipping = {"payload_kg": [3.0], "payload_offset_m": [[0.1, 0.05]]}
    spec = load_sweep(write(tmp_path, small(methods=["conventional"], grids=[tipping], nominal=False)))
    store = JobStore(tmp_path / "store")
    result = run_sweep(spec, store, EngineOptions(workers=1, bare_seconds=BARE))
    first = result.to_dict()
    (cell,) = first["cells"]
    (failure,) = cell["failed"]  # the learner tips over while it explores; the oracle's pursuit does not
    assert failure.startswith("conventional seed 0: physics unstable at t=") and "tilted" in failure
    assert "conventional" not in cell["methods"] and "oracle" in cell["methods"]
    assert first["engine"]["computed"] == 1 and len(first["engine"]["failed"]) == 1
    assert store.failure(spec.cell_specs(spec.cells()[0])[0]["conventional"][0]).startswith(
        "physics unstable"
    )
    write_sweep(result, tmp_path / "out")
    assert "FAILED: conventional seed 0: physics unstable" in (tmp_path / "out" / "sweep.md").read_text()
    again = run_sweep(spec, store, EngineOptions(workers=1, bare_seconds=BARE)).to_dict()
    assert again["engine"]["reused"] == 1 and len(again["engine"]["failed"]) == 1  # tried again


@pytest.mark.slow
def test_the_command_line(tmp_path) -> None:
    path = write(tmp_path, small(methods=["conventional"], nominal=True, grids=[{"latency_s": [0.1]}]))
    env = {"PYTHONPATH": SRC, "PATH": "/usr/bin:/bin"}
    run = [sys.executable, "-m", "omniq", "sweep", str(path), "--out", str(tmp_path / "out")]
    dry = subprocess.run([*run, "--dry-run"], capture_output=True, text=True, env=env, timeout=120)
    assert dry.returncode == 0 and "4 jobs, 0 already in the store" in dry.stdout
    bad = subprocess.run([*run, "--address", "auto"], capture_output=True, text=True, env=env, timeout=120)
    assert bad.returncode == 2 and bad.stderr.strip().endswith("--address needs --engine ray")
    done = subprocess.run(
        [*run, "--quiet", "--workers", "1"], capture_output=True, text=True, env=env, timeout=300
    )
    assert done.returncode == 0, done.stderr
    results = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert [c["label"] for c in results["cells"]] == ["nominal", "latency_s=0.1"]
    assert (tmp_path / "out" / "sweep_1_latency_s.png").is_file()
    again = subprocess.run(
        [*run, "--quiet", "--workers", "1"], capture_output=True, text=True, env=env, timeout=300
    )
    assert again.returncode == 0, again.stderr
    engine = json.loads((tmp_path / "out" / "sweep.json").read_text())["engine"]
    assert engine["computed"] == 0 and engine["costs_kept"]  # a re-analysis keeps the computing run's costs
    assert engine["physics_steps"] == results["engine"]["physics_steps"] > 0
    assert engine["wall_time_s"] == results["engine"]["wall_time_s"]
