"""Tables on the page: cell text, a width estimate, and splitting a wide table.

A table wider than the page is split into several tables of consecutive columns, each
repeating the key columns (the leading text columns: method, input, ...), so no column is
hidden in a horizontal scroll box. The width is estimated from the text length of every
cell (DejaVu Sans at the report's table font size, 13.6 px; bold headers), which errs on
the wide side: a table estimated narrower than the limit fits at 1280 px (the browser
tests check that in Chromium).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

__all__ = ["fmt_cell", "estimate_width", "key_columns", "split_table", "TABLE_PX", "WRAP_CHARS"]

#: the widest a table may be (px): the page's 1100 px content less a margin
TABLE_PX = 1040
#: text cells longer than this wrap (the column is at most this many characters wide)
WRAP_CHARS = 42
_CELL_PX = 8.0      # px per character of a cell (digits and lowercase, 13.6 px DejaVu Sans)
_HEAD_PX = 8.8      # px per character of a bold header
_PAD_PX = 15.0      # padding and border of one cell


def fmt_cell(cell: Any) -> str:
    """A table cell as text: 6 significant digits, 'unstable' for inf, 'n/a' for NaN,
    blank for None."""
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
            return fmt_cell(cell.item())
    except ImportError:  # pragma: no cover
        pass
    return str(cell)


def _col_px(header: str, cells: Sequence[str]) -> float:
    longest = max((min(len(c), WRAP_CHARS) for c in cells), default=0)
    head = max((len(w) for w in str(header).split()), default=0) if len(str(header)) > WRAP_CHARS else len(str(header))
    return max(longest * _CELL_PX, head * _HEAD_PX) + _PAD_PX


def estimate_width(columns: Sequence[str], text_rows: Sequence[Sequence[str]]) -> float:
    """Estimated rendered width (px) of a table of text cells."""
    return sum(_col_px(c, [r[j] for r in text_rows]) for j, c in enumerate(columns))


def key_columns(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> int:
    """How many leading columns name the row (every cell text or blank), at most 3 and
    fewer than the columns."""
    k = 0
    for j in range(min(3, len(columns) - 1)):
        if rows and all(isinstance(r[j], str) or r[j] is None for r in rows):
            k += 1
        else:
            break
    return max(k, 1) if len(columns) > 1 else 0


def split_table(columns: Sequence[str], text_rows: Sequence[Sequence[str]], keys: int,
                limit: float = TABLE_PX) -> list[list[int]]:
    """Column index groups, each starting with the ``keys`` key columns, each estimated to
    fit in ``limit`` px (a single over-wide column still gets a group of its own)."""
    n = len(columns)
    widths = [_col_px(columns[j], [r[j] for r in text_rows]) for j in range(n)]
    if sum(widths) <= limit or n <= keys + 1:
        return [list(range(n))]
    base = list(range(keys))
    room = limit - sum(widths[:keys])
    groups: list[list[int]] = []
    cur: list[int] = []
    used = 0.0
    for j in range(keys, n):
        if cur and used + widths[j] > room:
            groups.append(base + cur)
            cur, used = [], 0.0
        cur.append(j)
        used += widths[j]
    if cur:
        # balance the last two groups, so the tail is not a lone column
        if groups and len(cur) < (len(groups[-1]) - keys) // 2:
            prev = groups.pop()[keys:]
            allc = prev + cur
            half = (len(allc) + 1) // 2
            a, b = allc[:half], allc[half:]
            if sum(widths[j] for j in a) <= room and sum(widths[j] for j in b) <= room:
                groups.append(base + a)
                cur = b
            else:
                groups.append(base + prev)
        groups.append(base + cur)
    return groups
