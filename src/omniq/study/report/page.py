"""report.html: the study's report as one self-contained page (figures inline as base64 PNG, the style
and the table-sorting script inline, nothing fetched), readable on a phone as on a desktop.

It leads with the verdict in words, the headline figure (SCT per method with its interval, against
conventional and the oracle) and the headline table; then the measures, the smoothness, the
learning curves, the trajectories, a link to the side-by-side video and the paper's tables. Every
table is report.md's own (`study.report_sections`), converted by `markup`."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path

from omniq.files import write_text
from omniq.study.analysis.results import Analysis
from omniq.study.base.records import StudyRecord
from omniq.study.report.curves import FIGURE as CURVES_FIGURE
from omniq.study.report.curves import STATES_FIGURE
from omniq.study.report.figures import HEADLINE
from omniq.study.report.markup import markdown_html, slug, table_html
from omniq.study.report.reading import verdict_lines
from omniq.study.report.study import report_sections

PAGE = "report.html"
CAPTIONS = {
    HEADLINE: "Success weighted by completion time per method: mean over seeds x test sets with its 95 % "
    "whole-policy bootstrap interval; conventional's shaded, the oracle's a line.",
    "elapsed_distribution.png": "Elapsed time of every (seed, test set) per method; diamonds: IQM with 95 % interval.",
    CURVES_FIGURE: "Validation score and success rate at the training checkpoints (IQM over seeds, 95 % band).",
    "learning_curves.png": "Control steps per training episode, a panel per method.",
    STATES_FIGURE: "Learning cost against the number of states.",
}
STYLE = """
body{font:16px/1.5 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1b1b1b;background:#fff}
main{max-width:62rem;margin:0 auto;padding:.6rem 1rem 3rem}
h1{font-size:1.4rem;line-height:1.25;margin:.3rem 0 .5rem}
h2{font-size:1.2rem;margin-top:2rem;border-bottom:1px solid #ddd}
p,li{overflow-wrap:anywhere}
.verdict{background:#f2f6fa;border-left:4px solid #2a6fb0;padding:.35rem .7rem;margin:.4rem 0;font-size:.95rem}
.verdict ul{margin:0;padding-left:1.1rem}
figure{margin:.6rem 0}
img{max-width:100%;height:auto;display:block}
figcaption,.note{font-size:.85rem;color:#555}
.table{overflow-x:auto;margin:.6rem 0}
table{border-collapse:collapse;font-size:.85rem}
th,td{border:1px solid #ddd;padding:.2rem .45rem;text-align:left;vertical-align:top}
td{white-space:nowrap}
th{background:#f5f5f5;cursor:pointer;min-width:5rem}
.num{text-align:right}
td:first-child{position:sticky;left:0;background:#fff}
code{font-size:.85em;overflow-wrap:anywhere}
nav a{margin-right:.8rem;white-space:nowrap}
"""
SORT = """
document.querySelectorAll("th").forEach(function(th){th.title="sort";th.addEventListener("click",function(){
var body=th.closest("table").tBodies[0],k=Array.prototype.indexOf.call(th.parentNode.children,th);
var up=th.dataset.dir=th.dataset.dir==="up"?"down":"up";
function key(r){var s=r.children[k]?r.children[k].textContent.trim():"",n=parseFloat(s.replace(/,/g,""));
return isNaN(n)?s:n;}
Array.prototype.slice.call(body.rows).sort(function(a,b){var p=key(a),q=key(b),c;
if(typeof p===typeof q){c=p<q?-1:p>q?1:0;}else{c=typeof p==="number"?-1:1;}return up==="up"?c:-c;})
.forEach(function(r){body.appendChild(r);});});});
"""


def _figure(path: Path, caption: str | None = None, ident: str | None = None) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    text = caption or CAPTIONS.get(path.name, path.stem.replace("_", " "))
    anchor = f' id="{ident}"' if ident else ""
    return (
        f'<figure{anchor}><img src="data:image/png;base64,{data}" alt="{html.escape(text)}">'
        f"<figcaption>{html.escape(text)} ({path.name})</figcaption></figure>"
    )


def _first_table(lines: Sequence[str]) -> list[str]:
    """The first pipe table among Markdown lines."""
    start = next((k for k, line in enumerate(lines) if line.startswith("|")), len(lines))
    end = next((k for k in range(start, len(lines)) if not lines[k].startswith("|")), len(lines))
    return list(lines[start:end])


def _section(title: str, *parts: str) -> str:
    return (
        f'<section><h2 id="{slug(title)}">{html.escape(title)}</h2>\n'
        + "\n".join(p for p in parts if p)
        + "</section>"
    )


def _demote(lines: Sequence[str]) -> list[str]:
    """report.md's "## " headings one level down, under the page's own sections."""
    return [f"#{line}" if line.startswith("## ") else line for line in lines]


def _body(
    sections: dict[str, list[str]], by_name: dict[str, Path], video: str | None, notes: Sequence[str]
) -> list[str]:
    """The page's sections after its lead, in the order of `TITLES`."""

    def shown(*names: str) -> str:
        return "\n".join(_figure(by_name[n]) for n in names if n in by_name)

    trajectories = [p for n, p in sorted(by_name.items()) if n.startswith("trajectories_")]
    return [
        _section("Reading", markdown_html(sections["reading"][1:]), markdown_html(sections["header"][1:])),
        _section(
            "Measures",
            markdown_html(
                _demote(
                    sections["headline"] + sections["execution"] + sections["slowness"] + sections["methods"]
                )
            ),
            shown("elapsed_distribution.png"),
            markdown_html(_demote(sections["per_set"] + sections["grids"])),
        ),
        _section("Smoothness", markdown_html(_demote(sections["smoothness"]))),
        _section(
            "Learning curves",
            markdown_html(_demote(sections["curves"])),
            shown(CURVES_FIGURE, "learning_curves.png", STATES_FIGURE),
            markdown_html(_demote(sections["states"])),
        ),
        _section(
            "Trajectories",
            "\n".join(_figure(p) for p in trajectories)
            or '<p class="note">No trajectories: the study\'s MCAP logs are not here.</p>',
        ),
        _section(
            "Video",
            f'<p><a href="{html.escape(video)}">{html.escape(video)}</a>: conventional and fuzzy Q-learning '
            "side by side on one test set, replayed from the study's logs.</p>"
            if video
            else "",
            *(f'<p class="note">{html.escape(n[:1].upper() + n[1:])}.</p>' for n in notes),
        ),
        _section("The paper's tables", markdown_html(_demote(sections["paper_tables"]))),
    ]


TITLES = (
    "Reading",
    "Measures",
    "Smoothness",
    "Learning curves",
    "Trajectories",
    "Video",
    "The paper's tables",
)


def write_page(
    study: StudyRecord,
    analysis: Analysis,
    out: str | Path,
    figures: Sequence[Path],
    *,
    video: str | None = None,
    notes: Sequence[str] = (),
) -> Path:
    """Write report.html into `out` from the analysis and the figures already drawn there; `video` the
    side-by-side video's file name beside it, `notes` lines on what could not be drawn (no logs)."""
    out = Path(out)
    sections = report_sections(study, analysis)
    by_name = {Path(f).name: out / Path(f).name for f in figures}
    title = sections["header"][0]
    headline_table = _first_table(sections["headline"])
    lead = [
        f'<div class="verdict">{markdown_html(verdict_lines(analysis))}</div>',
        _figure(by_name[HEADLINE], ident="headline-figure") if HEADLINE in by_name else "",
        table_html(headline_table, "headline-table") if headline_table else "",
    ]
    body = _body(sections, by_name, video, notes)
    nav = "<nav>" + "\n".join(f'<a href="#{slug(t)}">{html.escape(t)}</a>' for t in TITLES) + "</nav>"
    page = "\n".join(
        [
            '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{html.escape(title.lstrip('# '))}</title><style>{STYLE}</style></head><body><main>",
            markdown_html([title]),
            *lead,
            nav,
            *body,
            f"</main><script>{SORT}</script></body></html>",
        ]
    )
    path = out / PAGE
    write_text(path, page)
    return path
