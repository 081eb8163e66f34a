"""sdpkit._linalg (numpy-only balancing and LU of the discretize path) against scipy.linalg."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from sdpkit._linalg import balance_scaling, lu_factor, lu_solve


def _matrix(rng: np.random.Generator, case: int) -> np.ndarray:
    n = int(rng.integers(1, 13))
    A = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-8, 8, (n, n))
    if case % 3 == 0:
        A[rng.random((n, n)) < 0.4] = 0.0  # sparse: zero rows and columns
    if case % 5 == 0:
        A = np.round(A)  # integers: exact norms, ties in the thresholds
    if case % 7 == 0:
        A = A * 10.0 ** rng.uniform(-150, 150)  # near the under/overflow guards
    if case % 11 == 0:
        A = np.triu(A)  # companion-like, one-sided coupling
    return A


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast")  # scipy casts its unused permutation
def test_balance_scaling_equals_scipy_bit_for_bit():
    rng = np.random.default_rng(20261223)
    for case in range(600):
        A = _matrix(rng, case)
        _, (ref, _) = sla.matrix_balance(A, permute=False, separate=True)
        got = balance_scaling(A)
        assert np.array_equal(got, ref), (case, A, got, ref)
        assert np.all(np.log2(got) == np.round(np.log2(got)))  # powers of two: an exact similarity


def test_balance_scaling_edge_cases():
    assert balance_scaling(np.zeros((0, 0))).shape == (0,)
    assert np.array_equal(balance_scaling(np.zeros((3, 3))), np.ones(3))
    A = np.array([[1.0, 1e12], [1e-12, 1.0]])
    d = balance_scaling(A)
    B = A * d[None, :] / d[:, None]
    assert abs(np.log10(abs(B[0, 1]) / abs(B[1, 0]))) < 1.0  # the two couplings now comparable
    for bad in (np.array([[np.nan]]), np.array([[1.0, np.inf], [0.0, 1.0]])):
        with pytest.raises(ValueError, match="infs or NaNs"):
            balance_scaling(bad)
    with pytest.raises(ValueError, match="square"):
        balance_scaling(np.ones((2, 3)))


@pytest.mark.parametrize("trans", [0, 1])
def test_lu_solve_matches_scipy(trans):
    rng = np.random.default_rng(17 + trans)
    for case in range(120):
        n = int(rng.integers(1, 13))
        A = rng.standard_normal((n, n))
        if case % 4 == 0:
            A = A @ np.diag(10.0 ** rng.uniform(-6, 6, n))  # badly scaled columns
        b = rng.standard_normal((n, 3))
        lu, piv = lu_factor(A)
        lus, pivs = sla.lu_factor(A)
        assert np.array_equal(piv, pivs)  # the same pivoting rule (first largest magnitude)
        x = lu_solve((lu, piv), b, trans=trans)
        ref = sla.lu_solve((lus, pivs), b, trans=trans)
        cond = np.linalg.cond(A)
        assert np.max(np.abs(x - ref)) <= 1e-13 * cond * np.max(np.abs(ref)), case
        # the residual of the system actually solved is at rounding level
        M = A.T if trans else A
        assert np.max(np.abs(M @ x - b)) <= 1e-13 * np.abs(M).max() * np.abs(x).max() * n


def test_lu_singular_and_bad_input():
    lu, _ = lu_factor(np.array([[1.0, 2.0], [2.0, 4.0]]))
    assert lu[1, 1] == 0.0  # a zero pivot is left for the caller to report
    with pytest.raises(ValueError, match="infs or NaNs"):
        lu_factor(np.array([[np.nan, 1.0], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="rows"):
        lu_solve(lu_factor(np.eye(2)), np.ones(3))
