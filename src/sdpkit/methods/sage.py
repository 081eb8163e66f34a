"""Sage's optimum discrete approximation (Sage and Burt, 1965), as read in the spec.

The poles are mapped exactly, ``z = exp(s T)``, and the numerator is chosen to
minimize the squared error of the step and ramp responses at the sampling instants
against the exact continuous responses.

It is computed without polynomials: with ``Ad = expm(A T)`` and the zero-order-hold
``Bd`` fixed, every numerator of degree <= n is reached by choosing the output row
``Cd`` and feedthrough ``Dd`` freely, and the simulated output ``y_k = Cd x_k + Dd u_k``
is linear in them. So the design is a (weighted, optionally DC-constrained) linear
least-squares problem on the stacked step and ramp responses, solved by SVD.

Options: ``t_final`` (the horizon; default 10 slowest time constants, at least 20
samples), ``weights`` (step and ramp weights, default 1 and 1; each response is
normalized by its RMS so the weights are comparable), ``match_dc`` (keep the DC gain
exactly; default true, skipped for a system with a pole at s = 0).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
import scipy.linalg as sla

from .. import kernels
from ..model import DiscreteModel
from ..systems import LTISystem
from . import Method, Option, register

__all__ = ["sage_model", "default_horizon", "least_squares_output"]


def default_horizon(sys: LTISystem, T: float) -> float:
    """10 slowest time constants (at least 20 samples, at most 5000)."""
    ev = sys.eigenvalues
    re = np.abs(ev.real[np.abs(ev.real) > 1e-12]) if ev.size else np.array([])
    tau = 1.0 / float(np.min(re)) if re.size else 10.0 * T
    tf = 10.0 * tau
    return float(min(max(tf, 20 * T), 5000 * T))


def least_squares_output(Ad, Bd, responses, weights, dc: tuple | None = None):
    """Fit ``Cd, Dd`` so that ``Cd x_k + Dd u_k`` matches target outputs.

    ``responses`` is a list of ``(u, y_target)`` sample arrays; the state ``x_k`` of
    ``x(k+1) = Ad x + Bd u`` is simulated from rest. ``dc = (row, value)`` adds the
    linear equality ``row @ [Cd, Dd] = value``. Returns ``(Cd, Dd, residual_rms)``.
    """
    n = Ad.shape[0]
    rows, rhs = [], []
    for (u, y), w in zip(responses, weights):
        U = np.ascontiguousarray(np.asarray(u, float).reshape(-1, 1))
        _, X, _ = kernels.ss_filter(np.ascontiguousarray(Ad), np.ascontiguousarray(Bd), np.zeros((1, n)),
                                    np.zeros((1, 1)), U, np.zeros(n))
        Phi = np.column_stack([X, u])
        scale = max(float(np.sqrt(np.mean(y**2))), 1e-300)
        rows.append(w * Phi / scale)
        rhs.append(w * y / scale)
    P = np.vstack(rows)
    r = np.concatenate(rhs)
    if dc is None:
        theta, *_ = sla.lstsq(P, r)
    else:
        g, val = dc
        # null-space method for the equality g @ theta = val
        gn = g / np.linalg.norm(g)
        theta0 = gn * (val / np.linalg.norm(g))
        Q, _ = np.linalg.qr(np.column_stack([gn, np.eye(len(g))]))
        Z = Q[:, 1:len(g)]
        v, *_ = sla.lstsq(P @ Z, r - P @ theta0)
        theta = theta0 + Z @ v
    res = float(np.sqrt(np.mean((P @ theta - r) ** 2)))
    return theta[:n].reshape(1, n), theta[n:].reshape(1, 1), res


def sage_model(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
    from ..reference import reference
    from ..signals import Ramp, Step

    n = sys.order
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = sys.A
    M[:n, n:] = sys.B
    E = sla.expm(M * T)
    Ad, Bd = E[:n, :n], E[:n, n:]
    tf = o["t_final"] if o["t_final"] is not None else default_horizon(sys, T)
    w = o["weights"]
    resp = []
    for s in (Step(1.0), Ramp(1.0)):
        ref = reference(sys, s, T=T, t_final=tf)
        resp.append((np.asarray(ref.u, float), np.asarray(ref.y, float)))
    dc = None
    if o["match_dc"] and sys.integrators == 0:
        try:
            g = np.concatenate([np.linalg.solve(np.eye(n) - Ad, Bd)[:, 0], [1.0]])
            dc = (g, float(sys.dc_gain()))
        except np.linalg.LinAlgError:
            dc = None
    Cd, Dd, res = least_squares_output(Ad, Bd, resp, w, dc)
    return DiscreteModel(Ad, Bd, Cd, Dd, T, "sage", o, system=sys,
                         info={"horizon": tf, "residual": res, "dc_matched": dc is not None})


def _weights(v: Any) -> tuple[float, float]:
    a = np.atleast_1d(np.asarray(v, dtype=float))
    if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a < 0) or not np.any(a > 0):
        raise ValueError("weights must be two non-negative numbers (step, ramp), not both zero")
    return float(a[0]), float(a[1])


def _positive(v: float, T: float) -> str | None:
    if not math.isfinite(v) or v <= T:
        return f"must be a horizon in seconds longer than T = {T}, got {v}"
    return None


register(Method("sage", "optimal", "Sage's optimum discrete approximation: poles mapped, numerator by least squares on step and ramp",
                sage_model,
                options=(Option("t_final", float, None, "least-squares horizon in seconds", _positive),
                         Option("weights", _weights, (1.0, 1.0), "weights of the step and ramp errors"),
                         Option("match_dc", bool, True, "keep the DC gain exactly")),
                aliases=("sage-burt", "oda"), order=None, siso_only=True, preserves=("pole-mapping", "dc-gain"),
                reference="A. P. Sage and R. W. Burt, Optimum design and error analysis of digital integrators, 1965"))
