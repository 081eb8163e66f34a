"""Regenerate the example reports' screenshots in docs/img/reports/.

Every example project (examples/*.toml except the model files) is run into a temporary
folder with ``sdp run``'s library call, its report.html opened in a headless Chromium
(Playwright for Python driving the system's Chromium: /usr/bin/chromium or
``SDPKIT_CHROMIUM``) at 1280 x 900, and the top of the page (the Summary: the question and
the answer) saved as ``<example>.jpg``. The autopilot report also gets
``autopilot_figures.jpg`` (its first interactive figures) and ``autopilot_tables.jpg``
(a split wide table, opened). JPEG at quality 70, viewport-height crops: the whole set
stays well under 2 MB.

Run: ``python3 docs/make_screenshots.py [--only autopilot,first_order] [--out docs/img/reports]``.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
WIDTH, HEIGHT = 1280, 900


def examples() -> list[str]:
    return sorted(p.stem for p in EXAMPLES.glob("*.toml") if not p.stem.endswith("_model"))


def _jpeg(png: bytes, path: Path, quality: int = 70) -> int:
    from PIL import Image

    im = Image.open(io.BytesIO(png)).convert("RGB")
    im.save(path, "JPEG", quality=quality, optimize=True, progressive=True)
    return path.stat().st_size


def _drawn(page) -> None:
    page.wait_for_function("document.body.getAttribute('data-figures') === null || "
                           "document.body.getAttribute('data-figures-drawn') === document.body.getAttribute('data-figures')"
                           " || document.body.getAttribute('data-figures') === '0'", timeout=180_000)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated example names (default: all)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "reports"))
    a = ap.parse_args(argv)
    names = [n for n in a.only.split(",") if n] or examples()
    unknown = sorted(set(names) - set(examples()))
    if unknown:
        ap.error(f"unknown examples {unknown}; valid: {examples()}")
    import matplotlib

    matplotlib.use("Agg")
    from playwright.sync_api import sync_playwright

    from sdpkit.project import run_project
    from sdpkit.report._pdf import find_browser

    exe = find_browser()
    if exe is None:
        print("error: no Chromium found (apt-get install chromium, or set SDPKIT_CHROMIUM)", file=sys.stderr)
        return 2
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    total = 0
    os.chdir(ROOT)
    with tempfile.TemporaryDirectory(prefix="sdpkit-shots-") as tmp, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--disable-dev-shm-usage"])
        for name in names:
            folder = Path(tmp) / name
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                run_project(EXAMPLES / f"{name}.toml", folder)
            page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
            page.set_default_timeout(180_000)
            page.goto((folder / "report.html").as_uri(), wait_until="domcontentloaded")
            _drawn(page)
            total += _jpeg(page.screenshot(), out / f"{name}.jpg")
            if name == "autopilot":
                page.locator("div.plt").first.scroll_into_view_if_needed()
                page.evaluate("window.scrollBy(0, -60)")
                total += _jpeg(page.screenshot(), out / "autopilot_figures.jpg")
                page.evaluate("document.querySelectorAll('details.tbl').forEach(d => d.open = true)")
                page.locator("span.part").first.scroll_into_view_if_needed()
                page.evaluate("window.scrollBy(0, -120)")
                total += _jpeg(page.screenshot(), out / "autopilot_tables.jpg")
            page.close()
            print(f"{name}: done", flush=True)
        browser.close()
    print(f"wrote screenshots of {len(names)} reports to {out} ({total / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
