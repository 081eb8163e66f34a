"""HTML reports from study results.

A report is a list of :class:`Section` objects, each with text, tables and figures. Every
study kind (the LTI workbench, FO/TD designs, ARSO, word-length studies) produces sections;
:func:`write_report` renders all of them in memory first, writes them into a staging folder
and swaps it in, so an existing report is never mixed with a new one or lost on a failure.
CSV text cells that a spreadsheet would run as a formula are neutralized (:func:`csv_cell`).

The page (:mod:`._html`) answers first: a Summary of every section's :class:`Answer`
(question, answer, answer table, what was flagged), then each section's text, figures and
tables. Figures are interactive plotly figures read off the matplotlib figures
(:mod:`._plotly`, plotly.js embedded once, offline) when plotly is installed; the PNGs are
written either way. ``pdf=True`` also prints the page to ``report.pdf`` with a headless
Chromium (:mod:`._pdf`).

Files written into ``out_dir``:

- ``report.html``: self-contained (interactive figures, or PNGs embedded as base64);
- ``report.pdf`` when asked for;
- one PNG per figure (``<figure name>.png``);
- ``results.json``: every section's ``data`` under its key, plus the tidy records;
- ``results.csv``: the tidy records (one row per measurement);
- ``<name>.csv`` for every extra table a section asks to export.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Mapping, Sequence

from .._io import atomic_write_text, check_out_path, write_folder
from .._repr import notebook_repr
from ._tables import fmt_cell as _fmt  # noqa: F401 - the cell format, kept under its old name

__all__ = ["Table", "FigureItem", "Section", "Answer", "write_report", "render_html", "to_jsonable", "csv_cell",
           "write_json"]


@notebook_repr
@dataclass(frozen=True)
class Table:
    """A table: column names and rows (sequences of cells). ``export`` names a CSV file;
    ``hidden``: exported only, not shown on the page (e.g. the long form of a matrix shown)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    caption: str = ""
    export: str | None = None
    hidden: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "rows", tuple(tuple(r) for r in self.rows))
        for r in self.rows:
            if len(r) != len(self.columns):
                raise ValueError(
                    f"table row has {len(r)} cells but the table has {len(self.columns)} columns"
                )


@notebook_repr
@dataclass(frozen=True)
class FigureItem:
    """A matplotlib figure to embed, saved as ``<name>.png``.

    ``figure``: the Figure, or a builder (a zero-argument callable returning it) that
    :func:`write_report` calls in the process rendering the figure, so figures are built in
    parallel (:func:`sdpkit._figrender.render_figures`); :meth:`build` gives the Figure
    either way. ``caption``: text, or a callable ``caption(figure) -> str`` for a caption
    that depends on what the figure left out (:meth:`caption_for`)."""

    name: str
    figure: Any
    caption: Any = ""

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", self.name):
            raise ValueError(f"figure name {self.name!r} must use only letters, digits, '_', '-', '.'")
        if not (isinstance(self.caption, str) or callable(self.caption)):
            raise TypeError(f"figure {self.name!r}: caption must be text or a callable, got {type(self.caption).__name__}")

    def build(self) -> Any:
        """The matplotlib Figure (a builder is called once; later calls return the same one)."""
        from .._figrender import build_figure

        fig = self.__dict__.get("_built")
        if fig is None:
            fig = build_figure(self.figure)
            object.__setattr__(self, "_built", fig)
        return fig

    def caption_for(self, fig: Any = None) -> str:
        """The caption text (a callable caption is given the figure, built if not passed)."""
        if isinstance(self.caption, str):
            return self.caption
        return str(self.caption(self.build() if fig is None else fig))


@notebook_repr
@dataclass(frozen=True)
class Answer:
    """What a study asked and what it found, shown in the report's Summary at the top.

    ``kind`` names the study ("LTI workbench sweep", "FO design", ...); ``answer`` is plain
    text (its first paragraph in bold); ``table`` an optional answer table; ``flagged``
    one line per method or point left out of the answer and why."""

    question: str
    answer: str
    table: Table | None = None
    flagged: tuple[str, ...] = ()
    kind: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "flagged", tuple(str(f) for f in self.flagged))


