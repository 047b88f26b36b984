"""The Markdown the reports write, as HTML: headings, paragraphs, bullet lists, pipe tables and inline
code, emphasis and strong text; nothing else (report.md's own subset, so report.html shows the same
sections without a Markdown library)."""

from __future__ import annotations

import html
import re
from collections.abc import Iterator, Sequence

_INLINE = (
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"\*\*(?=\S)(.+?)(?<=\S)\*\*"), r"<strong>\1</strong>"),
    (re.compile(r"(?<![\w*])\*(?=[^\s*])([^*]+?)(?<=\S)\*(?![\w*])"), r"<em>\1</em>"),
)


def inline(text: str) -> str:
    """One line of Markdown text as escaped HTML with its code, strong and emphasised spans."""
    out = html.escape(text, quote=False)
    for pattern, replacement in _INLINE:
        out = pattern.sub(replacement, out)
    return out


def slug(title: str) -> str:
    """An HTML id from a heading: lower case, runs of other characters as one hyphen."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


def _cells(row: str) -> list[str]:
    return [c.strip() for c in row.strip().strip("|").split("|")]


def table_html(rows: Sequence[str], table_id: str | None = None) -> str:
    """A pipe table (header, separator, body rows) as a table in a box that scrolls sideways on its own,
    so a wide table never widens the page; right-aligned columns stay right-aligned."""
    header, rule, *body = rows
    right = [c.endswith(":") for c in _cells(rule)]

    def row(cells: list[str], tag: str) -> str:
        out = []
        for k, cell in enumerate(cells):
            align = ' class="num"' if k < len(right) and right[k] else ""
            out.append(f"<{tag}{align}>{inline(cell)}</{tag}>")
        return "<tr>" + "".join(out) + "</tr>"

    ident = f' id="{table_id}"' if table_id else ""
    return (
        f'<div class="table"{ident}><table><thead>{row(_cells(header), "th")}</thead><tbody>'
        + "".join(row(_cells(r), "td") for r in body)
        + "</tbody></table></div>"
    )


def _blocks(lines: Sequence[str]) -> Iterator[tuple[str, list[str]]]:
    """(kind, lines) per block: heading, table, list or paragraph."""
    kind, block = "", []
    for line in [*lines, ""]:
        this = (
            "heading"
            if line.startswith("#")
            else "table"
            if line.startswith("|")
            else "list"
            if line.startswith("- ")
            else "paragraph"
            if line.strip()
            else ""
        )
        if block and (this != kind or kind == "heading"):
            yield kind, block
            block = []
        kind = this
        if this:
            block.append(line)


def markdown_html(lines: Sequence[str]) -> str:
    """Markdown lines (report.md's subset) as HTML."""
    out = []
    for kind, block in _blocks(lines):
        if kind == "heading":
            level = min(len(block[0]) - len(block[0].lstrip("#")), 6)
            title = block[0][level:].strip()
            out.append(f'<h{level} id="{slug(title)}">{inline(title)}</h{level}>')
        elif kind == "table":
            out.append(table_html(block))
        elif kind == "list":
            out.append("<ul>" + "".join(f"<li>{inline(item[2:])}</li>" for item in block) + "</ul>")
        else:
            out.append(f"<p>{inline(' '.join(block))}</p>")
    return "\n".join(out)
