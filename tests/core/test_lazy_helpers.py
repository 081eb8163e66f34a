"""Helpers that keep heavy imports off the common paths, checked against the library they replace."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from sdpkit.diagnostics import _assignment


def test_pole_pairing_matches_scipy_assignment():
    rng = np.random.default_rng(20261216)
    for _ in range(400):
        n = int(rng.integers(1, 7))
        m = int(rng.integers(n, 9))
        cost = rng.random((n, m)) * 10.0 ** rng.uniform(-6, 3)
        r1, c1 = _assignment(cost)
        r2, c2 = linear_sum_assignment(cost)
        assert np.array_equal(r1, r2)
        assert abs(cost[r1, c1].sum() - cost[r2, c2].sum()) <= 1e-12 * max(1.0, cost[r2, c2].sum())
        assert len(set(c1.tolist())) == n


def test_pole_pairing_shortcut_is_the_enumerations_answer():
    """Where each row's nearest column is distinct and nearer than its second by more than the
    sums' rounding, _assignment answers with those columns at once: the same pairing the full
    enumeration picks (its first minimum), on seeded costs with ties, repeated rows, zeros and
    the 1e300 stand-in for non-finite distances (the shortcut is then not taken)."""
    from sdpkit.diagnostics import _perms

    rng = np.random.default_rng(77)
    taken = 0
    for i in range(3000):
        n = int(rng.integers(1, 8))
        m = int(rng.integers(n, 9))
        if len(_perms(n, m)) > 5040:
            continue
        cost = rng.random((n, m)) * 10.0 ** rng.uniform(-8, 3)
        kind = i % 5
        if kind == 1:
            cost = np.round(cost / cost.max(), 1)  # ties
        elif kind == 2 and n > 1:
            cost[1] = cost[0]  # two plant poles at the same place
        elif kind == 3:
            cost[rng.random((n, m)) < 0.2] = 1e300
        elif kind == 4:
            cost[:, rng.integers(0, m)] = 0.0
        P = _perms(n, m)
        best = P[int(np.argmin(cost[np.arange(n), P].sum(axis=1)))]
        r1, c1 = _assignment(cost)
        assert np.array_equal(r1, np.arange(n)) and np.array_equal(c1, best), (i, cost)
        j = np.argmin(cost, axis=1)
        taken += len(np.unique(j)) == n and np.array_equal(j, best)
    assert taken > 500


def test_hungarian_assignment_matches_scipy_on_rectangular_and_tied_costs():
    """sdpkit._assignment (the pairing of a multistep method's extra poles) against scipy:
    the same pairing where it is unique, the same least cost where ties allow several;
    wide, tall, empty, scaled over 16 decades and with 1e300 for non-finite distances."""
    from sdpkit._assignment import min_cost_assignment

    rng = np.random.default_rng(20261224)
    for k in range(600):
        n, m = int(rng.integers(0, 16)), int(rng.integers(0, 30))
        kind = k % 4
        if kind == 0:
            cost = rng.random((n, m))
        elif kind == 1:  # ties
            cost = rng.integers(0, 4, (n, m)).astype(float)
        elif kind == 2:
            cost = np.abs(rng.standard_normal((n, m))) * 10.0 ** rng.uniform(-8, 8, (n, m))
        else:
            cost = np.where(rng.random((n, m)) < 0.2, 1e300, rng.random((n, m)))
        r1, c1 = min_cost_assignment(cost)
        r2, c2 = linear_sum_assignment(cost)
        assert len(r1) == len(c1) == min(n, m)
        assert len(set(r1.tolist())) == len(set(c1.tolist())) == len(r1) and np.all(np.diff(r1) > 0)
        if kind != 1:
            assert np.array_equal(r1, r2) and np.array_equal(c1, c2), (k, n, m)
        best = cost[r2, c2].sum()
        assert abs(cost[r1, c1].sum() - best) <= 1e-12 * max(1.0, best)
    assert _assignment(rng.random((7, 14)))[0].tolist() == list(range(7))  # through diagnostics
