"""HTML reports from study results.

A report is a list of :class:`Section` objects, each with text, tables and figures. Every
study kind (the LTI workbench, FO/TD designs, ARSO, word-length studies) produces sections;
:func:`write_report` renders all of them in memory first, writes them into a staging folder
and swaps it in, so an existing report is never mixed with a new one or lost on a failure.
CSV text cells that a spreadsheet would run as a formula are neutralized (:func:`csv_cell`).

Files written into ``out_dir``:

- ``report.html``: self-contained (plots embedded as base64 PNG);
- one PNG per figure (``<figure name>.png``);
- ``results.json``: every section's ``data`` under its key, plus the tidy records;
- ``results.csv``: the tidy records (one row per measurement);
- ``<name>.csv`` for every extra table a section asks to export.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
import re
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Mapping, Sequence

from ._io import atomic_write_text, check_out_path, write_folder

__all__ = ["Table", "FigureItem", "Section", "write_report", "render_html", "to_jsonable"]


@dataclass(frozen=True)
class Table:
    """A table: column names and rows (sequences of cells). ``export`` names a CSV file."""

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    caption: str = ""
    export: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "rows", tuple(tuple(r) for r in self.rows))
        for r in self.rows:
            if len(r) != len(self.columns):
                raise ValueError(
                    f"table row has {len(r)} cells but the table has {len(self.columns)} columns"
                )


@dataclass(frozen=True)
class FigureItem:
    """A matplotlib figure to embed, saved as ``<name>.png``."""

    name: str
    figure: Any
    caption: str = ""

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", self.name):
            raise ValueError(f"figure name {self.name!r} must use only letters, digits, '_', '-', '.'")


@dataclass(frozen=True)
class Section:
    """One part of a report.

    ``text`` is plain text; blank lines separate paragraphs (it is HTML-escaped).
    ``data`` goes into ``results.json`` under ``key`` (default: the title).
    ``records`` are tidy rows (dicts with the same keys) appended to ``results.csv``.
    """

    title: str
    text: str = ""
    tables: tuple[Table, ...] = ()
    figures: tuple[FigureItem, ...] = ()
    data: Mapping[str, Any] = field(default_factory=dict)
    records: tuple[Mapping[str, Any], ...] = ()
    key: str | None = None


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


def _fmt(cell: Any) -> str:
    if isinstance(cell, bool) or cell is None:
        return "" if cell is None else str(cell)
    if isinstance(cell, int):
        return str(cell)
    if isinstance(cell, float):
        if not math.isfinite(cell):
            return "unstable" if math.isinf(cell) else "n/a"
        return f"{cell:.6g}"
    try:
        import numpy as np

        if isinstance(cell, np.generic):
            return _fmt(cell.item())
    except ImportError:  # pragma: no cover
        pass
    return str(cell)




_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{border-bottom:2px solid #446;padding-bottom:.2em}h2{margin-top:2em;color:#335}
.tw{overflow-x:auto;max-width:100%;margin:1em 0}table{border-collapse:collapse;font-size:.85em}th,td{border:1px solid #bbc;padding:.2em .5em;text-align:right;white-space:nowrap}
th{background:#eef}td:first-child,th:first-child{text-align:left}caption{caption-side:top;text-align:left;font-style:italic;padding:.3em 0}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-style:italic;color:#555}
.meta{color:#666;font-size:.85em}nav ul{columns:2}
"""


def render_html(title: str, sections: Sequence[Section], pngs: Mapping[str, bytes], meta: str = "") -> str:
    """Render the report as one self-contained HTML page."""
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if meta:
        out.append(f'<p class="meta">{html.escape(meta)}</p>')
    out.append("<nav><ul>")
    for i, s in enumerate(sections):
        out.append(f'<li><a href="#s{i}">{html.escape(s.title)}</a></li>')
    out.append("</ul></nav>")
    for i, s in enumerate(sections):
        out.append(f'<section id="s{i}"><h2>{html.escape(s.title)}</h2>')
        for para in [p.strip() for p in s.text.split("\n\n") if p.strip()]:
            out.append(f"<p>{html.escape(para)}</p>")
        for t in s.tables:
            out.append('<div class="tw"><table>')
            if t.caption:
                out.append(f"<caption>{html.escape(t.caption)}</caption>")
            out.append("<tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in t.columns) + "</tr>")
            for r in t.rows:
                out.append("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in r) + "</tr>")
            out.append("</table></div>")
        for f in s.figures:
            b64 = base64.b64encode(pngs[f.name]).decode("ascii")
            out.append(
                f'<figure><img alt="{html.escape(f.caption or f.name)}" src="data:image/png;base64,{b64}">'
                f"<figcaption>{html.escape(f.caption)} ({html.escape(f.name)}.png)</figcaption></figure>"
            )
        out.append("</section>")
    out.append("</body></html>")
    return "\n".join(out)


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
    jobs: int | None = None,
) -> dict[str, Path]:
    """Render ``sections`` and write the report files into ``out_dir``.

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
    from ._figrender import render_pngs

    pngs = render_pngs({f.name: f.figure for s in sections for f in s.figures}, jobs=jobs)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    try:
        from importlib.metadata import version

        ver = version("sdpkit")
    except Exception:  # pragma: no cover
        ver = "unknown"
    page = render_html(title, sections, pngs, meta=f"sdpkit {ver}, generated {stamp}")

    records = [dict(r) for s in sections for r in s.records]
    columns: list[str] = []
    for r in records:
        for k in r:
            if k not in columns:
                columns.append(k)
    files: dict[str, bytes] = {}
    files["report.html"] = page.encode("utf-8")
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


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as JSON atomically (numpy and non-finite values converted)."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2) + "\n")
