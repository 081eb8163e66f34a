"""report.pdf through a headless Chromium (or Chrome) when one is installed.

:func:`find_browser` looks for ``SDPKIT_CHROMIUM`` (a path), then ``chromium``,
``chromium-browser``, ``google-chrome``, ``google-chrome-stable`` and ``chrome`` on the PATH.
:func:`html_to_pdf` prints an HTML file to PDF bytes with the page's print stylesheet:
the page is opened with ``#print`` in its address, so every collapsed table is opened and
the figures are drawn at the printed width before the browser prints.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import OutputError

__all__ = ["find_browser", "html_to_pdf", "NO_BROWSER", "PdfError"]

_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")

#: the one-line error when no browser is found
NO_BROWSER = ("--pdf needs a headless Chromium or Chrome and none was found: install one "
              "(Debian/Ubuntu: apt-get install chromium; macOS: brew install --cask chromium) "
              "or set SDPKIT_CHROMIUM to its path")


class PdfError(OutputError):
    """The PDF could not be written (no browser, or the browser failed)."""


def find_browser() -> str | None:
    """The path of a Chromium-family browser, or None."""
    env = os.environ.get("SDPKIT_CHROMIUM", "").strip()
    if env:
        return env if os.path.isfile(env) and os.access(env, os.X_OK) else None
    for n in _NAMES:
        p = shutil.which(n)
        if p:
            return p
    return None


def html_to_pdf(html_path: str | os.PathLike, timeout: float = 600.0) -> bytes:
    """Print ``html_path`` to PDF with a headless browser and return the PDF's bytes."""
    exe = find_browser()
    if exe is None:
        raise PdfError(NO_BROWSER)
    url = Path(html_path).resolve().as_uri() + "#print"
    with tempfile.TemporaryDirectory(prefix="sdpkit-pdf-") as tmp:
        out = Path(tmp) / "report.pdf"
        cmd = [exe, "--headless", "--disable-gpu", "--no-sandbox", "--disable-dev-shm-usage",
               "--no-first-run", "--no-default-browser-check", "--disable-extensions",
               f"--user-data-dir={Path(tmp) / 'profile'}", "--no-pdf-header-footer",
               "--run-all-compositor-stages-before-draw", "--virtual-time-budget=5000",
               f"--print-to-pdf={out}", url]
        try:
            proc = subprocess.run(cmd, capture_output=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise PdfError(f"the browser {exe} did not print the report within {timeout:g} s") from None
        except OSError as exc:
            raise PdfError(f"the browser {exe} could not be started: {exc.strerror}") from None
        if not out.is_file() or out.stat().st_size == 0:
            tail = proc.stderr.decode("utf-8", "replace").strip().splitlines()[-1:] or ["no message"]
            raise PdfError(f"the browser {exe} wrote no PDF (exit {proc.returncode}): {tail[0][:200]}")
        data = out.read_bytes()
    if not data.startswith(b"%PDF"):
        raise PdfError(f"the browser {exe} wrote a file that is not a PDF")
    return data
