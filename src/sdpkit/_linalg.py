"""Dense linear algebra of the discretization path, in numpy alone.

``import scipy.linalg`` costs about 0.4 s of CPU (scipy's array-API layer imports parts of
numpy.testing and numpy.f2py); a command such as ``sdp discretize --method tustin`` needs
only a diagonal balancing and one LU factorization of a small matrix, so they are here:

- :func:`balance_scaling`: LAPACK's ``dgebal`` with ``JOB = 'S'`` (scaling only, no
  permutation), the scaling vector of ``scipy.linalg.matrix_balance(A, permute=False,
  separate=True)``. The algorithm is LAPACK's line for line; every scale factor is a power
  of two, so the only arithmetic that could differ is the row and column 2-norms, which
  enter threshold tests only (``math.hypot`` here, extended precision in OpenBLAS's
  ``dnrm2``); a seeded survey in tests/core/test_linalg.py checks equality with scipy.
- :func:`lu_factor` / :func:`lu_solve`: Gaussian elimination with partial pivoting (LAPACK's
  ``getrf`` pivoting rule: the first entry of largest magnitude), the pivots in LAPACK's
  convention, and the solve of ``A x = b`` or ``A^T x = b`` from one factorization.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["balance_scaling", "lu_factor", "lu_solve"]

_SCLFAC = 2.0
_FACTOR = 0.95
_SFMIN1 = float(np.finfo(float).tiny) / float(np.finfo(float).eps)  # dlamch('S') / dlamch('P')
_SFMAX1 = 1.0 / _SFMIN1
_SFMIN2 = _SFMIN1 * _SCLFAC
_SFMAX2 = 1.0 / _SFMIN2


def _square(A: np.ndarray, what: str) -> np.ndarray:
    """A float copy of ``A``, checked square and finite."""
    a = np.array(A, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"{what} needs a square matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("array must not contain infs or NaNs")
    return a


def balance_scaling(A: np.ndarray) -> np.ndarray:
    """The diagonal scaling ``d`` (powers of two) of LAPACK ``dgebal(JOB='S')``:
    ``A * d[None, :] / d[:, None]`` has rows and columns of nearly equal 2-norm."""
    a = _square(A, "balancing")
    n = a.shape[0]
    scale = np.ones(n)
    noconv = n > 0
    while noconv:
        noconv = False
        for i in range(n):
            col = a[:, i]
            row = a[i, :]
            c = math.hypot(*col.tolist())
            r = math.hypot(*row.tolist())
            ca = float(np.max(np.abs(col)))
            ra = float(np.max(np.abs(row)))
            if c == 0.0 or r == 0.0:
                continue
            g = r / _SCLFAC
            f = 1.0
            s = c + r
            while c < g and max(f, c, ca) < _SFMAX2 and min(r, g, ra) > _SFMIN2:
                f *= _SCLFAC
                c *= _SCLFAC
                ca *= _SCLFAC
                r /= _SCLFAC
                g /= _SCLFAC
                ra /= _SCLFAC
            g = c / _SCLFAC
            while g >= r and max(r, ra) < _SFMAX2 and min(f, c, g, ca) > _SFMIN2:
                f /= _SCLFAC
                c /= _SCLFAC
                g /= _SCLFAC
                ca /= _SCLFAC
                r *= _SCLFAC
                ra *= _SCLFAC
            if c + r >= _FACTOR * s:
                continue
            if f < 1.0 and scale[i] < 1.0 and f * scale[i] <= _SFMIN1:
                continue
            if f > 1.0 and scale[i] > 1.0 and scale[i] >= _SFMAX1 / f:
                continue
            scale[i] *= f
            noconv = True
            a[i, :] *= 1.0 / f
            a[:, i] *= f
    return scale


def lu_factor(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lu, piv)``: ``P A = L U`` with unit lower ``L`` and upper ``U`` packed in ``lu``;
    row ``k`` was swapped with row ``piv[k]`` at step ``k`` (LAPACK's ``ipiv``, from 0).
    A zero pivot is left in place (``U`` singular): the caller checks ``diag(lu)``."""
    lu = _square(A, "LU")
    n = lu.shape[0]
    piv = np.arange(n)
    for k in range(n):
        p = k + int(np.argmax(np.abs(lu[k:, k])))
        piv[k] = p
        if p != k:
            lu[[k, p], :] = lu[[p, k], :]
        pivot = lu[k, k]
        if pivot != 0.0 and k + 1 < n:
            lu[k + 1:, k] /= pivot
            lu[k + 1:, k + 1:] -= np.outer(lu[k + 1:, k], lu[k, k + 1:])
    return lu, piv


def lu_solve(factors: tuple[np.ndarray, np.ndarray], b: np.ndarray, trans: int = 0) -> np.ndarray:
    """Solve ``A x = b`` (``trans=0``) or ``A^T x = b`` (``trans=1``) from
    :func:`lu_factor`'s ``(lu, piv)``; ``b`` a vector or a matrix of right-hand sides."""
    lu, piv = factors
    n = lu.shape[0]
    x = np.array(b, dtype=float)
    if x.shape[:1] != (n,):
        raise ValueError(f"right-hand side has {x.shape[0] if x.ndim else 0} rows, the matrix {n}")
    if trans == 0:
        for k in range(n):  # x <- P b
            if piv[k] != k:
                x[[k, piv[k]]] = x[[piv[k], k]]
        for i in range(1, n):  # L y = P b (unit diagonal)
            x[i] -= lu[i, :i] @ x[:i]
        for i in range(n - 1, -1, -1):  # U x = y
            x[i] = (x[i] - lu[i, i + 1:] @ x[i + 1:]) / lu[i, i]
        return x
    for i in range(n):  # U^T z = b
        x[i] = (x[i] - lu[:i, i] @ x[:i]) / lu[i, i]
    for i in range(n - 2, -1, -1):  # L^T w = z (unit diagonal)
        x[i] -= lu[i + 1:, i] @ x[i + 1:]
    for k in range(n - 1, -1, -1):  # x <- P^T w
        if piv[k] != k:
            x[[k, piv[k]]] = x[[piv[k], k]]
    return x
