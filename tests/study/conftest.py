"""Small synthetic study records with hand-computed numbers, for the analysis and report tests.

The oracle needs 10 s on Test1 and 20 s on Test2. Two seeds per method, elapsed seconds per
(seed, set): conventional [[15, 30], [20, 40]], fuzzy [[12, 26], [14, 28]]; conventional's seed 1
misses one of the 7 targets of Test2. Normalised by the oracle: conventional [[1.5, 1.5], [2, 2]]
(IQM 1.75), fuzzy [[1.2, 1.3], [1.4, 1.4]] (IQM 1.35).
"""

from __future__ import annotations

import pytest

from omniq.logs.legs import LegShape
from omniq.logs.measures import PathMeasures
from omniq.study.base.records import EpisodeHistory, JobRecord, SetRecord, StudyRecord, TrainingRecord

SETS = ("Test1", "Test2")
ORACLE_S = (10.0, 20.0)
ELAPSED = {"conventional": [[15.0, 30.0], [20.0, 40.0]], "fuzzy": [[12.0, 26.0], [14.0, 28.0]]}
MISSED = {("conventional", 1, "Test2")}  # one of 7 targets missed


def path(
    length: float, corners: int, forced: int, steps: int = 10, changes: int = 2, cycles: int = 1
) -> PathMeasures:
    """Measures of one synthetic path (reversals 0, 1 s turning in place)."""
    return PathMeasures(
        path_length_m=length,
        corners=corners,
        reversals=0,
        turn_in_place_s=1.0,
        heading_change_rad_per_m=None if length == 0 else 0.5,
        command_changes=changes,
        forced_corners=forced,
        midleg_corners=corners - forced,
        forced_reversals=0,
        midleg_reversals=0,
        back_and_forth=cycles,
        control_steps=steps,
        path_ratio=None if length == 0 else 1.2,
        yaw_change_rad=2.0,
        rms_jerk=3.0,
    )


# conventional's seed 1 never moves on Test1: every per-metre measure of that run is undefined
PATHS = {
    ("conventional", 0): (path(2.0, 1, 1), path(4.0, 2, 1)),
    ("conventional", 1): (path(0.0, 0, 0), path(1.0, 1, 0)),
    ("fuzzy", 0): (path(2.0, 0, 0), path(4.0, 1, 1)),
    ("fuzzy", 1): (path(2.0, 1, 1), path(2.0, 0, 0)),
}


LEAST_S = 1.0  # every leg's t*: a reached leg of elapsed / 7 seconds scores SCT 7 / elapsed


def legs(paths: PathMeasures | None, count: int, duration: float) -> LegShape | None:
    """Leg totals matching `paths`: heading change 0.5 rad/m, RMS jerk 3, one unit of command
    variation per command change."""
    if paths is None:
        return None
    return LegShape(
        legs=count,
        length_m=paths.path_length_m,
        duration_s=duration,
        heading_change_rad=0.5 * paths.path_length_m,
        jerk_squared_sum=9.0 * 100 if count else 0.0,
        jerk_samples=100 if count else 0,
        command_variation=float(paths.command_changes or 0),
    )


def set_record(name: str, elapsed: float, reached: int = 7, paths: PathMeasures | None = None) -> SetRecord:
    """A run of 7 legs of elapsed / 7 s each (the first `reached` reached), all of its path in the
    reached legs; each reached leg scores SPL 0.9 and SCT LEAST_S / (elapsed / 7)."""
    leg = elapsed / 7
    hit = [k < reached for k in range(7)]
    return SetRecord(
        name,
        elapsed,
        reached,
        7,
        (leg,) * 7,
        tuple(k + 1 for k in range(7) if not hit[k]),
        tuple(leg * k for k in range(7)),
        "",
        paths,
        tuple(0.9 if h else 0.0 for h in hit),
        tuple(min(1.0, LEAST_S / leg) if h else 0.0 for h in hit),
        (LEAST_S,) * 7,
        legs(paths, reached, leg * reached),
        None if paths is None else LegShape(7 - reached, 0.0, leg * (7 - reached), 0.0, 0.0, 0, 0.0),
    )


def job(variant: str, seed: int) -> JobRecord:
    sets = [
        set_record(
            name,
            ELAPSED[variant][seed][k],
            6 if (variant, seed, name) in MISSED else 7,
            PATHS[(variant, seed)][k],
        )
        for k, name in enumerate(SETS)
    ]
    training = TrainingRecord(
        policy="",
        episodes=30 + seed,
        curriculum_episodes=20 + seed,
        curriculum_sweeps=1,
        converged=seed == 0,
        training_wall_s=1.0,
        learning_curve=EpisodeHistory([1], [0.0], [True]),
        greedy_actions=[0] * 16,
    )
    return JobRecord(variant, seed, sets, training, 1.0, [replace_elapsed(s, 2.0) for s in sets], 100)


def replace_elapsed(record: SetRecord, factor: float) -> SetRecord:
    """The same run `factor` times slower (the curriculum-only policies)."""
    from dataclasses import replace

    return replace(record, elapsed_s=record.elapsed_s * factor)


def oracle() -> JobRecord:
    sets = [set_record(name, seconds, paths=path(3.0, 1, 1)) for name, seconds in zip(SETS, ORACLE_S)]
    return JobRecord("oracle", 0, sets, None, 1.0, [], 50)


@pytest.fixture(scope="session")
def synthetic_study() -> StudyRecord:
    config = {
        "seeds": 2,
        "blend_seeds": 2,
        "grid_seeds": 1,
        "workers": 1,
        "variants": [{"name": n, "n_distance": 2, "n_angle": 8} for n in ELAPSED],
    }
    runs = [job(variant, seed) for variant in ELAPSED for seed in (0, 1)]
    return StudyRecord(config, 60.0, runs, oracle(), list(ELAPSED))


@pytest.fixture(scope="session")
def synthetic_analysis(synthetic_study: StudyRecord) -> dict:
    """`analyse` of the synthetic study (once: its 2000-replicate bootstraps take a second or two)."""
    from omniq.study.analysis.summary import analyse

    return analyse(synthetic_study)
