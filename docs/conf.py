"""Sphinx configuration of omniq's documentation (MyST Markdown pages, the furo theme).

Build: ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (the ``docs`` extra). Nothing is
fetched at build time; the API reference is read from the source
without importing it, so the optional extras need not be installed.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VERSION = re.search(r'__version__ = "([^"]+)"', (ROOT / "src/omniq/version.py").read_text()).group(1)

project = "omniq"
author = "the omniq authors"
copyright = "the omniq authors, Apache-2.0"
release = version = VERSION

extensions = [
    "myst_parser",
    "autodoc2",
]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "findings/_templates"]
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
html_theme = "furo"
html_title = "omniq"
html_static_path: list[str] = []

# The API reference: every module of the package, from its docstrings, by static analysis (autodoc2
# imports nothing, so the optional extras need not be installed nor mocked). The docstrings are
# Markdown-like (`code` in single backticks), so they are read as MyST.
autodoc2_packages = [{"path": "../src/omniq", "exclude_files": ["__main__.py"]}]
autodoc2_render_plugin = "myst"
autodoc2_docstring_parser_regexes = [(r".*", "myst")]
autodoc2_hidden_objects = ["private", "dunder", "inherited"]
autodoc2_output_dir = "_api"
autodoc2_index_template = None
# omniq.gym's docstring is laid out as Gymnasium's environments are (## Action Space, ...): headings
# inside a docstring, which MyST would report as not starting at H1.
suppress_warnings = ["myst.header"]
