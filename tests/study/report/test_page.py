"""report.html and `omniq report`: the page is self-contained and holds report.md's tables, a real
headless Chromium finds the headline on the first screen of a phone and no sideways scroll, and
`omniq report` re-renders a study from its results.json alone (no logs: it says what it cannot draw).

The page's study has five seeds and 30 training episodes per variant, made from the synthetic records of
tests/study/conftest.py: three variants in the quick tests (its analysis takes about 9 CPU s), the
default study's eight in a slow one (the tallest headline figure, on a phone's first screen)."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from conftest import job, oracle  # tests/study/conftest.py, on sys.path as pytest loads it
from omniq.cli import main
from omniq.logs.plots import _draw_arena, _leaves
from omniq.study.base.records import EpisodeHistory, StudyRecord
from omniq.study.report.figures import HEADLINE, headline_figure
from omniq.study.report.markup import inline, markdown_html
from omniq.study.report.render import render
from omniq.study.report.study import write_report
from omniq.study.reproduce import RESULTS_FORMAT_VERSION

MAIN = ("conventional", "fuzzy", "fql")
VARIANTS = (*MAIN, "fuzzy-literal", "fql-literal", "fuzzy-max-component", "crisp-64", "crisp-256")
SEEDS, EPISODES = 5, 30
PHONE, DESKTOP = (390, 844), (1280, 900)


def _run(variant: str, seed: int):
    base = job("conventional" if variant.startswith(("conventional", "crisp")) else "fuzzy", seed % 2)
    steps = [40 - (k * (1 + VARIANTS.index(variant)) + 3 * seed) % 25 for k in range(EPISODES)]
    curve = EpisodeHistory(steps, [0.0] * EPISODES, [True] * EPISODES)
    return replace(base, variant=variant, seed=seed, training=replace(base.training, learning_curve=curve))


def _study(variants: tuple[str, ...]) -> StudyRecord:
    config = {"seeds": SEEDS, "workers": 1, "task": {"arena_half_size": 2.0}}
    runs = [_run(v, s) for v in variants for s in range(SEEDS)]
    return StudyRecord(config, 600.0, runs, oracle(), list(variants))


def _rendered(variants: tuple[str, ...], out: Path):
    """The study of `variants` rendered into `out`: the folder, the analysis and what render returned
    (the page is under test, not how well the percentile bootstraps are calibrated: their size and
    coverage are measured on 100 simulated studies, not 1,000)."""
    from omniq.study.analysis import calibration
    from omniq.study.analysis.summary import analyse

    study = _study(variants)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(calibration, "PERCENTILE_REPLICATES", 100)
        analysis = analyse(study)
    return out, analysis, render(study, analysis, out, video=False)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    return _rendered(MAIN, tmp_path_factory.mktemp("page"))


# -- markup ------------------------------------------------------------------------------------
def test_markdown_subset_becomes_html() -> None:
    assert inline("`a<b` and *reached* legs, **all**") == (
        "<code>a&lt;b</code> and <em>reached</em> legs, <strong>all</strong>"
    )
    assert inline("SCT = S t* / max(t, t*)") == "SCT = S t* / max(t, t*)"  # t* is no emphasis
    text = markdown_html(
        ["## Two words", "", "a", "b", "", "- one", "- two", "", "| m | n |", "|---|---:|", "| x | 1 |"]
    )
    assert '<h2 id="two-words">Two words</h2>' in text and "<p>a b</p>" in text
    assert "<ul><li>one</li><li>two</li></ul>" in text
    assert '<th>m</th><th class="num">n</th>' in text and '<td>x</td><td class="num">1</td>' in text


# -- the page ----------------------------------------------------------------------------------
def test_page_is_self_contained_and_holds_every_table(page) -> None:
    out, _, rendered = page
    text = (out / "report.html").read_text()
    links = re.findall(r'(?:src|href)="([^"]*)"', text)
    assert links and all(link.startswith(("data:image/png;base64,", "#")) for link in links), links
    assert "<link" not in text and "@import" not in text and "url(" not in text
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', text)
    assert len(images) == len(rendered.figures)  # every figure inline, each a PNG
    assert all(base64.b64decode(i)[:8] == b"\x89PNG\r\n\x1a\n" for i in images)
    markdown = (out / "report.md").read_text().splitlines()
    tables = sum(
        1 for k, line in enumerate(markdown) if line.startswith("|") and not markdown[k - 1].startswith("|")
    )
    assert text.count("<table>") == tables + 1  # report.md's tables, and the headline's again at the top
    order = [
        text.index(s) for s in ('class="verdict"', 'id="headline-figure"', 'id="headline-table"', "<nav>")
    ]
    assert order == sorted(order)
    assert "No trajectories: the study's MCAP logs are not here." in text


def test_without_logs_it_says_what_it_cannot_draw(page) -> None:
    _, _, rendered = page
    assert rendered.video is None
    assert "no trajectory figures: the study's MCAP logs are not here" in rendered.notes
    assert any(n.startswith("no side-by-side video") for n in rendered.notes)


def test_headline_figure_needs_per_leg_scores(page, tmp_path) -> None:
    _, analysis, rendered = page
    assert HEADLINE in [f.name for f in rendered.figures]
    unscored = replace(
        analysis,
        variants={n: replace(v, scores=replace(v.scores, sct=None)) for n, v in analysis.variants.items()},
    )
    assert headline_figure(unscored, tmp_path) is None and not (tmp_path / HEADLINE).exists()


def test_trajectory_view_keeps_the_arena_and_marks_a_runaway() -> None:
    times = np.arange(5.0)
    inside = np.array([[0, 0, 0], [0.5, 0, 0], [1, 0, 0], [1.5, 0, 0], [1.9, 0, 0]], float)
    runaway = inside * [10, 1, 1]  # leaves at t = 1 (x 5 m), ends 19 m away
    assert _leaves(inside, 2.0) is None and _leaves(runaway, 2.0) == 1
    ax = Figure().add_subplot()
    _draw_arena(ax, 2.0, [(times, inside, None), (times, runaway, None)])
    assert ax.get_xlim() == ax.get_ylim() == (-2.5, 2.5)
    crosses = [line for line in ax.lines if line.get_marker() == "X" and len(line.get_xdata())]
    assert len(crosses) == 1 and crosses[0].get_xdata()[0] == 2.0  # where it crossed the edge
    assert [t.get_text() for t in ax.texts] == ["left at 1.0 s"]


# -- omniq report ------------------------------------------------------------------------------
def _study_folder(study: StudyRecord, folder: Path) -> Path:
    folder.mkdir()
    results = {
        "format_version": RESULTS_FORMAT_VERSION,
        "analysis": {},
        "study": study.to_dict(),
        "figures": [],
    }
    (folder / "results.json").write_text(json.dumps(results))
    return folder


def test_report_rerenders_from_results_json(
    synthetic_study, synthetic_analysis, tmp_path, monkeypatch, capsys
) -> None:
    read_back = []

    def analyse(study: StudyRecord):  # the records read back are the study's: their analysis is its
        read_back.append(study == synthetic_study)
        return synthetic_analysis

    monkeypatch.setattr("omniq.study.reproduce.analyse", analyse)
    source = _study_folder(synthetic_study, tmp_path / "study")
    assert main(["report", str(source), "--out", str(tmp_path / "out")]) == 0
    said = capsys.readouterr().out
    assert "omniq: no trajectory figures: the study's MCAP logs are not here" in said
    assert "omniq: no side-by-side video" in said
    copied = json.loads((tmp_path / "out" / "results.json").read_text())
    assert copied["study"] == json.loads((source / "results.json").read_text())["study"]
    assert sorted(copied["figures"]) == sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    expected = write_report(synthetic_study, synthetic_analysis, tmp_path, copied["figures"]).read_text()
    assert (tmp_path / "out" / "report.md").read_text() == expected
    assert (tmp_path / "out" / "report.html").is_file()
    assert main(["report", str(source)]) == 0  # in place by default; results.json left as it was
    assert (source / "report.html").is_file()
    assert json.loads((source / "results.json").read_text())["figures"] == []
    assert read_back == [True, True]


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: d / "absent", "no such folder"),
        (lambda d: d, "holds no results.json"),
        (lambda d: (d / "results.json").write_text("{not json") and d, "results.json"),
        (lambda d: (d / "results.json").write_text('{"format_version": 99}') and d, "newer than this omniq"),
        (
            lambda d: (d / "results.json").write_text('{"format_version": 2, "study": {}}') and d,
            "not a study",
        ),
    ],
)
def test_bad_folder_is_one_line_and_exit_2(make, message, tmp_path, capsys) -> None:
    (tmp_path / "dir").mkdir()
    folder = make(tmp_path / "dir")
    before = sorted(p.name for p in (tmp_path / "dir").iterdir())
    assert main(["report", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert sorted(p.name for p in (tmp_path / "dir").iterdir()) == before  # nothing written


def test_bad_out_is_one_line_and_exit_2(synthetic_study, tmp_path, capsys) -> None:
    source = _study_folder(synthetic_study, tmp_path / "study")
    (tmp_path / "file").write_text("x")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    for out, message in (("file", "is a file"), ("foreign", "it holds notes.txt")):
        assert main(["report", str(source), "--out", str(tmp_path / out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert sorted(p.name for p in (tmp_path / "foreign").iterdir()) == ["notes.txt"]
    assert sorted(p.name for p in source.iterdir()) == ["results.json"]


# -- a real browser ----------------------------------------------------------------------------
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = (
    "--headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
    "--disable-component-update --disable-sync --hide-scrollbars"
).split()
PROBE = """<script>window.addEventListener("load", function () {
var d = document.documentElement, f = document.getElementById("headline-figure").getBoundingClientRect(),
t = document.getElementById("headline-table").getBoundingClientRect();
var broken = Array.prototype.filter.call(document.images, function (i) { return !(i.complete && i.naturalWidth > 0); });
document.title = "PROBE" + JSON.stringify({scroll: d.scrollWidth, client: d.clientWidth, height: innerHeight,
figure: f.bottom, table: t.top, images: document.images.length, broken: broken.length});});</script>"""


def _chromium(args: list[str], profile: Path) -> str:
    command = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120, check=True).stdout


def _opened(page, size: tuple[int, int], tmp_path: Path) -> None:
    """Open the page in headless Chromium at `size`: every figure loads, no sideways scroll, the
    headline figure and table on the first screen; and a screenshot."""
    out, _, rendered = page
    probed = tmp_path / "probed.html"
    probed.write_text((out / "report.html").read_text().replace("</body>", PROBE + "</body>"))
    window = f"--window-size={size[0]},{size[1]}"
    dom = _chromium(
        [window, "--virtual-time-budget=5000", "--dump-dom", probed.as_uri()], tmp_path / "profile"
    )
    seen = json.loads(re.search(r"<title>PROBE(.*?)</title>", dom).group(1).replace("&quot;", '"'))
    assert seen["images"] == len(rendered.figures) and seen["broken"] == 0  # every figure loaded
    assert seen["scroll"] <= seen["client"], seen  # no sideways scroll (Chromium lays a phone out at 500 px)
    on_first_screen = seen["figure"] <= seen["height"] and seen["table"] < seen["height"]
    assert on_first_screen, seen
    shot = tmp_path / f"report-{size[0]}.png"
    _chromium([window, f"--screenshot={shot}", (out / "report.html").as_uri()], tmp_path / "profile")
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


NO_CHROMIUM = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium here (apt-get install chromium): report.html is not opened"
)


@NO_CHROMIUM
@pytest.mark.parametrize("size", [PHONE, DESKTOP], ids=["phone", "desktop"])
def test_page_in_headless_chromium(page, size, tmp_path) -> None:
    _opened(page, size, tmp_path)


@NO_CHROMIUM
@pytest.mark.slow  # the analysis of eight variants: about 30 CPU s
def test_default_studys_page_on_a_phone(tmp_path) -> None:
    _opened(_rendered(VARIANTS, tmp_path / "page"), PHONE, tmp_path)
