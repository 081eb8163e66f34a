"""A least-squares reading of Sage's optimum discrete approximation (``sage-ls``) and the
time-domain optimal design ``td`` (report §1.1.2) as registry methods.

They live in :mod:`sdpkit.design` because they run the designer; :mod:`sdpkit.methods`
loads this module by name the first time one of them is asked for (it never imports
design). The report's "1-SAGE" (``sage``) is a plain substitution: :mod:`sdpkit.methods.sage`.

``sage-ls`` is our interpretation of Sage and Burt's "optimum discrete approximation"
(not what the report ran): the special case "poles mapped, L2 over step and ramp" of the
time-domain designer, and runs literally through it
(:func:`sdpkit.design.td.td_model`): the poles are mapped exactly, ``z = exp(s T)``;
the numerator (degree n, NZ = NP = n in eq. 1-2) minimizes the squared error of the
step and ramp responses at the sampling instants against the exact continuous responses;
the response is linear in the numerator, so this is a (weighted, gain-constrained)
linear least-squares problem.

Options of ``sage-ls``: ``t_final`` (the horizon; default 10 slowest time constants, at
least 20 samples), ``weights`` (step and ramp weights, default 1 and 1; each response is
normalized by its RMS so the weights are comparable), ``match_dc`` (the steady-state
gain rule: keep the DC gain exactly, or with integrators the velocity constant; default
true).

``td`` is the min-max (or L1 / L2) design for one input class, with the poles mapped by
default so that it is an exact linear program and cheap enough for sweeps; its options
mirror :func:`sdpkit.design.td` (``criterion``, ``input``, ``zeros``, ``poles``,
``exact_poles``, ``pole_radius``, ``t_final``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..methods import Method, Option, register
from ..model import DiscreteModel
from ..systems import LTISystem

__all__ = ["default_horizon", "sage_ls_model", "td_method_model"]


def default_horizon(sys: LTISystem, T: float) -> float:
    """10 slowest time constants (at least 20 samples, at most 5000)."""
    ev = sys.eigenvalues
    re = np.abs(ev.real[np.abs(ev.real) > 1e-12]) if ev.size else np.array([])
    tau = 1.0 / float(np.min(re)) if re.size else 10.0 * T
    tf = 10.0 * tau
    return float(min(max(tf, 20 * T), 5000 * T))


def sage_ls_model(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
    """Sage's approximation, least-squares reading: :func:`sdpkit.design.td.td_model` with the poles mapped,
    NZ = NP = n, L2 over a unit step and a unit ramp (RMS-normalized, weighted)."""
    from ..signals import Ramp, Step
    from .td import td_model

    tf = o["t_final"] if o["t_final"] is not None else default_horizon(sys, T)
    n = sys.order
    d = td_model(sys, T, n, n, inputs=(Step(1.0), Ramp(1.0)), weights=o["weights"], criterion="l2",
                 exact_poles=True, t_final=tf, gain_rule=bool(o["match_dc"]), normalize=True,
                 method="sage-ls", options=o, label="sage-ls")
    m = d.model
    info = dict(m.info)
    samples = 2 * (math.floor(tf / T + 1e-9) + 1)
    info.update({"horizon": tf, "residual": float(math.sqrt(d.objective / samples)),
                 "dc_matched": bool(o["match_dc"]), "errors": d.errors})
    return DiscreteModel(m.A, m.B, m.C, m.D, T, "sage-ls", o, zeros=m.zeros, poles=m.poles, gain=m.gain, system=sys,
                         info=info)


def _weights(v: Any) -> tuple[float, float]:
    a = np.atleast_1d(np.asarray(v, dtype=float))
    if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a < 0) or not np.any(a > 0):
        raise ValueError("weights must be two non-negative numbers (step, ramp), not both zero")
    return float(a[0]), float(a[1])


def _positive(v: float, T: float) -> str | None:
    if not math.isfinite(v) or v <= T:
        return f"must be a horizon in seconds longer than T = {T}, got {v}"
    return None


register(Method("sage-ls", "optimal",
                "optimum discrete approximation, least-squares reading (ours): poles mapped, numerator by "
                "least squares on step and ramp",
                sage_ls_model,
                options=(Option("t_final", float, None, "least-squares horizon in seconds", _positive),
                         Option("weights", _weights, (1.0, 1.0), "weights of the step and ramp errors"),
                         Option("match_dc", bool, True, "keep the DC gain exactly")),
                aliases=("sage-least-squares", "oda-ls"), order=None, siso_only=True, preserves=("pole-mapping", "dc-gain"),
                reference="our interpretation of A. P. Sage and R. W. Burt, Optimum design and error analysis of "
                          "digital integrators, 1965 (not what the report ran)"))


# ---- td: the time-domain optimal design as a registry method -------------------------------------
def td_method_model(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
    """The registry's ``td``: :func:`sdpkit.design.td.td_model` for one input class."""
    from .td import td_model

    d = td_model(sys, T, o["zeros"], o["poles"], inputs=(o["input"],), criterion=o["criterion"],
                 exact_poles=bool(o["exact_poles"]), pole_radius=o["pole_radius"], t_final=o["t_final"],
                 method="td", options=o)
    info = dict(d.model.info)
    info["errors"] = d.errors
    m = d.model
    return DiscreteModel(m.A, m.B, m.C, m.D, T, "td", o, zeros=m.zeros, poles=m.poles, gain=m.gain, system=sys,
                         info=info)


def _criterion(v: Any) -> str:
    key = str(v).strip().lower().replace("-", "").replace("_", "")
    if key not in ("minmax", "l1", "l2"):
        raise ValueError(f"criterion must be minmax, l1 or l2, got {v!r}")
    return key


def _input(v: Any):
    from ._td_inputs import input_class  # the TD designer's input classes: one parser

    return input_class(v)


def _count(v: Any) -> int:
    if isinstance(v, bool) or float(v) != int(float(v)) or float(v) < 0:
        raise ValueError(f"must be a whole number >= 0, got {v!r}")
    return int(float(v))


def _radius(v: float, T: float) -> str | None:
    if not (math.isfinite(v) and 0 < v <= 1):
        return f"must lie in (0, 1], got {v}"
    return None


register(Method("td", "optimal", "time-domain optimal model (report 1.1.2): min-max (or L1, L2) error on one input class",
                td_method_model,
                options=(Option("criterion", _criterion, "minmax", "minmax, l1 or l2"),
                         Option("input", _input, "step", "design input: step, ramp, sine or a signal spec"),
                         Option("zeros", _count, None, "NZ of the eq. 1-2 cascade (default NP)"),
                         Option("poles", _count, None, "NP of the eq. 1-2 cascade (default the system's order)"),
                         Option("exact_poles", bool, True, "map the poles exactly (an exact LP); false: free in the circle"),
                         Option("pole_radius", float, None, "radius of the circle holding free poles", _radius),
                         Option("t_final", float, None, "design horizon in seconds", _positive)),
                aliases=("time-domain", "minmax"), order=None, siso_only=True, preserves=("dc-gain",),
                reference="report Part I 1.1.2; J. A. Athanassopoulos and A. D. Warren (min-max design)"))
