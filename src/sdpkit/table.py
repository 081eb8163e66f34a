"""Labelled tables and tidy (long-format) data for notebooks.

:class:`Table` is a 2-D ``numpy.ndarray`` that also knows its row and column labels
(``SweepResult.table()``: methods x sampling periods), so code that used the bare array
keeps working while a notebook shows labels (``_repr_html_``), and
:meth:`Table.to_pandas` gives one row per cell. Result objects with a ``tidy()`` method
(:class:`Tidy`) give ``to_pandas()``: the rows as a ``pandas.DataFrame`` in tidy long
format (one observation per row, one variable per column). pandas is optional: without
it ``to_pandas`` says so in one line and ``tidy()`` (a list of dicts) still works.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["Table", "Tidy", "frame", "PANDAS_MISSING"]

PANDAS_MISSING = ("to_pandas needs pandas, which is not installed (pip install pandas); without it use "
                  ".tidy() (a list of dicts, one per row) or the labelled tables")


def frame(rows: Iterable[Mapping[str, Any]], columns: Sequence[str] | None = None) -> Any:
    """A ``pandas.DataFrame`` of ``rows`` (a clear ImportError when pandas is missing)."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(PANDAS_MISSING) from None
    rows = list(rows)
    return pd.DataFrame(rows, columns=list(columns) if columns is not None else None)


class Tidy:
    """Mixin: ``to_pandas()`` from the class's ``tidy()`` rows."""

    def tidy(self) -> list[dict[str, Any]]:  # pragma: no cover - every user defines it
        raise NotImplementedError

    def to_pandas(self) -> Any:
        """The result in tidy long format as a ``pandas.DataFrame`` (one row per
        observation; see ``tidy()`` for the columns). Needs pandas."""
        rows = self.tidy()
        return frame(rows, list(rows[0]) if rows else None)


def _label(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.6g}"
    return str(v)


