"""Reports opened in a real headless Chromium (Playwright for Python driving the system's
Chromium): no console errors, every figure drawn, nothing wider than the page at 1280 px,
a method toggled off and on from the legend, and report.pdf printed. ``-m browser_all``
runs the page checks on every example project."""

from __future__ import annotations

from pathlib import Path

import pytest

from .conftest import EXAMPLES

ALL = sorted(p.stem for p in EXAMPLES.glob("*.toml") if not p.stem.endswith("_model"))

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def _open(browser, folder: Path):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.set_default_timeout(120_000)
    page.goto((folder / "report.html").as_uri(), wait_until="domcontentloaded", timeout=120_000)
    page.wait_for_function("document.body.getAttribute('data-figures') !== null && "
                           "document.body.getAttribute('data-figures-drawn') === document.body.getAttribute('data-figures')"
                           " || document.body.getAttribute('data-figures') === '0'", timeout=120_000)
    return page, errors


def _check_page(browser, folder: Path) -> None:
    page, errors = _open(browser, folder)
    try:
        assert errors == []
        n = page.evaluate("document.querySelectorAll('div.plt').length")
        pngs = sorted(p.stem for p in folder.glob("*.png"))
        assert n == len(pngs)
        # every figure drawn: an svg with at least one trace per figure
        empty = page.evaluate("Array.from(document.querySelectorAll('div.plt')).filter("
                              "d => !d.querySelector('.main-svg') || !d._fullData || d._fullData.length === 0)"
                              ".map(d => d.getAttribute('data-name'))")
        assert empty == []
        assert page.evaluate("document.documentElement.scrollWidth") <= 1280
        clipped = page.evaluate("Array.from(document.querySelectorAll('.tw,figure,.plt')).filter("
                                "e => e.scrollWidth > e.clientWidth + 1).length")
        assert clipped == 0
        # no annotation (the footnotes under the axes) over an axis title
        over = page.evaluate("""Array.from(document.querySelectorAll('div.plt')).filter(d => {
            const boxes = s => Array.from(d.querySelectorAll(s)).map(e => e.getBoundingClientRect())
                .filter(r => r.width > 0 && r.height > 0);
            const t = boxes('text[class*="xtitle"], text[class*="ytitle"]'), a = boxes('g.annotation');
            return a.some(r => t.some(q => r.left < q.right && q.left < r.right && r.top < q.bottom && q.top < r.bottom));
        }).map(d => d.getAttribute('data-name'))""")
        assert over == []
        page.evaluate("document.querySelectorAll('details').forEach(d => d.open = true)")
        assert page.evaluate("document.documentElement.scrollWidth") <= 1280
        assert page.evaluate("Array.from(document.querySelectorAll('.tw')).filter("
                             "e => e.scrollWidth > e.clientWidth + 1).length") == 0
    finally:
        page.close()


def test_autopilot_page(browser, example_report):
    folder = example_report("autopilot")
    _check_page(browser, folder)
    page, _ = _open(browser, folder)
    try:
        # the answer comes first
        heads = page.evaluate("Array.from(document.querySelectorAll('h2')).map(h => h.textContent)")
        assert heads[0] == "Summary"
        assert page.evaluate("document.querySelector('#summary').getBoundingClientRect().top") < 900
    finally:
        page.close()


def test_a_method_can_be_toggled(browser, example_report):
    folder = example_report("autopilot")
    page, _ = _open(browser, folder)
    try:
        name = "responses_0"
        sel = f"div.plt[data-name={name}]"
        page.locator(sel).scroll_into_view_if_needed()
        group = page.evaluate(f"document.querySelector('{sel}')._fullData.filter(t => t.showlegend)[1].legendgroup")
        members = f"document.querySelector('{sel}')._fullData.filter(t => t.legendgroup === {group!r})"
        assert page.evaluate(f"{members}.length") >= 2  # the response and its error panel
        page.locator(f"{sel} .legend .traces").nth(1).click()
        page.wait_for_function(f"{members}.every(t => t.visible === 'legendonly')", timeout=10_000)
        page.locator(f"{sel} .legend .traces").nth(1).click()
        page.wait_for_function(f"{members}.every(t => t.visible === true)", timeout=10_000)
    finally:
        page.close()


def test_pdf_is_written(example_report, tmp_path):
    from sdpkit.report._pdf import find_browser

    if find_browser() is None:
        pytest.skip("no Chromium found (apt-get install chromium, or set SDPKIT_CHROMIUM)")
    from sdpkit.project import run_project

    out = tmp_path / "r"
    files = run_project(EXAMPLES / "fourth_order.toml", out, pdf=True)
    pdf = Path(files["report.pdf"]).read_bytes()
    assert pdf.startswith(b"%PDF") and pdf.rstrip().endswith(b"%%EOF")
    assert pdf.count(b"/Type /Page\n") + pdf.count(b"/Type /Page ") + pdf.count(b"/Type/Page") >= 2 or len(pdf) > 50_000
    assert (Path(files["report.pdf"]).stat().st_mode & 0o077) == (Path(files["report.html"]).stat().st_mode & 0o077)


@pytest.mark.browser_all
@pytest.mark.parametrize("name", ALL)
def test_every_example_page(browser, example_report, name):
    _check_page(browser, example_report(name))