@notebook_repr
@dataclass(frozen=True)
class Section:
    """One part of a report.

    ``text`` is plain text; blank lines separate paragraphs (it is HTML-escaped).
    ``data`` goes into ``results.json`` under ``key`` (default: the title).
    ``records`` are tidy rows (dicts with the same keys) appended to ``results.csv``.
    ``answer``: the section's entry in the Summary (:class:`Answer`).
    """

    title: str
    text: str = ""
    tables: tuple[Table, ...] = ()
    figures: tuple[FigureItem, ...] = ()
    data: Mapping[str, Any] = field(default_factory=dict)
    records: tuple[Mapping[str, Any], ...] = ()
    key: str | None = None
    answer: Answer | None = None


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats to JSON-safe values (None)."""
    try:
        import numpy as np
    except ImportError:  # pragma: no cover
        np = None
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if np is not None:
        if isinstance(obj, np.ndarray):
            return to_jsonable(obj.tolist())
        if isinstance(obj, np.generic):
            return to_jsonable(obj.item())
    if isinstance(obj, complex):
        return {"re": to_jsonable(obj.real), "im": to_jsonable(obj.imag)}
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    if hasattr(obj, "__dataclass_fields__"):
        return {k: to_jsonable(getattr(obj, k)) for k in obj.__dataclass_fields__}
    return str(obj)




def render_html(title: str, sections: Sequence[Section], pngs: Mapping[str, bytes], meta: str = "",
                specs: Mapping[str, str] | None = None, plotly_js: str | None = None) -> str:
    """Render the report as one self-contained HTML page (see :mod:`sdpkit.report._html`)."""
    from ._html import render_page

    return render_page(title, sections, pngs, meta=meta, specs=specs, plotly_js=plotly_js)


def prepare_figures(*modules: str) -> None:
    """Import what rendering a report's figures needs (matplotlib's Agg canvas, the figure
    style and renderer, the plotly spec writer, the page) and ``modules`` (the figure
    builders), and read plotly.js: for a caller to run while other work runs (a sweep's
    ``meanwhile``), so the forked render processes inherit it all. Draws nothing; a module
    that does not import is left to the real use to report."""
    import importlib

    for name in ("matplotlib.backends.backend_agg", "sdpkit._figstyle", "sdpkit._figrender", "sdpkit.report._plotly",
                 "sdpkit.report._html", *modules):
        try:
            importlib.import_module(name)
        except ImportError:
            return
    from ._plotly import plotly_js, plotly_missing

    if plotly_missing() is None:
        plotly_js()


def figure_specs(sections: Sequence[Section]) -> tuple[dict[str, str] | None, str | None]:
    """(figure name -> plotly spec JSON, plotly.js source), or (None, None) without plotly."""
    from ._plotly import figure_spec, plotly_js, plotly_missing, spec_json

    if plotly_missing() is not None:
        return None, None
    specs = {f.name: spec_json(figure_spec(f.build())) for s in sections for f in s.figures}
    return specs, (plotly_js() if specs else None)


def _render_figures(sections: Sequence[Section], interactive: bool, jobs: int | None
                    ) -> tuple[list[Section], dict[str, bytes], dict[str, str] | None, str | None]:
    """Build and render every figure (over ``jobs`` processes, each figure's PNG, plotly
    spec and caption where it is built): (sections with their captions as text, PNGs,
    specs or None, plotly.js or None)."""
    from dataclasses import replace

    from .._figrender import render_figures
    from ._plotly import figure_spec, plotly_js, plotly_missing, spec_json

    items = {f.name: f for s in sections for f in s.figures}
    with_specs = interactive and plotly_missing() is None

    def extract(name: str, fig: Any) -> tuple[str | None, str]:
        return (spec_json(figure_spec(fig)) if with_specs else None), items[name].caption_for(fig)

    out = render_figures({n: f.__dict__.get("_built", f.figure) for n, f in items.items()}, jobs=jobs, extract=extract)
    pngs = {n: png for n, (png, _) in out.items()}
    specs = {n: spec for n, (_, (spec, _c)) in out.items()} if with_specs else None
    done = [replace(s, figures=tuple(replace(f, caption=out[f.name][1][1]) for f in s.figures)) if s.figures else s
            for s in sections]
    return done, pngs, specs, (plotly_js() if specs else None)


_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(cell: Any) -> Any:
    """A CSV cell: floats by ``repr``, text that starts like a spreadsheet formula
    (``= + - @``, tab, carriage return) prefixed with ``'`` so it stays text. Numbers
    (including negative ones) are written as numbers."""
    if cell is None:
        return ""
    if isinstance(cell, float):
        return repr(float(cell))
    if isinstance(cell, str) and cell.startswith(_FORMULA_START):
        try:
            float(cell)
            return cell  # a number written as text ("-0.5") stays as it is
        except ValueError:
            return "'" + cell
    return cell


def _csv_text(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([csv_cell(str(c)) for c in columns])
    for r in rows:
        w.writerow([csv_cell(c) for c in r])
    return buf.getvalue()


def write_report(
    out_dir: str | Path,
    title: str,
    sections: Sequence[Section],
    *,
    extra: Mapping[str, Any] | None = None,
    interactive: bool = True,
    pdf: bool = False,
    jobs: int | None = None,
) -> dict[str, Path]:
    """Render ``sections`` and write the report files into ``out_dir``.

    ``interactive``: plotly figures in the page when plotly is installed (else the PNGs are
    embedded); ``pdf``: also ``report.pdf``, printed by a headless Chromium (a
    :class:`sdpkit.report._pdf.PdfError` naming how to get one, before anything is
    rendered, when there is none).

    Everything (figures, HTML, JSON, CSV) is rendered in memory, written into a staging
    folder beside ``out_dir`` and swapped in (:func:`sdpkit._io.write_folder`): ``out_dir``
    holds the whole previous report or the whole new one, never a mix. Files in ``out_dir``
    that the previous report did not write are kept. Returns file name -> path.
    ``jobs``: processes rendering the PNGs (None: ``SDPKIT_RENDER_JOBS``, else 1; 0: one
    per CPU; see :func:`sdpkit._figrender.render_pngs`).
    """
    out_dir = check_out_path(out_dir, folder=True)
    names = [f.name for s in sections for f in s.figures]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"figure names must be unique in a report; repeated: {sorted(dup)}")
    if pdf:
        from ._pdf import NO_BROWSER, PdfError, find_browser

        if find_browser() is None:
            raise PdfError(NO_BROWSER)
    sections, pngs, specs, js = _render_figures(sections, interactive, jobs)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    try:
        from importlib.metadata import version

        ver = version("sdpkit")
    except Exception:  # pragma: no cover
        ver = "unknown"
    page = render_html(title, sections, pngs, meta=f"sdpkit {ver}, generated {stamp}", specs=specs, plotly_js=js)

    records = [dict(r) for s in sections for r in s.records]
    columns: list[str] = []
    for r in records:
        for k in r:
            if k not in columns:
                columns.append(k)
    files: dict[str, bytes] = {}
    files["report.html"] = page.encode("utf-8")
    if pdf:
        files["report.pdf"] = _pdf_bytes(files["report.html"])
    payload = {"title": title, "sections": {}, "records": to_jsonable(records)}
    for s in sections:
        if s.data:
            payload["sections"][s.key or s.title] = to_jsonable(dict(s.data))
    if extra:
        payload.update(to_jsonable(dict(extra)))
    files["results.json"] = (json.dumps(payload, indent=2) + "\n").encode("utf-8")
    files["results.csv"] = _csv_text(columns, [[r.get(c) for c in columns] for r in records]).encode("utf-8")
    for s in sections:
        for t in s.tables:
            if t.export:
                name = t.export if t.export.endswith(".csv") else t.export + ".csv"
                if name in files:
                    raise ValueError(f"two tables export to the same file {name!r}")
                files[name] = _csv_text(t.columns, t.rows).encode("utf-8")
    for n, b in pngs.items():
        files[f"{n}.png"] = b

    return write_folder(out_dir, files)


def _pdf_bytes(page: bytes) -> bytes:
    import tempfile

    from ._pdf import html_to_pdf

    with tempfile.TemporaryDirectory(prefix="sdpkit-report-") as tmp:
        p = Path(tmp) / "report.html"
        p.write_bytes(page)
        return html_to_pdf(p)


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as JSON atomically (numpy and non-finite values converted)."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2) + "\n")
