"""Closed loops: a continuous plant under unity feedback, with a reference and a disturbance input.

The loop (negative unity feedback, disturbance added at the plant input)::

    e = r - y,    u = K(e),    y = P(u + d)

with ``P`` the continuous plant and ``K`` the controller, given either

- as a **continuous** system (``Controller(system)``): a simulator discretizes it with the
  plant, by the same method at the same T, and connects the two discrete blocks at the frame
  rate (every block sees its inputs as frame samples, held over the frame; an algebraic loop
  through two feedthrough terms is solved exactly). The exact reference is the continuous
  closed loop;
- as a **discrete** controller running at T (``Controller(system, discrete="tustin")``, the
  continuous design turned into code at every T by the named method, or
  ``Controller(zd, T=...)`` for z-domain coefficients valid at one T): a sampled-data loop,
  the controller's output held (zero-order hold) between samples. The exact reference is the
  hybrid loop itself: the continuous plant propagated exactly over each frame (matrix
  exponential of the plant augmented with the hold and the disturbance's generator), the
  controller updated at the samples.

Each channel (``"r->y"``, ``"d->y"``) is a SISO discrete model (:func:`loop_model`) and a
reference (:func:`loop_reference`); the sweep studies them like an open-loop plant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)
from ._repr import notebook_repr
from .model import DiscreteModel
from .signals import Signal
from .systems import LTISystem, as_system, ss

__all__ = [
    "CHANNELS",
    "ClosedLoop",
    "Controller",
    "closed_loop_system",
    "hybrid_model",
    "loop_model",
    "loop_reference",
]

CHANNELS = {"reference": "r->y", "disturbance": "d->y"}


@notebook_repr
@dataclass(frozen=True, eq=False)
class Controller:
    """A controller: a continuous system (discretized with the plant, or by ``discrete`` as
    the digital controller), or z-domain coefficients ``(num, den)`` valid at period ``T``."""

    system: Any
    discrete: str | None = None
    T: float | None = None
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.T is not None:
            T = float(self.T)
            if not (math.isfinite(T) and T > 0):
                raise ValueError(f"a discrete controller's T must be > 0 s, got {self.T}")
            if self.discrete is not None:
                raise ValueError("give a discrete controller either as z-coefficients with T, or as a "
                                 "continuous design with discrete = method, not both")
            num, den = self.system
            num = np.atleast_1d(np.asarray(num, dtype=float))
            den = np.atleast_1d(np.asarray(den, dtype=float))
            if den.size == 0 or den[0] == 0 or num.size > den.size or not np.all(np.isfinite(np.r_[num, den])):
                raise ValueError("a discrete controller needs finite num/den in descending powers of z, "
                                 "den[0] != 0, and no more zeros than poles")
            object.__setattr__(self, "system", (num, den))
            object.__setattr__(self, "T", T)
        else:
            object.__setattr__(self, "system", as_system(self.system))
            if not self.system.is_siso:
                raise ValueError("the controller must be SISO")
        object.__setattr__(self, "options", dict(self.options))

    @property
    def sampled(self) -> bool:
        """True for a digital controller (a sampled-data loop)."""
        return self.T is not None or self.discrete is not None

    def model_at(self, T: float, method: str | None = None, options: Mapping[str, Any] | None = None) -> DiscreteModel:
        """The controller's discrete model at T (``method`` for a continuous controller)."""
        from .methods import discretize

        if self.T is not None:
            if not math.isclose(T, self.T, rel_tol=1e-9):
                raise ValueError(f"the discrete controller is given at T = {self.T:g} s; it cannot run at T = {T:g} s")
            num, den = self.system
            num = np.concatenate([np.zeros(len(den) - len(num)), num]) / den[0]
            den = den / den[0]
            n = len(den) - 1
            if n == 0:
                return DiscreteModel(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[num[0]]]), T, "controller")
            A = np.zeros((n, n))
            A[0, :] = -den[1:]
            A[1:, :-1] = np.eye(n - 1)
            B = np.zeros((n, 1))
            B[0, 0] = 1.0
            C = (num[1:] - num[0] * den[1:]).reshape(1, n)
            return DiscreteModel(A, B, C, np.array([[num[0]]]), T, "controller")
        if self.discrete is not None:
            return discretize(self.system, T, self.discrete, **self.options)
        return discretize(self.system, T, method or "zoh", **dict(options or {}))


