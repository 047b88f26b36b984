"""The scripts in experiments/ keep working as the package moves: every omniq name they import exists."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SCRIPTS = sorted([*EXPERIMENTS.glob("*.py"), *EXPERIMENTS.glob("archive/*.py")])


def _omniq_imports(script: Path) -> list[tuple[str, str | None]]:
    """(module, name) of every `from omniq... import name` and (module, None) of `import omniq...`."""
    found: list[tuple[str, str | None]] = []
    for node in ast.walk(ast.parse(script.read_text(), str(script))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "omniq":
            found += [(node.module, alias.name) for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(alias.name, None) for alias in node.names if alias.name.split(".")[0] == "omniq"]
    return found


def test_every_archived_analysis_says_which_finding_it_backs() -> None:
    archived = sorted(p.name for p in EXPERIMENTS.glob("archive/*.py"))
    listed = (EXPERIMENTS / "archive" / "README.md").read_text()
    assert archived and all(f"`{name}`" in listed for name in archived), (archived, listed)


def test_there_are_scripts_that_import_omniq() -> None:
    assert len(SCRIPTS) >= 8 and sum(bool(_omniq_imports(s)) for s in SCRIPTS) >= 7  # ray_overhead: Ray only


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_omniq_name_a_script_imports_exists(script: Path) -> None:
    if script.name in ("gym_fuzzy_agent.py", "sb3_baselines.py"):
        pytest.importorskip("gymnasium")
    for module, name in _omniq_imports(script):
        imported = importlib.import_module(module)
        if name is not None:
            assert hasattr(imported, name) or importlib.util.find_spec(f"{module}.{name}"), (
                script.name,
                module,
                name,
            )


def _script(name: str):
    (path,) = [s for s in SCRIPTS if s.stem == name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _table_rows(lines: list[str]) -> dict[str, list[str]]:
    """The body rows of markdown tables, by their first cell (a later table's row replaces an earlier)."""
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines if line.startswith("| ")]
    return {row[0]: row[1:] for row in cells if row[0] != "measure"}


def _contrast_study(seeds: int):
    """Variant "a" reaches validation success 0.9 at 200 control steps on every seed; "b" at 400,
    except seed 0, which never does (censored at the budget, 500); b's seed 1 scores 0 at 400. Each leg of a run scores SCT
    `sct` and varies its command by `variation` over 1 m."""
    from omniq.logs.legs import LegShape
    from omniq.study.base.records import JobRecord, SetRecord, StudyRecord, TrainingRecord
    from omniq.task.training import CurvePoint

    def run(variant: str, seed: int, reach_at: int | None, sct: float, variation: float) -> JobRecord:
        dip = {400: 0.0} if (variant, seed) == ("b", 1) else {}  # b's seed 1 collapses once, at 400
        success = [0.95 if reach_at is not None and s >= reach_at else 0.5 for s in (100, 200, 300, 400, 500)]
        curve = [
            {"control_steps": s, "sim_seconds": s / 2, "episode": k, "score": dip.get(s, sct), "success": p}
            for k, (s, p) in enumerate(zip((100, 200, 300, 400, 500), success))
        ]
        legs = LegShape(1, 1.0, 2.0, 0.5, 9.0, 1, variation)
        sets = [SetRecord("Test1", 2.0, 1, 1, (2.0,), (), (0.0,), "", None, (0.9,), (sct,), (1.0,), legs)]
        training = TrainingRecord(
            "", 10, 10, 1, True, 1.0, {}, [0] * 16, curve=[CurvePoint(**p) for p in curve]
        )
        return JobRecord(variant, seed, sets, training)

    runs = [run("a", s, 200, 0.8, 1.0) for s in range(seeds)]
    runs += [run("b", s, None if s == 0 else 400, 0.6, 3.0) for s in range(seeds)]
    oracle = JobRecord("oracle", 0, runs[0].sets)
    return StudyRecord({"budget_steps": 500, "checkpoint_every": 100}, 1.0, runs, oracle, ["a", "b"])


