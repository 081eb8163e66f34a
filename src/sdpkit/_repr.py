"""Short ``repr`` and an escaped ``_repr_html_`` for sdpkit's result dataclasses.

A dataclass's generated ``repr`` prints every field in full: a sweep's 1,200 records, a
response's arrays. :func:`notebook_repr` (a class decorator, applied above
``@dataclass``) replaces it by one line of at most :data:`MAX_REPR` characters naming the
class and its fields, arrays and long sequences summarized (``array(shape=(201,))``,
``[1200 SweepRecord]``); a ``__repr__`` the class writes itself is kept. It also gives the
class a ``_repr_html_`` (a notebook shows a small table of the fields, every text
HTML-escaped); a class with a ``table()``-like view can define ``_repr_html_`` itself.
"""

from __future__ import annotations

import dataclasses
import html
import math
from typing import Any, TypeVar

import numpy as np

__all__ = ["MAX_REPR", "notebook_repr", "summarize", "short_repr", "html_fields"]

#: the longest ``repr`` of a result, in characters
MAX_REPR = 300
C = TypeVar("C", bound=type)


def _num(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (complex, np.complexfloating)):
        return f"{complex(v):.4g}"
    f = float(v)
    return f"{f:.6g}" if math.isfinite(f) else str(f)


def _is_scalar(v: Any) -> bool:
    return isinstance(v, (bool, int, float, complex, np.number, np.bool_))


def summarize(value: Any, width: int = 48) -> str:
    """One short text for ``value``: numbers to 6 digits, small arrays and sequences in
    full, large ones by shape or count and element type, other objects by their own short
    ``repr`` when it fits in ``width``, else by class name."""
    if value is None or isinstance(value, (bool, np.bool_)):
        return str(value if value is None else bool(value))
    if _is_scalar(value):
        return _num(value)
    if isinstance(value, str):
        s = repr(value)
        return s if len(s) <= width else s[: width - 4] + "...'"
    if isinstance(value, np.ndarray):
        if value.size <= 6 and value.ndim <= 1 and value.dtype.kind in "biufc":
            s = "array([" + ", ".join(_num(x) for x in value.ravel()) + "])"
            if len(s) <= width:
                return s
        return f"array(shape={value.shape}, {value.dtype})"
    if isinstance(value, (tuple, list, set, frozenset)):
        items = list(value)
        open_, close = ("[", "]") if isinstance(value, list) else ("(", ")")
        if all(_is_scalar(x) or isinstance(x, str) for x in items):
            s = open_ + ", ".join(summarize(x, 16) for x in items) + ("," if len(items) == 1 and open_ == "(" else "") + close
            if len(s) <= width:
                return s
            if all(_is_scalar(x) for x in items) and items:
                return f"[{len(items)} numbers, {_num(min(items, key=abs))} .. {_num(max(items, key=abs))}]"
        kinds = sorted({type(x).__name__ for x in items})
        if len(items) <= 3:
            s = open_ + ", ".join(summarize(x, width // max(len(items), 1)) for x in items) + close
            if len(s) <= width:
                return s
        return f"[{len(items)} {'/'.join(kinds)}]"
    if isinstance(value, dict):
        keys = ", ".join(str(k) for k in list(value)[:4])
        s = "{" + keys + (", ..." if len(value) > 4 else "") + "}"
        return s if len(s) <= width else f"{{{len(value)} keys}}"
    try:
        s = repr(value)
    except Exception:  # a repr that fails is no reason to fail here
        s = ""
    if s and len(s) <= width and "\n" not in s:
        return s
    name = getattr(value, "label", None) or getattr(value, "name", None)
    if isinstance(name, str) and len(name) + len(type(value).__name__) + 3 <= width:
        return f"<{type(value).__name__} {name}>"
    return f"<{type(value).__name__}>"


def _fields(obj: Any) -> list[tuple[str, Any]]:
    out = []
    for f in dataclasses.fields(obj):
        if f.name.startswith("_") or not f.repr:
            continue
        out.append((f.name, getattr(obj, f.name, None)))
    return out


def short_repr(obj: Any, limit: int = MAX_REPR) -> str:
    """``Name(field=summary, ...)`` in at most ``limit`` characters."""
    name = type(obj).__name__
    parts: list[str] = []
    used = len(name) + 2
    fields = _fields(obj)
    for k, v in fields:
        part = f"{k}={summarize(v)}"
        if used + len(part) + 2 > limit - 5:
            parts.append("...")
            break
        parts.append(part)
        used += len(part) + 2
    return f"{name}({', '.join(parts)})"


def html_fields(obj: Any, title: str | None = None) -> str:
    """A small HTML table of ``obj``'s fields (every text escaped)."""
    head = html.escape(title if title is not None else type(obj).__name__)
    rows = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                   f"<td style='text-align:left'><code>{html.escape(summarize(v, 100))}</code></td></tr>"
                   for k, v in _fields(obj))
    return f"<div><b>{head}</b><table>{rows}</table></div>"


def _generated(method: Any) -> bool:
    """Whether ``method`` is the ``__repr__`` dataclasses wrote (its code comes from a string)."""
    f = getattr(method, "__wrapped__", method)
    code = getattr(f, "__code__", None)
    return code is None or code.co_filename == "<string>"


def _repr(self: Any) -> str:
    return short_repr(self)


def _repr_html_(self: Any) -> str:
    return html_fields(self, repr(self) if len(repr(self)) <= 120 else type(self).__name__)


def notebook_repr(cls: C) -> C:
    """Class decorator (above ``@dataclass``): a short ``__repr__`` unless the class wrote
    its own, and an escaped ``_repr_html_`` unless it defines one."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"notebook_repr decorates dataclasses, not {cls.__name__}")
    if _generated(cls.__dict__.get("__repr__", cls.__repr__)):
        cls.__repr__ = _repr  # type: ignore[method-assign]
    if "_repr_html_" not in cls.__dict__:
        cls._repr_html_ = _repr_html_  # type: ignore[attr-defined]
    return cls
