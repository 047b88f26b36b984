"""experiments/compare_studies.py: studies side by side from their results.json."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from omniq.files import strict_json

SCRIPT = Path(__file__).resolve().parents[3] / "experiments" / "compare_studies.py"
_spec = importlib.util.spec_from_file_location("compare_studies", SCRIPT)
compare = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare)


def test_two_studies_side_by_side(synthetic_analysis, tmp_path, capsys) -> None:
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        results = {"analysis": json.loads(strict_json(synthetic_analysis.to_dict()))}
        (tmp_path / name / "results.json").write_text(json.dumps(results))
    assert compare.main([f"one={tmp_path / 'a'}", f"two={tmp_path / 'b'}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    fuzzy = synthetic_analysis.versus_conventional["fuzzy"].sct_ratio.point
    rows = [line for line in lines if line.startswith(("| one | fuzzy |", "| two | fuzzy |"))]
    assert len(rows) == 2 and all(f"{fuzzy:.2f} (n < 5)" in row for row in rows)  # 2 seeds: no interval
    assert any(line.startswith("| one | oracle | - |") for line in lines)
    assert compare.main([f"x={tmp_path / 'none'}"]) == 2
    assert "LABEL=FOLDER" in capsys.readouterr().err