def test_contrast_variants_gives_the_known_differences_and_counts_a_censored_seed_at_the_budget() -> None:
    rows = _table_rows(_script("contrast_variants").contrast(_contrast_study(5), [("a", "b")]))
    assert rows["SCT on the test sets"][:3] == ["0.800", "0.600", "0.200 [0.200, 0.200]"]
    # b: seeds 1-4 at 400, seed 0 censored at 500 -> mean 420; a: 200 on every seed
    assert rows["control steps to success 0.9"][:2] == ["200.000", "420.000"]
    assert rows["control steps to success 0.9"][2].startswith("-220.000 [")
    assert rows["command variation per metre"][2] == "-2.000 [-2.000, -2.000]"
    assert rows["late validation score (last quarter)"][:2] == ["0.800", "0.600"]  # the last point
    assert rows["worst validation score (second half)"][:2] == ["0.800", "0.480"]  # (4 x 0.6 + 0) / 5


def test_contrast_variants_gives_no_interval_under_5_seeds_and_refuses_an_unknown_variant(
    tmp_path, capsys
) -> None:
    script = _script("contrast_variants")
    table = script.contrast(_contrast_study(4), [("a", "b")])
    assert "(n < 5)" in table[-1] and table[-1].endswith("| - |")
    both = script.contrast(_contrast_study(5), [("a", "b"), ("b", "a")])
    assert "Holm over the 14 comparisons" in both[0] and "b against a, 5 seeds a side:" in both
    assert _table_rows(both)["SCT on the test sets"][2] == "-0.200 [-0.200, -0.200]"  # the last pair's row
    assert script.main([str(tmp_path), "a"]) == 2  # not a pair

    (tmp_path / "results.json").write_text(json.dumps({"study": _contrast_study(5).to_dict()}))
    assert script.main([str(tmp_path), "a", "c"]) == 2
    assert "no variant 'c'" in capsys.readouterr().err
    assert script.main([str(tmp_path), "a", "a"]) == 2
    assert script.main([str(tmp_path / "missing"), "a", "b"]) == 2


def _hand_made_policy(folder: Path, spoiled_state: int | None = None) -> Path:
    """A fuzzy-16 policy written by hand: in every state, the translation toward its cell's angle
    (FWD ahead and at 45 degrees, LEFT, BWD, RIGHT); `spoiled_state` (0-based) drives away (BWD)."""
    from omniq.task.training import TrainingConfig, TrainingResult, save_policy

    config = TrainingConfig(method="fuzzy", seed=0)
    agent = config.agent()
    names = agent.actions.names
    q = np.zeros(agent.parameter_shape())
    for state in range(agent.partition.n_states):
        angle = agent.partition.cell_centre(state)[1]
        toward = {"FWD": 0.0, "LEFT": np.pi / 2, "BWD": np.pi, "RIGHT": -np.pi / 2}
        best = max(toward, key=lambda name: (round(np.cos(angle - toward[name]), 6), name == "FWD"))
        q[state, names.index("BWD" if state == spoiled_state else best)] = 1.0
    return save_policy(TrainingResult(config, q, [], 1, True, 0.0), folder)


def test_swap_rows_finds_the_one_state_that_makes_a_policy_fail(tmp_path, capsys) -> None:
    from omniq.task.target_sets import shipped_generated_sets
    from omniq.task.training import load_policy

    script = _script("swap_rows")
    working = load_policy(_hand_made_policy(tmp_path / "working"))
    failing = load_policy(_hand_made_policy(tmp_path / "failing", spoiled_state=8))  # S9: far, ahead
    table = script.swap_table(failing, working, shipped_generated_sets("validation")[:1])
    cells = [[cell.strip() for cell in line.strip("|").split("|")] for line in table[2:]]
    rows = {row[0]: row for row in cells}
    assert list(rows) == ["working", "failing", "working with S9's failing row"]  # the one differing row
    score = {name: float(row[3]) for name, row in rows.items()}
    assert score["working"] > score["failing"] + 0.2  # driving away from far targets ahead misses them
    assert score["working with S9's failing row"] == score["failing"]  # that row is the whole failure
    assert rows["working with S9's failing row"][1] == "FWD -> BWD"
    assert script.main([str(tmp_path / "working"), str(tmp_path / "failing"), "--sets", "0"]) == 2
    assert script.main([str(tmp_path / "none"), str(tmp_path / "failing")]) == 2
    assert "policy file not found" in capsys.readouterr().err
