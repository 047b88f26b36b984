"""The scripts in experiments/ keep working as the package moves: every omniq name they import exists."""

from __future__ import annotations

import ast
import importlib
import importlib.util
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
    assert len(SCRIPTS) >= 8 and all(_omniq_imports(s) for s in SCRIPTS)  # examples and archived analyses


def test_the_cost_measurements_are_omniq_bench_options_not_scripts() -> None:
    """physics_cost, study_efficiency, worker_speedup and ray_overhead became `omniq bench --cost
    job|engine|workers|ray` (omniq.study.costs)."""
    from omniq.cli import build_parser

    gone = ("physics_cost", "study_efficiency", "worker_speedup", "ray_overhead", "budget_cost", "curve_cost")
    assert not {s.stem for s in SCRIPTS} & set(gone)
    for mode in ("job", "engine", "workers", "ray", "budget", "curve", "batch"):
        assert build_parser().parse_args(["bench", "--cost", mode]).cost == mode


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
