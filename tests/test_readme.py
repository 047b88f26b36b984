"""The README stays short, in its order, and its test command is the one CI runs."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_the_readme_is_short_and_in_order() -> None:
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    assert headings == [
        "Two commands on a fresh machine",
        "The `omniq` command",
        "What the study finds",
        "Documentation",
        "Citing and license",
    ]
    assert "![" in text.split("## The `omniq` command")[0]  # a picture before the command table
    for link in re.findall(r"\]\(((?:docs/|BENCHMARKS)[^)#]*)", text):
        assert (REPO / link).exists(), link


def test_ci_runs_the_readme_s_test_command_verbatim() -> None:
    readme = (REPO / "README.md").read_text()
    command = re.search(r"Install and run the tests:\n\n```bash\n(.+)\n```", readme).group(1)
    assert command in (REPO / ".ci/run").read_text().splitlines()
