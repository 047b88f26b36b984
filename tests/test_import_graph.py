"""No import cycle between omniq's modules, counting every import: at the top, inside functions and
under `if TYPE_CHECKING` (grimp reads them all from the source)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import grimp
import pytest


def import_cycles(package: str) -> list[tuple[str, ...]]:
    """One chain a -> b -> ... -> a per direct import a -> b that has a way back, shortest first."""
    graph = grimp.build_graph(
        package, include_external_packages=False, exclude_type_checking_imports=False, cache_dir=None
    )
    cycles = []
    for importer in sorted(graph.modules):
        for imported in sorted(graph.find_modules_directly_imported_by(importer)):
            back = graph.find_shortest_chain(importer=imported, imported=importer)
            if back is not None:
                cycles.append((importer, *back))
    return sorted(cycles, key=len)


def test_the_cycle_finder_sees_type_only_and_function_local_imports(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    package = tmp_path / "circles"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text(
        textwrap.dedent("""
        from typing import TYPE_CHECKING
        if TYPE_CHECKING:
            from circles.b import B
        """)
    )
    (package / "b.py").write_text("def make():\n    from circles.a import TYPE_CHECKING\n")
    (package / "c.py").write_text("import circles.a\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    cycles = import_cycles("circles")
    assert ("circles.a", "circles.b", "circles.a") in cycles
    assert all("circles.c" not in cycle for cycle in cycles)


def test_omniq_has_no_import_cycle() -> None:
    assert import_cycles("omniq") == []
