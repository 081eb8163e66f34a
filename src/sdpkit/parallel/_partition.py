"""Partitions of a system's states into P blocks, given or found from the Jacobian.

The automatic partition (:func:`auto_partition`, our design — the 1977 report gives
none) groups strongly coupled states and balances the blocks' compute cost:

- coupling strength of states i and j: ``w_ij = sqrt(|J_ij J_ji|)`` (the geometric mean of
  the two-way coupling, in 1/s and independent of the states' units; a two-way loop split
  between blocks is what a stale exchange delays), plus ``1e-9`` per one-way dependency so
  that, other things equal, dependent states stay together;
- cost of a block: the weighted operation count of its right-hand side (shared
  subexpressions counted once), weights :data:`COST_WEIGHTS`;
- agglomerative merging: start from one block per state and repeatedly merge the pair of
  blocks with the strongest total coupling whose merged cost stays within 1.5 times the
  ideal share (total / P, or the largest single state when that is larger); when no pair
  fits, merge the two cheapest. Stop at P blocks. Deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import notebook_repr

__all__ = ["COST_WEIGHTS", "Partition", "as_partition", "auto_partition", "block_cost"]

#: relative cost of each operation kind for balancing (an add = 1)
COST_WEIGHTS = {"add": 1.0, "mul": 1.0, "div": 4.0, "sqrt": 4.0, "fn": 20.0}


@notebook_repr
@dataclass(frozen=True)
class Partition:
    """Blocks of state indices (each state in exactly one block), blocks ordered by their
    first state. ``owner[i]`` is the block of state i."""

    blocks: tuple[tuple[int, ...], ...]
    n: int

    def __post_init__(self):
        seen = sorted(i for b in self.blocks for i in b)
        if seen != list(range(self.n)):
            raise ValueError(f"a partition must put each of the {self.n} states in exactly one block, got {self.blocks}")
        if any(len(b) == 0 for b in self.blocks):
            raise ValueError("a partition's blocks must not be empty")

    @property
    def P(self) -> int:
        return len(self.blocks)

    @property
    def owner(self) -> tuple[int, ...]:
        o = [0] * self.n
        for b, blk in enumerate(self.blocks):
            for i in blk:
                o[i] = b
        return tuple(o)

    def named(self, states: Sequence[str]) -> list[list[str]]:
        return [[states[i] for i in b] for b in self.blocks]


def _norm(blocks) -> tuple[tuple[int, ...], ...]:
    bl = [tuple(sorted(b)) for b in blocks]
    return tuple(sorted(bl, key=lambda b: b[0]))


def block_cost(system, block: Sequence[int]) -> float:
    ops = system.block_ops(block)
    return float(sum(COST_WEIGHTS[k] * v for k, v in ops.items()))


def auto_partition(system, P: int) -> Partition:
    """P blocks of strongly coupled states with balanced cost (see the module docs)."""
    n = system.n
    if isinstance(P, bool) or not isinstance(P, (int, np.integer)) or not 1 <= int(P) <= n:
        raise ValueError(f"P must be an integer from 1 to the number of states ({n}), got {P!r}")
    P = int(P)
    J = np.asarray(system.jacobian, dtype=float)
    W = np.sqrt(np.abs(J * J.T))
    W = W + 1e-9 * ((J != 0) | (J.T != 0))
    np.fill_diagonal(W, 0.0)
    blocks: list[frozenset] = [frozenset([i]) for i in range(n)]
    costs = [block_cost(system, [i]) for i in range(n)]
    total = block_cost(system, range(n))
    cap = 1.5 * max(total / P, max(costs))
    while len(blocks) > P:
        best = None
        for a in range(len(blocks)):
            for b in range(a + 1, len(blocks)):
                merged = blocks[a] | blocks[b]
                c = block_cost(system, sorted(merged))
                if c > cap:
                    continue
                w = float(W[np.ix_(sorted(blocks[a]), sorted(blocks[b]))].sum())
                key = (w, -c, -min(merged))
                if best is None or key > best[0]:
                    best = (key, a, b, c)
        if best is None:  # nothing fits the cap: merge the two cheapest
            order = sorted(range(len(blocks)), key=lambda i: (costs[i], min(blocks[i])))
            a, b = sorted(order[:2])
            c = block_cost(system, sorted(blocks[a] | blocks[b]))
        else:
            _, a, b, c = best
        blocks[a] = blocks[a] | blocks[b]
        costs[a] = c
        del blocks[b], costs[b]
    return Partition(_norm(blocks), n)


def as_partition(system, spec: Any) -> Partition:
    """A :class:`Partition` from None (one block), an integer P (automatic), a
    Partition, or a list of blocks (state indices or names)."""
    n = system.n
    if spec is None:
        return Partition((tuple(range(n)),), n)
    if isinstance(spec, Partition):
        if spec.n != n:
            raise ValueError(f"the partition is for {spec.n} states, the system has {n}")
        return spec
    if isinstance(spec, (int, np.integer)) and not isinstance(spec, bool):
        return auto_partition(system, int(spec))
    if isinstance(spec, str) or not hasattr(spec, "__iter__"):
        raise ValueError(f"a partition is an integer P, or a list of blocks of state indices or names; got {spec!r}")
    blocks = []
    for blk in spec:
        if isinstance(blk, (str, int, np.integer)):
            raise ValueError(f"each block must be a list of states, got {blk!r}")
        idx = []
        for s in blk:
            if isinstance(s, str):
                if s not in system.states:
                    raise ValueError(f"unknown state {s!r}; states: {list(system.states)}")
                idx.append(system.states.index(s))
            elif isinstance(s, (int, np.integer)) and not isinstance(s, bool) and 0 <= int(s) < n:
                idx.append(int(s))
            else:
                raise ValueError(f"state index {s!r} is not in 0..{n - 1}")
        blocks.append(idx)
    if len(blocks) > n or not blocks:
        raise ValueError(f"a partition has 1 to {n} blocks, got {len(blocks)}")
    return Partition(_norm(blocks), n)
