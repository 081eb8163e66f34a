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

from .errors import ConfigError

__all__ = ["TableReader", "MISSING", "did_you_mean", "file_error"]


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


#: "no default": the key is optional and absent means absent (the getter returns MISSING)
MISSING: Any = _Missing()


def did_you_mean(name: Any, valid: Iterable[str], label: str = "") -> str:
    """`` (did you mean 'x'?)`` for the closest valid name (``label``: `` ('nme': did you
    mean 'name'?)`` where several names are refused at once), or ``""``."""
    import difflib

    close = difflib.get_close_matches(str(name), [str(v) for v in valid], n=1, cutoff=0.6)
    if not close:
        return ""
    return f" ({label!r}: did you mean {close[0]!r}?)" if label else f" (did you mean {close[0]!r}?)"


def _span(lo: Any, hi: Any, positive: bool) -> str:
    """The valid range in words: ``a positive number``, ``in (0, 1]``, ``from 2 to 64``, ``>= 1``."""
    if positive:
        return f"in (0, {hi}]" if hi is not None else "a positive number"
    if lo is not None and hi is not None:
        return f"from {lo} to {hi}"
    return f">= {lo}" if lo is not None else f"<= {hi}"


def file_error(path: Any, cls: type[Exception] = ConfigError) -> Callable[[str, str], Exception]:
    """The error factory of a file: ``error(key, problem)`` -> ``cls("PATH: [KEY] problem")``."""
    return lambda key, problem: cls(f"{path}: [{key}] {problem}")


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
        unknown = sorted(set(self.table) - valid, key=str)
        if unknown:
            hints = "".join(did_you_mean(k, valid, k if len(unknown) > 1 else "") for k in unknown)
            raise self.fail("", f"unknown keys {unknown}{hints}; valid keys: {sorted(valid)}")

    def _take(self, key: str, default: Any, required: bool | str) -> tuple[bool, Any]:
        """``(True, value)`` for a key in the table, ``(False, default)`` for an absent
        optional one; an absent required key is the error ``missing: WHAT``."""
        if key in self.table:
            return True, self.table[key]
        if required:
            what = required if isinstance(required, str) else "a value"
            raise self.fail(key, f"missing: {what}")
        return False, default

    def _checked(self, key: str, default: Any, required: bool | str, ok: Callable[[Any], bool],
                 problem: Callable[[Any], str]) -> Any:
        present, v = self._take(key, default, required)
        if present and not ok(v):
            raise self.fail(key, problem(v))
        return v

    def number(self, key: str, *, lo: float | None = None, hi: float | None = None, positive: bool = False,
               default: Any = MISSING, required: bool | str = False) -> Any:
        """A finite number (``positive``: > 0; ``lo``/``hi``: inclusive bounds)."""
        present, v = self._take(key, default, required)
        if not present:
            return v
        if not _is_number(v) or not math.isfinite(float(v)):
            raise self.fail(key, f"must be a finite number, got {v!r}")
        return float(self._range(key, v, lo, hi, positive))

    def integer(self, key: str, *, lo: int | None = None, hi: int | None = None, default: Any = MISSING,
                required: bool | str = False) -> Any:
        """A whole number (an integer in the file) within ``lo..hi``."""
        present, v = self._take(key, default, required)
        if not present:
            return v
        if not isinstance(v, int) or isinstance(v, bool):
            raise self.fail(key, f"must be an integer, got {v!r}")
        return int(self._range(key, v, lo, hi, False))

    def _range(self, key: str, v: Any, lo: Any, hi: Any, positive: bool) -> Any:
        if (positive and not v > 0) or (lo is not None and v < lo) or (hi is not None and v > hi):
            raise self.fail(key, f"must be {_span(lo, hi, positive)}, got {v!r}")
        return v

    def boolean(self, key: str, *, default: Any = MISSING, required: bool | str = False) -> Any:
        return self._checked(key, default, required, lambda v: isinstance(v, bool),
                             lambda v: f"must be true or false, got {v!r}")

    def choice(self, key: str, valid: Iterable[str], *, default: Any = MISSING, required: bool | str = False) -> Any:
        """One of the strings ``valid``."""
        valid = list(valid)
        return self._checked(key, default, required, lambda v: isinstance(v, str) and v in valid,
                             lambda v: f"must be one of {valid}, got {v!r}{did_you_mean(v, valid)}")

    def string(self, key: str, *, default: Any = MISSING, required: bool | str = False, what: str = "a name") -> Any:
        return self._checked(key, default, required, lambda v: isinstance(v, str),
                             lambda v: f"must be {what} (a string), got {v!r}")

    def value(self, key: str, convert: Callable[[Any], Any], *, default: Any = MISSING,
              required: bool | str = False) -> Any:
        """``convert(value)`` (a library parser: a signal spec, a frequency grid, a method
        list, ...); a ``ValueError``/``TypeError`` it raises becomes this key's error."""
        present, v = self._take(key, default, required)
        if not present:
            return v
        try:
            return convert(v)
        except ConfigError:
            raise  # already names its file and table
        except (ValueError, TypeError) as exc:
            raise self.fail(key, str(exc)) from None

    def sub(self, key: str, *, required: bool | str = False) -> TableReader | None:
        """The reader of the sub-table ``key`` (``[name.key]``), or None when it is absent."""
        present, v = self._take(key, None, required)
        return TableReader(v, self.where(key), self.error) if present else None

    def subs(self, key: str, *, most: int = 1000, required: bool | str = False) -> list[TableReader] | None:
        """The readers of an array of tables ``[[name.key]]`` (``name.key[i]`` in errors)."""
        present, v = self._take(key, None, required)
        if not present:
            return None
        if not isinstance(v, list) or not v:
            raise self.fail(key, f"must be a non-empty array of tables ([[{self.where(key)}]]), got {v!r}")
        if len(v) > most:
            raise self.fail(key, f"has {len(v)} entries; at most {most} are supported")
        return [TableReader(t, f"{self.where(key)}[{i}]", self.error) for i, t in enumerate(v)]

    def _list(self, key: str, default: Any, required: bool | str, most: int, what: str) -> tuple[bool, Any]:
        present, v = self._take(key, default, required)
        if not present:
            return False, v
        if not isinstance(v, list) or not v:
            raise self.fail(key, f"must be a non-empty list of {what}, got {v!r}")
        if len(v) > most:
            raise self.fail(key, f"has {len(v)} entries; at most {most} are supported")
        return True, v

    def strings(self, key: str, *, default: Any = MISSING, required: bool | str = False, most: int = 1000,
                what: str = "names", single: bool = False) -> Any:
        """A non-empty list of strings (``single``: one string is read as a list of one)."""
        if single and isinstance(self.table.get(key), str):
            return [self.table[key]]
        present, v = self._list(key, default, required, most, what)
        if not present:
            return v
        if not all(isinstance(x, str) for x in v):
            raise self.fail(key, f"must be a non-empty list of {what}, got {v!r}")
        return [str(x) for x in v]

    def numbers(self, key: str, *, positive: bool = False, integer: bool = False, lo: float | None = None,
                hi: float | None = None, default: Any = MISSING, required: bool | str = False, most: int = 100_000,
                what: str = "numbers") -> Any:
        """A non-empty list of finite numbers (``integer``: whole numbers) within the bounds."""
        present, v = self._list(key, default, required, most, what)
        if not present:
            return v
        for x in v:
            ok = (isinstance(x, int) and not isinstance(x, bool)) if integer else (_is_number(x) and math.isfinite(x))
            if not ok or (positive and not x > 0) or (lo is not None and x < lo) or (hi is not None and x > hi):
                bound = (" > 0" if positive else "") + (f" >= {lo}" if lo is not None else "") + \
                        (f" <= {hi}" if hi is not None else "")
                raise self.fail(key, f"must be a non-empty list of {what}{bound}, got {v!r}")
        return [int(x) for x in v] if integer else [float(x) for x in v]
