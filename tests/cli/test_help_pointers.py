"""Every pointer in the `omniq` help texts to a documentation page names a page and a section that exist."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from omniq.cli import build_parser

REPO = Path(__file__).resolve().parents[2]
POINTER = re.compile(r"(docs/[\w/-]+\.md)(?:: ([A-Z][^().;]*[a-z]))?")


def _texts(parser: argparse.ArgumentParser) -> list[str]:
    texts = [parser.description or ""]
    for action in parser._actions:
        texts.append(action.help or "")
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                texts += _texts(sub)
    return texts


def test_help_pointers_lead_to_pages_and_sections() -> None:
    text = " ".join(" ".join(t.split()) for t in _texts(build_parser()))
    pointers = POINTER.findall(text)
    assert len(pointers) >= 6
    for page, section in pointers:
        assert (REPO / page).is_file(), page
        if section:
            headings = re.findall(r"^#+ (.+)$", (REPO / page).read_text(), flags=re.M)
            assert section in headings, f"{page} has no section {section!r}"
    assert not re.search(r"README[:,] ", text), "a help text points to a README section (they moved to docs/)"
