"""The one strong-Wolfe line search (design/_plbfgs), run in Python by DFP/BFGS: the
conditions checked independently on seeded functions, and DFP/BFGS against closed forms."""

import math

import numpy as np
import pytest

from sdpkit.design.optimizers import minimize, wolfe_line_search


def _cases():
    rng = np.random.default_rng(20261224)
    for _ in range(40):
        # f(a) = sum_i w_i cos(k_i a + p_i) + q (a - c)^2: smooth, several local minima
        w, k, p = rng.uniform(0.1, 2.0, 3), rng.uniform(0.2, 6.0, 3), rng.uniform(0, 2 * math.pi, 3)
        q, c = rng.uniform(0.01, 3.0), rng.uniform(-1.0, 4.0)

        def phi(a, w=w, k=k, p=p, q=q, c=c):
            f = float(np.sum(w * np.cos(k * a + p)) + q * (a - c) ** 2)
            d = float(np.sum(-w * k * np.sin(k * a + p)) + 2 * q * (a - c))
            return f, d, ("at", a)

        f0, d0, _ = phi(0.0)
        if d0 < 0:
            yield phi, f0, d0


@pytest.mark.parametrize("c2", [0.1, 0.9])
def test_the_step_satisfies_the_strong_wolfe_conditions(c2):
    n = 0
    for phi, f0, d0 in _cases():
        a, f, ex, nev = wolfe_line_search(phi, f0, d0, alpha1=1.0, c1=1e-4, c2=c2)
        assert a is not None and a > 0
        fa, da, _ = phi(a)
        assert f == fa and ex == ("at", a)  # the value and the extra of the returned step
        assert fa <= f0 + 1e-4 * a * d0  # sufficient decrease
        assert abs(da) <= -c2 * d0 + 1e-12  # curvature (strong)
        assert 1 <= nev <= 61
        n += 1
    assert n >= 10


def test_non_finite_values_count_as_too_far():
    def phi(a):
        if a > 0.75:
            return math.inf, math.nan, None
        return (a - 0.5) ** 2, 2 * (a - 0.5), a

    a, f, ex, _ = wolfe_line_search(phi, 0.25, -1.0, alpha1=1.0)
    assert 0 < a <= 0.75 and abs(2 * (a - 0.5)) <= 0.9 and ex == a


def test_a_direction_without_descent_fails():
    a, f, ex, _ = wolfe_line_search(lambda a: (1.0 + a, 1.0, None), 1.0, -1.0)
    assert a is None and f == 1.0 and ex is None


@pytest.mark.parametrize("method", ["dfp", "bfgs"])
def test_dfp_and_bfgs_find_the_closed_form_minimum_of_a_quadratic(method):
    rng = np.random.default_rng(7)
    for n in (2, 5, 9):
        Q = rng.standard_normal((n, n))
        A = Q @ Q.T + 0.5 * np.eye(n)
        b = rng.standard_normal(n)
        x_star = np.linalg.solve(A, b)
        r = minimize(lambda x, A=A, b=b: (0.5 * x @ A @ x - b @ x, A @ x - b), np.zeros(n), None, method, gtol=1e-12)
        assert r.converged
        assert np.max(np.abs(r.x - x_star)) <= 1e-8 * (1 + np.max(np.abs(x_star)))