def _cell(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f"{f:.4g}" if math.isfinite(f) else ("-" if math.isnan(f) else str(f))
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    return str(v)


class Table(np.ndarray):
    """A 2-D array with labelled rows and columns.

    ``rows``/``columns``: one label per row/column; ``row_name``/``column_name``: what
    they are (``"method"``, ``"T"``); ``value_name``: what the cells hold (``"mse"``);
    ``title``: a caption. Arithmetic keeps the labels; indexing and reductions give plain
    arrays. ``Table.at(row, column)`` looks a cell up by its labels."""

    rows: tuple[Any, ...]
    columns: tuple[Any, ...]
    row_name: str
    column_name: str
    value_name: str
    title: str

    def __new__(cls, values: Any, rows: Sequence[Any], columns: Sequence[Any], *, row_name: str = "row",
                column_name: str = "column", value_name: str = "value", title: str = "") -> Table:
        arr = np.asarray(values)
        if arr.ndim != 2:
            raise ValueError(f"a Table is 2-D, got shape {arr.shape}")
        if arr.shape != (len(rows), len(columns)):
            raise ValueError(f"a Table of shape {arr.shape} needs {arr.shape[0]} row and {arr.shape[1]} column "
                             f"labels, got {len(rows)} and {len(columns)}")
        obj = arr.view(cls)
        obj.rows, obj.columns = tuple(rows), tuple(columns)
        obj.row_name, obj.column_name, obj.value_name, obj.title = row_name, column_name, value_name, title
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        if obj is None:
            return
        for k, default in (("rows", None), ("columns", None), ("row_name", "row"), ("column_name", "column"),
                           ("value_name", "value"), ("title", "")):
            setattr(self, k, getattr(obj, k, default))

    def __array_wrap__(self, out: Any, context: Any = None, return_scalar: bool = False) -> Any:
        if out.shape != self.shape or self.rows is None:  # a reduction: the labels no longer apply
            out = np.asarray(out)
            return out[()] if return_scalar else out
        return super().__array_wrap__(out, context, return_scalar)

    def __getitem__(self, key: Any) -> Any:
        return np.asarray(self)[key]

    def __reduce__(self) -> Any:  # pickles as a plain array (labels are a view)
        return np.asarray(self).__reduce__()

    @property
    def labelled(self) -> bool:
        return self.rows is not None and self.columns is not None and self.shape == (len(self.rows),
                                                                                   len(self.columns))

    def at(self, row: Any, column: Any) -> Any:
        """The cell at row label ``row`` and column label ``column`` (floats matched to 1e-12)."""
        def find(labels: tuple[Any, ...], v: Any, what: str) -> int:
            for i, lab in enumerate(labels):
                if lab == v or (isinstance(v, (int, float)) and isinstance(lab, (int, float, np.number))
                                and math.isclose(float(lab), float(v), rel_tol=1e-12)):
                    return i
            raise KeyError(f"no {what} {v!r}; {what}s: {list(labels)}")

        return np.asarray(self)[find(self.rows, row, self.row_name), find(self.columns, column, self.column_name)]

    def tidy(self) -> list[dict[str, Any]]:
        """One dict per cell: ``{row_name: ..., column_name: ..., value_name: ...}``."""
        a = np.asarray(self)
        return [{self.row_name: r, self.column_name: c, self.value_name: a[i, j].item() if hasattr(a[i, j], "item")
                 else a[i, j]} for i, r in enumerate(self.rows) for j, c in enumerate(self.columns)]

    def to_pandas(self, wide: bool = False) -> Any:
        """Tidy long ``pandas.DataFrame`` (one row per cell); ``wide=True``: the grid itself,
        rows and columns labelled. Needs pandas."""
        if wide:
            frame([])  # the pandas check
            import pandas as pd

            df = pd.DataFrame(np.asarray(self), index=list(self.rows), columns=list(self.columns))
            df.index.name, df.columns.name = self.row_name, self.column_name
            return df
        return frame(self.tidy(), [self.row_name, self.column_name, self.value_name])

    def _text(self, max_rows: int = 12, max_cols: int = 8) -> str:
        a = np.asarray(self)
        cols = list(range(min(len(self.columns), max_cols)))
        rws = list(range(min(len(self.rows), max_rows)))
        head = [self.row_name + " \\ " + self.column_name] + [_label(self.columns[j]) for j in cols]
        body = [[_label(self.rows[i])] + [_cell(a[i, j]) for j in cols] for i in rws]
        widths = [max(len(r[k]) for r in [head, *body]) for k in range(len(head))]
        lines = ["  ".join(s.rjust(w) if k else s.ljust(w) for k, (s, w) in enumerate(zip(r, widths)))
                 for r in [head, *body]]
        more = []
        if len(self.rows) > max_rows:
            more.append(f"{len(self.rows) - max_rows} more rows")
        if len(self.columns) > max_cols:
            more.append(f"{len(self.columns) - max_cols} more columns")
        return "\n".join(lines + ([f"({', '.join(more)})"] if more else []))

    def __repr__(self) -> str:
        if not self.labelled:
            return repr(np.asarray(self))
        cap = f"Table {self.title!r}: " if self.title else "Table: "
        return (f"{cap}{self.value_name} by {self.row_name} ({len(self.rows)}) and {self.column_name} "
                f"({len(self.columns)})\n{self._text()}")

    def __str__(self) -> str:
        return self._text() if self.labelled else str(np.asarray(self))

    def _repr_html_(self) -> str:
        if not self.labelled:
            return "<pre>" + html.escape(repr(np.asarray(self))) + "</pre>"
        a = np.asarray(self)
        e = html.escape
        head = "".join(f"<th>{e(_label(c))}</th>" for c in self.columns)
        body = "".join("<tr><th style='text-align:left'>" + e(_label(r)) + "</th>"
                       + "".join(f"<td>{e(_cell(a[i, j]))}</td>" for j in range(len(self.columns))) + "</tr>"
                       for i, r in enumerate(self.rows))
        cap = f"<caption>{e(self.title)}</caption>" if self.title else ""
        return (f"<table>{cap}<thead><tr><th>{e(self.row_name)} \\ {e(self.column_name)}</th>{head}</tr></thead>"
                f"<tbody>{body}</tbody></table>")
