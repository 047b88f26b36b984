"""The scripts in experiments/ keep working as the package moves: every omniq name they import exists."""

from __future__ import annotations

import ast
import importlib
import importlib.util
from pathlib import Path

import pytest

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SCRIPTS = sorted(EXPERIMENTS.glob("*.py"))


def _omniq_imports(script: Path) -> list[tuple[str, str | None]]:
    """(module, name) of every `from omniq... import name` and (module, None) of `import omniq...`."""
    found: list[tuple[str, str | None]] = []
    for node in ast.walk(ast.parse(script.read_text(), str(script))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "omniq":
            found += [(node.module, alias.name) for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(alias.name, None) for alias in node.names if alias.name.split(".")[0] == "omniq"]
    return found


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
