"""The HTML report of ``pcsal reproduce``: time to write it, time to its first 3-D view, its size.

Run with::

    .venv/bin/pytest benchmarks/perf/bench_html_report.py --benchmark-only -p no:cacheprovider

The run is ``pcsal reproduce --no-sweep`` on the synthetic benchmark (maps come
from the user's map cache after the first time). Targets (issue 21): the page's
first viewer drawn <= 5 s after the page starts loading, in headless Chromium
with software WebGL (SwiftShader, as CI has it); writing ``index.html`` adds
<= 20 % to the time of the report (``write_report`` with the qualitative grids,
as ``pcsal reproduce`` writes it); the page <= 15 MB.

Measured on the 2-core machine shared by 8 engineers (load average 7-12): first
viewer drawn 1.8-2.3 s after navigation starts (HTML parsed at ~1.5 s, three.js
compiled in parallel from ~0.3 to ~1.5 s, first frame ~0.4 s after the page is
parsed); ``index.html`` 0.8 s of a 22 s report (4 %); 3.4 MB (the λ/fusion sweep's
page 2.5 MB more).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from benchmarks.cli import main
from benchmarks.figures.headless import browser_page, chromium_path
from benchmarks.reporting.html_report import write_html_report
from benchmarks.reporting.report import write_report
from benchmarks.runs.run_folder import load_run

FIRST_DRAW_LIMIT_MS = 5_000
HTML_SHARE_LIMIT = 0.20
PAGE_LIMIT_BYTES = 15 * 1024 * 1024


@pytest.fixture(scope="module")
def reproduce_run(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("html_bench")
    code = main(["reproduce", "--no-sweep", "--runs-dir", str(runs), "--no-history",
                 "--quiet"])
    assert code == 0
    return runs / "reproduce"


def test_writing_the_html_adds_at_most_a_fifth(benchmark, reproduce_run):
    run = load_run(reproduce_run)
    start = time.perf_counter()
    index = write_report(run, qualitative=True)  # Markdown, figures, grids and the HTML
    with_html = time.perf_counter() - start
    benchmark.pedantic(write_html_report, args=(run, index), rounds=3, iterations=1)
    html_seconds = benchmark.stats.stats.median
    share = html_seconds / (with_html - html_seconds)
    size = index.with_suffix(".html").stat().st_size
    benchmark.extra_info.update(report_seconds=round(with_html, 2),
                                html_seconds=round(html_seconds, 2),
                                html_share=round(share, 3), page_bytes=size)
    assert size <= PAGE_LIMIT_BYTES
    assert share <= HTML_SHARE_LIMIT, (
        f"index.html took {html_seconds:.2f} s, {share:.0%} of the rest of the report")


@pytest.mark.skipif(chromium_path() is None, reason="no Chromium (apt-get install chromium)")
def test_first_viewer_drawn_within_5_s(benchmark, reproduce_run):
    page_path = reproduce_run / "report" / "index.html"
    if not page_path.is_file():
        write_report(load_run(reproduce_run), qualitative=True)
    draws, phases = [], []

    def open_page() -> float:
        with browser_page() as (page, log):
            page.goto(page_path.as_uri())
            page.wait_for_function("() => window.pcsalFirstDraw", timeout=60_000)
            timing = page.evaluate("""() => {
                const n = performance.getEntriesByType("navigation")[0];
                const mark = (name) => performance.getEntriesByName(name)[0]?.startTime;
                return {html_parsed: n.domInteractive, three_start: mark("pcsal-three-start"),
                        three_loaded: mark("pcsal-three-loaded"),
                        first_draw: window.pcsalFirstDraw};
            }""")
            assert log.errors == [] and log.remote_requests == []
        draws.append(timing["first_draw"])
        phases.append(timing)
        return timing["first_draw"]

    benchmark.pedantic(open_page, rounds=3, iterations=1)
    slowest = max(draws)
    benchmark.extra_info.update(first_draw_ms=[round(d) for d in draws],
                                phases_ms={k: round(v) for k, v in phases[-1].items()})
    assert slowest <= FIRST_DRAW_LIMIT_MS, f"first viewer drawn after {slowest:.0f} ms"
