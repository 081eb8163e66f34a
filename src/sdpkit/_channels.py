"""What a sweep studies, channel by channel: each channel's discrete model and exact reference,
and the evaluation of one (method, period) on every input (shared by :func:`sdpkit.sweep` and
:func:`sdpkit.budget.recommend`). Internal: see :mod:`sdpkit.study` for the behaviour."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from . import diagnostics as dg
from .methods import discretize
from .metrics import level, relative_to_envelope
from .model import DiscreteModel
from .reference import reference, time_grid
from .scoring import error_indices, roundoff_floor
from .signals import Signal
from .systems import LTISystem, as_system, ss

if TYPE_CHECKING:
    from .study import MethodSpec

TOTAL = "total"


# ---- what is studied: channels with a model and a reference ----------------------------
@dataclass(frozen=True, eq=False)
class _Channel:
    label: str
    system: LTISystem | None          # continuous system of the channel (None: sampled-data loop)
    col: int = 0                      # MIMO: input index; loops: loop channel
    row: int = 0


def _channel_delay(P: LTISystem, i: int, j: int) -> float | None:
    """The transport delay of channel input i -> output j (sdpkit.delays), or None."""
    d = (0.0 if P.input_delay is None else float(P.input_delay[i])) + \
        (0.0 if P.output_delay is None else float(P.output_delay[j]))
    return d or None


class _Plan:
    """Builds each channel's discrete model and exact reference; shared by sweep and recommend."""

    def __init__(self, obj: Any):
        from .loops import ClosedLoop

        self.loop = obj if isinstance(obj, ClosedLoop) else None
        if self.loop is not None:
            self.plant = self.loop.plant
            from .loops import closed_loop_system

            self.channels = [_Channel(c, None if self.loop.sampled else closed_loop_system(self.loop, c))
                             for c in self.loop.channels]
        else:
            self.plant = as_system(obj)
            if self.plant.is_siso:
                self.channels = [_Channel("", self.plant)]
            else:
                P = self.plant
                self.channels = [_Channel(f"u{i + 1}->y{j + 1}",
                                          _quiet(lambda i=i, j=j: ss(P.A, P.B[:, i:i + 1], P.C[j:j + 1], P.D[j:j + 1, i:i + 1],
                                                                     delay=_channel_delay(P, i, j))),
                                          i, j)
                                 for i in range(P.n_inputs) for j in range(P.n_outputs)]
        self._models: dict = {}
        self._refs: dict = {}
        self._ctrl: dict = {}

    @property
    def mimo(self) -> bool:
        return self.loop is None and not self.plant.is_siso

    @property
    def channel_labels(self) -> list[str]:
        labs = [c.label for c in self.channels]
        return labs + [TOTAL] if len(labs) > 1 else labs

    def base_model(self, spec: MethodSpec, T: float) -> DiscreteModel:
        key = (spec.label, T)
        if key not in self._models:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                self._models[key] = discretize(self.plant, T, spec.method, **dict(spec.options))
        return self._models[key]

    def model(self, spec: MethodSpec, T: float, ch: _Channel, derive_zeros: bool = False) -> DiscreteModel:
        """The channel's discrete model (``derive_zeros``: also its z-domain zeros, for listings
        and plots; the evaluation needs the poles only)."""
        m = self.base_model(spec, T)
        if self.loop is not None:
            from .loops import loop_model

            key = (spec.label, T)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                if key not in self._ctrl:
                    self._ctrl[key] = self.loop.controller.model_at(T, m.method, m.options)
                return loop_model(self.loop, m, ch.label, self._ctrl[key], method=spec.label, derive_zeros=derive_zeros)
        if self.mimo:
            i, j = ch.col, ch.row
            st = tuple((c, Bc[:, i:i + 1]) for c, Bc in m.stages)
            extra = {} if derive_zeros else {"poles": m.poles}
            return DiscreteModel(m.A, m.B[:, i:i + 1], m.C[j:j + 1], m.D[j:j + 1, i:i + 1], T, m.method,
                                 m.options, stages=st, **extra)
        return m

    def reference(self, ch: _Channel, sig: Signal, T: float, t_final: float, ref_method: str) -> np.ndarray:
        key = (ch.label, sig.label, T, t_final, ref_method)
        if key not in self._refs:
            if ch.system is not None:
                y = reference(ch.system, sig, T=T, t_final=t_final, method=ref_method).y
            else:
                from .loops import loop_reference

                y = loop_reference(self.loop, ch.label, sig, T, t_final)
                if not np.all(np.isfinite(y)):
                    raise ValueError("the exact hybrid response overflowed (an unstable loop over too long a horizon)")
            self._refs[key] = np.asarray(y, dtype=float)
        return self._refs[key]

    def growth(self, ch: _Channel, T: float) -> tuple[str, float]:
        """(kind, growth rate) of the exact system of the channel at T."""
        if ch.system is not None:
            return dg.plant_kind(ch.system), dg.plant_growth(ch.system)
        from .loops import hybrid_model

        if ("hybrid", T) not in self._ctrl:
            self._ctrl[("hybrid", T)] = _quiet(lambda: hybrid_model(self.loop, T)).spectral_radius
        rho = self._ctrl[("hybrid", T)]
        sigma = math.log(rho) / T if rho > 0 else -math.inf
        kind = "unstable" if rho > 1 + 1e-9 else ("marginal" if rho >= 1 - 1e-9 else "stable")
        return kind, sigma

    def judge_system(self, ch: _Channel):
        return ch.system if ch.system is not None else self.plant