@notebook_repr
@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """A plant under unity negative feedback through ``controller``; ``inputs`` are the
    loop inputs studied (``"reference"`` r, ``"disturbance"`` d at the plant input)."""

    plant: Any
    controller: Controller
    inputs: tuple[str, ...] = ("reference",)

    def __post_init__(self) -> None:
        p = as_system(self.plant)
        if not p.is_siso:
            raise ValueError("closed loops take a SISO plant")
        object.__setattr__(self, "plant", p)
        if not isinstance(self.controller, Controller):
            object.__setattr__(self, "controller", Controller(self.controller))
        ins = tuple(str(i).strip().lower() for i in ([self.inputs] if isinstance(self.inputs, str) else self.inputs))
        bad = [i for i in ins if i not in CHANNELS]
        if bad or not ins:
            raise ValueError(f"loop inputs must be among {sorted(CHANNELS)}, got {list(self.inputs)}")
        object.__setattr__(self, "inputs", tuple(dict.fromkeys(ins)))

    @property
    def channels(self) -> list[str]:
        return [CHANNELS[i] for i in self.inputs]

    @property
    def sampled(self) -> bool:
        return self.controller.sampled


def _connect(P, K):
    """State space [xp; xc] of the loop with inputs [r, d] and output y (matrices of any
    consistent shapes: works for continuous and discrete blocks alike)."""
    Ap, Bp, Cp, Dp = (np.asarray(x, float) for x in P)
    Ac, Bc, Cc, Dc = (np.asarray(x, float) for x in K)
    npl, nc = Ap.shape[0], Ac.shape[0]
    Sm = 1.0 + float(Dp[0, 0] * Dc[0, 0])
    if abs(Sm) < 1e-12:
        raise ValueError("the loop is ill-posed: 1 + D_plant D_controller = 0 (an algebraic loop with no solution)")
    # y = (Cp xp + Dp Cc xc + Dp Dc r + Dp d) / Sm
    Cy = np.hstack([Cp, Dp @ Cc]) / Sm
    Dy = np.hstack([Dp @ Dc, Dp]) / Sm
    # u = Cc xc + Dc (r - y)
    Cu = np.hstack([np.zeros((1, npl)), Cc]) - Dc @ Cy
    Du = np.hstack([Dc, np.zeros((1, 1))]) - Dc @ Dy
    A = np.zeros((npl + nc, npl + nc))
    B = np.zeros((npl + nc, 2))
    # xp+ = Ap xp + Bp (u + d)
    A[:npl] = np.hstack([Ap, np.zeros((npl, nc))]) + Bp @ Cu
    B[:npl] = Bp @ (Du + np.array([[0.0, 1.0]]))
    # xc+ = Ac xc + Bc (r - y)
    A[npl:] = np.hstack([np.zeros((nc, npl)), Ac]) - Bc @ Cy
    B[npl:] = Bc @ (np.array([[1.0, 0.0]]) - Dy)
    return A, B, Cy, Dy


def _blocks(s) -> tuple:
    return (s.A, s.B, s.C, s.D)


def closed_loop_system(loop: ClosedLoop, channel: str) -> LTISystem:
    """The continuous closed loop from the channel's input to y (continuous controller)."""
    if loop.sampled:
        raise ValueError("a sampled-data loop has no continuous closed loop; its reference is the hybrid loop")
    A, B, C, D = _connect(_blocks(loop.plant), _blocks(loop.controller.system))
    j = _col(channel)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return ss(A, B[:, j:j + 1], C, D[:, j:j + 1], name=f"closed loop {channel}")


