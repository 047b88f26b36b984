"""The code's house rules: the import layers (import-linter contracts in pyproject.toml), module size,
function size in the command line and the study."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "omniq"
MAX_LINES = 400
MAX_FUNCTION_LINES = 60  # in cli/ and study/: a longer one holds two ideas


def test_import_layers_hold() -> None:
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    assert lint, "import-linter is part of the test extra"
    out = subprocess.run([lint], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-3000:]
    assert "broken" in out.stdout and " 0 broken" in out.stdout


def test_no_module_over_400_lines() -> None:
    lines = {str(p.relative_to(PACKAGE)): len(p.read_text().splitlines()) for p in PACKAGE.rglob("*.py")}
    assert len(lines) > 50  # the package was found
    assert {name: n for name, n in lines.items() if n > MAX_LINES} == {}


def _long_functions(folder: Path, root: Path = PACKAGE) -> dict[str, int]:
    """Every function (methods and nested ones included) of `folder` over `MAX_FUNCTION_LINES`, by
    module (relative to `root`):name, with its length from `def` (decorators left out) to its last line."""
    found = {}
    for path in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    found[f"{path.relative_to(root)}:{node.name}"] = lines
    return found


def test_no_function_over_60_lines_in_the_command_line_and_the_study() -> None:
    assert len(list((PACKAGE / "cli").glob("*.py"))) > 5 and len(list((PACKAGE / "study").rglob("*.py"))) > 20
    assert {**_long_functions(PACKAGE / "cli"), **_long_functions(PACKAGE / "study")} == {}


def test_the_function_count_sees_a_long_function(tmp_path) -> None:
    body = "\n".join(f"    x{k} = {k}" for k in range(MAX_FUNCTION_LINES))
    (tmp_path / "long.py").write_text(f"def short():\n    pass\n\n\ndef long():\n{body}\n")
    assert _long_functions(tmp_path, tmp_path) == {"long.py:long": MAX_FUNCTION_LINES + 1}


def test_learning_runs_without_a_simulator() -> None:
    code = (
        "import sys; import omniq.learning.agents, omniq.learning.oracle; "
        "bad = [m for m in ('mujoco', 'dm_control', 'mink') if m in sys.modules]; print(bad); "
        "sys.exit(1 if bad else 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
