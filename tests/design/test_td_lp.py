"""The min-max LP where the horizon matters (issue #17): 20,000 samples of a smooth input,
5 and 10 free coefficients. Checked against SLSQP on the same epigraph problem and by an
independent optimality certificate (the Chebyshev / KKT condition: zero lies in the convex
hull of the signed active rows, projected on the gain rule's null space, by NNLS)."""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla
from scipy.optimize import nnls

import sdpkit as sd
from sdpkit.design._td_solve import _full_lp, epigraph_nlp, solve_linear
from sdpkit.design.td import linear_problem


def _problem(free: int, N: int = 20_000, seed: int = 7):
    rng = np.random.default_rng(seed)
    n = max(2, (free + 1) // 2)
    poles: list[complex] = []
    while len(poles) < n:
        if n - len(poles) >= 2:
            w, z = rng.uniform(0.5, 3), rng.uniform(0.2, 0.8)
            poles += [complex(-z * w, w * np.sqrt(1 - z * z)), complex(-z * w, -w * np.sqrt(1 - z * z))]
        else:
            poles.append(complex(-rng.uniform(0.5, 3)))
    G = sd.zpk(list(-rng.uniform(0.5, 4, max(n - 2, 0))), poles, 1.0)
    G = sd.zpk(G.zeros, poles, 1.0 / G.dc_gain())
    T = 100.0 / N
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return linear_problem(G, T, zeros=free - 1, inputs=[sd.sine(1.0, 1.0)], t_final=(N - 1) * T)


def _certificate(P, r, eq, theta) -> float:
    """Relative residual of 0 = sum l_k s_k Z^T P_k, l >= 0, sum l = 1, over the active
    samples (|e_k| within 1e-7 of the maximum): 0 for an exact min-max optimum."""
    e = P @ theta - r
    eta = np.max(np.abs(e))
    act = np.nonzero(np.abs(e) >= eta * (1 - 1e-7))[0]
    Z = sla.null_space(np.asarray(eq[0], float).reshape(1, -1)) if eq is not None else np.eye(P.shape[1])
    V = (np.sign(e[act])[:, None] * (P[act] @ Z)).T
    V = V / np.linalg.norm(V, axis=0, keepdims=True).max()
    rho = 10.0
    A = np.vstack([V, rho * np.ones((1, len(act)))])
    b = np.concatenate([np.zeros(V.shape[0]), [rho]])
    lam, res = nnls(A, b)
    return float(res / rho)


def test_lp_matches_slsqp_and_is_certified_at_20000_samples():
    prob = _problem(5)
    lp = solve_linear(prob.P, prob.r, "minmax", prob.eq)
    nl = epigraph_nlp(prob.P, prob.r, prob.eq, maxiter=3000)
    assert lp.value <= nl.value * (1 + 1e-9)
    assert _certificate(prob.P, prob.r, prob.eq, lp.theta) < 1e-6
    assert abs(np.asarray(prob.eq[0]) @ lp.theta - prob.eq[1]) <= 1e-9 * abs(prob.eq[1])


def test_ten_coefficients_the_direct_lp_was_far_from_optimal():
    """The direct LP over every sample (the old solver) stops at max |e| = 6.0e-4 here (its
    certificate residual 0.1); the centred, generated LP reaches the certified optimum,
    3.6e-7."""
    prob = _problem(10)
    lp = solve_linear(prob.P, prob.r, "minmax", prob.eq)
    old = _full_lp(prob.P, prob.r, "minmax", prob.eq)
    assert _certificate(prob.P, prob.r, prob.eq, lp.theta) < 1e-6
    assert lp.value < 0.5 * old.value
    assert abs(np.asarray(prob.eq[0]) @ lp.theta - prob.eq[1]) <= 1e-9 * abs(prob.eq[1])
