"""One spelling for randomness: ``rng`` (an integer seed, a ``SeedSequence`` or a
``numpy.random.Generator``), with ``seed=`` accepted as its deprecated former name."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

__all__ = ["UNSET", "take_rng", "generator"]


class _Unset:
    def __repr__(self) -> str:
        return "UNSET"


#: the default of a deprecated ``seed=`` keyword (None is a valid seed value)
UNSET: Any = _Unset()


def take_rng(rng: Any, seed: Any, where: str) -> Any:
    """``rng``, or the deprecated ``seed=`` of ``where`` with a ``DeprecationWarning``.

    Giving both is a ``TypeError`` (the call is malformed, whatever the values).
    """
    if seed is UNSET:
        return rng
    if rng is not None:
        raise TypeError(f"{where}: give the randomness once, as rng= (seed= is its former name)")
    warnings.warn(f"{where}: seed= is deprecated, use rng= (a seed or a numpy Generator)", DeprecationWarning,
                  stacklevel=3)
    return seed


def generator(rng: Any, what: str = "rng") -> np.random.Generator:
    """A ``numpy.random.Generator`` from a Generator, a SeedSequence, a seed >= 0 or None."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, np.random.SeedSequence):
        return np.random.default_rng(rng)
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0:
        return np.random.default_rng(int(rng))
    raise ValueError(f"{what} must be a numpy Generator, a SeedSequence, a whole number >= 0 or None, got {rng!r}")