def _col(channel: str) -> int:
    if channel not in CHANNELS.values():
        raise ValueError(f"unknown loop channel {channel!r}; valid: {', '.join(CHANNELS.values())}")
    return 0 if channel == "r->y" else 1


def loop_model(loop: ClosedLoop, plant_model: DiscreteModel, channel: str, controller_model: DiscreteModel | None = None,
               method: str = "", derive_zeros: bool = True) -> DiscreteModel:
    """The discrete loop of ``plant_model`` (the plant by the method under study) and the
    controller at the same T, as a SISO model of one channel (inputs held over the frame).
    ``derive_zeros=False`` skips the z-domain zeros (poles only: enough to simulate and judge)."""
    K = controller_model
    if K is None:
        K = loop.controller.model_at(plant_model.T, plant_model.method, plant_model.options)
    A, B, C, D = _connect(_blocks(plant_model), _blocks(K))
    j = _col(channel)
    poles = None if derive_zeros else np.linalg.eigvals(A)
    return DiscreteModel(A, B[:, j:j + 1], C, D[:, j:j + 1], plant_model.T, method or plant_model.method,
                         dict(plant_model.options), info={"loop": channel}, poles=poles)


def hybrid_model(loop: ClosedLoop, T: float, controller_model: DiscreteModel | None = None) -> DiscreteModel:
    """The exact sampled-data loop at the samples for the reference input: the plant under a
    zero-order hold (exact at the samples) closed through the discrete controller."""
    from .methods import discretize

    K = controller_model if controller_model is not None else loop.controller.model_at(T)
    return loop_model(loop, discretize(loop.plant, T, "zoh"), "r->y", K, method="exact hybrid")


def loop_reference(loop: ClosedLoop, channel: str, signal: Signal, T: float, t_final: float) -> np.ndarray:
    """The exact response of the loop's channel at ``0, T, ..., t_final``.

    Continuous controller: the continuous closed loop (augmented matrix exponential).
    Sampled-data loop: the hybrid loop, with the disturbance propagated exactly through the
    plant between samples by its linear generator.
    """
    from .reference import reference, time_grid

    if not loop.sampled:
        return reference(closed_loop_system(loop, channel), signal, T=T, t_final=t_final).y
    t = time_grid(T, t_final)
    K = loop.controller.model_at(T)
    if channel == "r->y":
        r = hybrid_model(loop, T, K).simulate(signal(t)).y
        return np.asarray(r, dtype=float)
    gen = signal.generator()
    if gen is None:
        raise ValueError(f"the exact hybrid reference needs an analytic disturbance (step, ramp, sine, polynomial, sums); "
                         f"got {signal.label!r}")
    F, H, w0 = (np.atleast_2d(np.asarray(g, float)) for g in gen)
    w0 = np.asarray(gen[2], float).ravel()
    P = loop.plant
    n, q = P.order, F.shape[0]
    # [xp; w; u] over one frame, u held: d/dt xp = A xp + B (H w + u)
    M = np.zeros((n + q + 1, n + q + 1))
    M[:n, :n] = P.A
    M[:n, n:n + q] = P.B @ H
    M[:n, n + q:] = P.B
    M[n:n + q, n:n + q] = F
    E = sla.expm(M * T)
    Pa = (E[:n + q, :n + q], E[:n + q, n + q:], np.hstack([P.C, P.D @ H]), P.D)
    # the augmented plant [xp; w] with input u; the disturbance d = H w is internal
    A, B, C, D = _connect(Pa, _blocks(K))
    x0 = np.concatenate([np.zeros(n), w0, np.zeros(K.order)])
    y = DiscreteModel(A, B[:, :1], C, D[:, :1], T, "exact hybrid").simulate(np.zeros(len(t)), x0=x0).y
    return np.asarray(y, dtype=float)
