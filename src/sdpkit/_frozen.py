"""Helpers of the frozen result and model dataclasses (one home for three small patterns).

- :func:`freeze`: store array fields as read-only copies (in ``__post_init__``);
- :class:`StateSpaceShape`: ``order``, ``n_inputs``, ``n_outputs``, ``is_siso`` of anything
  with ``A``, ``B``, ``C`` matrices (continuous systems and discrete models);
- :func:`delegate`: a read-only property that forwards to an attribute of a field (a
  result's ``num``/``den``/``poles`` are its model's).
"""

from __future__ import annotations

from operator import attrgetter
from typing import Any

import numpy as np

__all__ = ["freeze", "StateSpaceShape", "delegate"]


def freeze(obj: Any, names: tuple[str, ...], dtype: Any = None) -> None:
    """Replace each field of ``obj`` named in ``names`` (None left alone) by a read-only array
    copy of it, with ``dtype`` if given (``obj`` is a frozen dataclass)."""
    for name in names:
        v = getattr(obj, name)
        if v is not None:
            a = np.array(v, dtype=dtype)
            a.setflags(write=False)
            object.__setattr__(obj, name, a)


class StateSpaceShape:
    """Shape queries of a state-space object with matrices ``A``, ``B``, ``C``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def order(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def is_siso(self) -> bool:
        return self.n_inputs == 1 and self.n_outputs == 1


def delegate(path: str, doc: str | None = None) -> property:
    """A read-only property returning ``self.<path>`` (a dotted path, e.g. ``"model.num"``)."""
    return property(attrgetter(path), doc=doc or f"The same as ``{path}``.")