def _quiet(f: Callable):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return f()


@dataclass(frozen=True)
class _Eval:
    values: dict          # index -> value
    stable: bool
    flag: str
    note: str
    levels: dict          # index -> level


def _evaluate(plan: _Plan, spec: MethodSpec, T: float, sigs: Sequence[Signal], idx: Sequence[str], t_final: float,
              ref_method: str, diags: list | None = None) -> dict[tuple[str, str], _Eval]:
    """Every channel's indices for every input at one (method, T); keys (channel, input)."""
    out: dict[tuple[str, str], _Eval] = {}
    t = time_grid(T, t_final)
    try:
        plan.base_model(spec, T)
        err = ""
    except ValueError as exc:
        err = f"not defined: {exc}"
    for s in sigs:
        stacked_e, stacked_r, any_flag, any_unstable, notes = [], [], "", False, []
        for ch in plan.channels:
            if err:
                ev = _Eval({i: math.inf for i in idx}, False, "not defined", err, {i: "" for i in idx})
                out[(ch.label, s.label)] = ev
                any_flag = any_flag or "not defined"
                continue
            try:
                m = plan.model(spec, T, ch)
            except ValueError as exc:
                ev = _Eval({i: math.inf for i in idx}, False, "not defined", f"not defined: {exc}", {i: "" for i in idx})
                out[(ch.label, s.label)] = ev
                any_flag = any_flag or "not defined"
                continue
            ref = plan.reference(ch, s, T, t_final, ref_method)
            r = m.simulate(s, t_final)
            kind, sigma = plan.growth(ch, T)
            flag = dg.judge_growth(kind, sigma, m, t_final)
            note = ""
            if not m.stable:
                note = f"model spectral radius {m.spectral_radius:.6g}"
            if r.diverged:
                flag = flag or "diverged"
                note = (note + "; " if note else "") + f"diverged at sample {r.diverged_at}"
            if flag and diags is not None:
                diags.append(dg.Diagnostic(dg.StabilityWarning, f"{spec.label} at T = {T:g} s"
                                           f"{' (' + ch.label + ')' if ch.label else ''}: {flag} "
                                           f"(spectral radius {m.spectral_radius:.6g}, plant {kind})",
                                           method=spec.label + ch.label, T=T))
            y, yr = np.asarray(r.y, float), ref
            if kind == "unstable" and np.all(np.isfinite(y)):
                y, yr = relative_to_envelope(y, yr, t, sigma)
            vals = error_indices(y, yr, t, idx)
            levels = _levels(vals, yr, t_final)
            out[(ch.label, s.label)] = _Eval(vals, bool(m.stable and not r.diverged), flag, note, levels)
            any_flag = any_flag or flag
            any_unstable = any_unstable or not (m.stable and not r.diverged)
            if note:
                notes.append(note)
            stacked_e.append(y)
            stacked_r.append(yr)
        if len(plan.channels) > 1:
            if len(stacked_e) == len(plan.channels):
                Y, R = np.column_stack(stacked_e), np.column_stack(stacked_r)
                vals = error_indices(Y, R, t, idx)
                levels = _levels(vals, R, t_final)
            else:
                vals, levels = {i: math.inf for i in idx}, {i: "" for i in idx}
            out[(TOTAL, s.label)] = _Eval(vals, not any_unstable and len(stacked_e) == len(plan.channels),
                                          any_flag, "; ".join(dict.fromkeys(notes)), levels)
    return out


def _levels(vals: Mapping[str, float], yr: np.ndarray, t_final: float) -> dict[str, str]:
    scale = float(np.max(np.abs(yr))) if yr.size else 0.0
    R = float(np.max(yr) - np.min(yr)) if yr.size else 0.0
    return {i: level(v, roundoff_floor(i, scale, t_final, R, yr.shape[0] if yr.ndim else 1)) for i, v in vals.items()}
