"""Fixtures of the browser tests: a headless Chromium driven by Playwright for Python
(Debian's /usr/bin/chromium, or SDPKIT_CHROMIUM; ``playwright install`` is never needed),
and example reports written once per session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def chromium_path() -> str | None:
    from sdpkit.report._pdf import find_browser

    return find_browser()


@pytest.fixture(scope="session")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install playwright)")
    exe = chromium_path()
    if exe is None:
        pytest.skip("no Chromium found (apt-get install chromium, or set SDPKIT_CHROMIUM)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--disable-dev-shm-usage"])
        yield b
        b.close()


_REPORTS: dict[str, Path] = {}


@pytest.fixture(scope="session")
def example_report(tmp_path_factory):
    """``example_report("autopilot")``: the folder of that example's report (written once)."""
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    from sdpkit.project import run_project

    def make(name: str) -> Path:
        if name not in _REPORTS:
            out = tmp_path_factory.mktemp(f"report-{name}") / "r"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cwd = os.getcwd()
                try:
                    os.chdir(ROOT)
                    run_project(EXAMPLES / f"{name}.toml", out)
                finally:
                    os.chdir(cwd)
            _REPORTS[name] = out
        return _REPORTS[name]

    return make
