"""One reader for the tables of project and model files: types, ranges, sizes, one error format.

A :class:`TableReader` wraps one TOML table and an ``error(key, problem)`` factory (a
project's :meth:`~sdpkit.project.ProjectContext.error`, which words every problem as
``FILE: [TABLE.KEY] problem``). Each getter checks one key and returns its value or the
default; a bad value raises at once, naming the key and what is valid::

    r = TableReader(table, "parallel", ctx.error)
    r.only(KEYS)                                   # unknown keys, listing the valid ones
    T = r.numbers("T", positive=True, required=True, most=1000)
    slow = r.integer("slow_rate", lo=2, hi=64, default=2)

Sizes are checked before anything is allocated from them (``most=`` on lists).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["TableReader", "MISSING"]


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


#: "no default": the key is optional and absent means absent (the getter returns MISSING)
MISSING: Any = _Missing()


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class TableReader:
    """Checked access to the keys of one table (see the module docstring)."""

    def __init__(self, table: Any, name: str, error: Callable[[str, str], Exception]):
        self.name = name
        self.error = error
        if not isinstance(table, Mapping):
            raise error(name, f"must be a table, got {table!r}")
        self.table = table

    def where(self, key: str) -> str:
        return f"{self.name}.{key}" if key else self.name

    def fail(self, key: str, problem: str) -> Exception:
        """The exception for ``problem`` with ``key`` (to raise)."""
        return self.error(self.where(key), problem)

    def __contains__(self, key: str) -> bool:
        return key in self.table

    def only(self, valid: Iterable[str]) -> None:
        """Refuse keys outside ``valid``."""
        valid = set(valid)
        unknown = set(self.table) - valid
        if unknown:
            raise self.fail("", f"unknown keys {sorted(unknown)}; valid keys: {sorted(valid)}")

    def _get(self, key: str, default: Any, required: bool | str) -> Any:
        if key in self.table:
            return self.table[key]
        if required:
            what = required if isinstance(required, str) else "a value"
            raise self.fail(key, f"missing: {what}")
        return default

    def number(self, key: str, *, lo: float | None = None, hi: float | None = None, positive: bool = False,
               default: Any = MISSING, required: bool | str = False) -> Any:
        """A finite number (``positive``: > 0; ``lo``/``hi``: inclusive bounds)."""
        v = self._get(key, default, required)
        if v is default and key not in self.table:
            return v
        if not _is_number(v) or not math.isfinite(float(v)):
            raise self.fail(key, f"must be a finite number, got {v!r}")
        return float(self._range(key, v, lo, hi, positive))

    def integer(self, key: str, *, lo: int | None = None, hi: int | None = None, default: Any = MISSING,
                required: bool | str = False) -> Any:
        """A whole number (an integer in the file) within ``lo..hi``."""
        v = self._get(key, default, required)
        if v is default and key not in self.table:
            return v
        if not isinstance(v, int) or isinstance(v, bool):
            raise self.fail(key, f"must be an integer, got {v!r}")
        return int(self._range(key, v, lo, hi, False))

    def _range(self, key: str, v: Any, lo: Any, hi: Any, positive: bool) -> Any:
        if positive and not v > 0:
            raise self.fail(key, f"must be a positive number, got {v!r}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            rng = (f"from {lo} to {hi}" if lo is not None and hi is not None
                   else f">= {lo}" if lo is not None else f"<= {hi}")
            raise self.fail(key, f"must be {rng}, got {v!r}")
        return v

    def boolean(self, key: str, *, default: Any = MISSING, required: bool | str = False) -> Any:
        v = self._get(key, default, required)
        if v is default and key not in self.table:
            return v
        if not isinstance(v, bool):
            raise self.fail(key, f"must be true or false, got {v!r}")
        return v

    def choice(self, key: str, valid: Iterable[str], *, default: Any = MISSING, required: bool | str = False) -> Any:
        """One of the strings ``valid``."""
        valid = list(valid)
        v = self._get(key, default, required)
        if v is default and key not in self.table:
            return v
        if v not in valid:
            raise self.fail(key, f"must be one of {valid}, got {v!r}")
        return v

    def string(self, key: str, *, default: Any = MISSING, required: bool | str = False, what: str = "a name") -> Any:
        v = self._get(key, default, required)
        if v is default and key not in self.table:
            return v
        if not isinstance(v, str):
            raise self.fail(key, f"must be {what} (a string), got {v!r}")
        return v

    def _list(self, key: str, default: Any, required: bool | str, most: int, what: str) -> Any:
        v = self._get(key, default, required)
        if v is default and key not in self.table:
            return v
        if not isinstance(v, list) or not v:
            raise self.fail(key, f"must be a non-empty list of {what}, got {v!r}")
        if len(v) > most:
            raise self.fail(key, f"has {len(v)} entries; at most {most} are supported")
        return v

    def strings(self, key: str, *, default: Any = MISSING, required: bool | str = False, most: int = 1000,
                what: str = "names") -> Any:
        """A non-empty list of strings."""
        v = self._list(key, default, required, most, what)
        if v is default and key not in self.table:
            return v
        if not all(isinstance(x, str) for x in v):
            raise self.fail(key, f"must be a non-empty list of {what}, got {v!r}")
        return [str(x) for x in v]

    def numbers(self, key: str, *, positive: bool = False, integer: bool = False, lo: float | None = None,
                hi: float | None = None, default: Any = MISSING, required: bool | str = False, most: int = 100_000,
                what: str = "numbers") -> Any:
        """A non-empty list of finite numbers (``integer``: whole numbers) within the bounds."""
        v = self._list(key, default, required, most, what)
        if v is default and key not in self.table:
            return v
        for x in v:
            ok = (isinstance(x, int) and not isinstance(x, bool)) if integer else (_is_number(x) and math.isfinite(x))
            if not ok or (positive and not x > 0) or (lo is not None and x < lo) or (hi is not None and x > hi):
                bound = (" > 0" if positive else "") + (f" >= {lo}" if lo is not None else "") + \
                        (f" <= {hi}" if hi is not None else "")
                raise self.fail(key, f"must be a non-empty list of {what}{bound}, got {v!r}")
        return [int(x) for x in v] if integer else [float(x) for x in v]
