"""Figures of the word-length study (matplotlib; computation never lives here).

Every function takes results computed by :mod:`sdpkit.precision` and returns a
``matplotlib.figure.Figure`` built without pyplot's global state.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from .._figstyle import MARKERS, PALETTE, finish, fit_limits, new_figure
from ._errormodel import crossing, roundoff_error, truncation_error
from ._study import WordLengthStudy

__all__ = ["plot_state_errors", "plot_total_errors", "plot_error_model", "plot_model_vs_simulation"]

_STYLES = {"nearest": "-", "zero": "--", "up": "-.", "down": "-.", "stochastic": ":"}


def _colors(names: Sequence[str]) -> dict[str, str]:
    return {n: PALETTE[i % len(PALETTE)] for i, n in enumerate(dict.fromkeys(names))}


def _style(study: WordLengthStudy):
    """Colour: number format; marker: method; line style: rounding."""
    col = _colors([c.format for c in study.curves])
    mk = {m: MARKERS[i % len(MARKERS)] for i, m in enumerate(dict.fromkeys(c.method for c in study.curves))}
    return col, mk


def _fig():
    fig, axes = new_figure(1, 1, width=6.0, height=3.6)
    ax = axes[0, 0]
    ax.set_xscale("log")
    ax.set_yscale("log")
    return fig, axes, ax


_KEY = "Colour: number format; marker: method; line style: rounding (solid nearest, dashed zero, dash-dot up/down, dotted stochastic)."


def _fit(ax, data) -> None:
    lim = fit_limits(np.concatenate([np.ravel(d) for d in data]) if data else [], log=True, pad=0.08)
    if lim:
        ax.set_ylim(*lim)


def plot_state_errors(study: WordLengthStudy, state: int) -> Figure:
    """Error of one state against sampling frequency 1/T, every configuration
    (the report's Figs. 2-2 .. 2-4); the least error of each curve is ringed."""
    if not 0 <= state < len(study.state_names):
        raise ValueError(f"state must be an index 0..{len(study.state_names) - 1}, got {state}")
    col, mk = _style(study)
    fig, axes, ax = _fig()
    for c in study.curves:
        e = c.state_error[:, state]
        f = 1.0 / c.T
        ax.plot(f, e, _STYLES.get(c.rounding, "-"), color=col[c.format], marker=mk[c.method], ms=3, lw=1,
                  label=c.label)
        j = int(np.argmin(e))
        ax.plot([f[j]], [e[j]], "o", mfc="none", mec=col[c.format], ms=9)
    ax.set_xlabel("sampling frequency 1/T (Hz)")
    ax.set_ylabel("mean |error| / range")
    _fit(ax, [c.state_error[:, state] for c in study.curves])
    return finish(fig, axes, title=f"state {study.state_names[state]}: total error against sampling frequency",
                  footnotes=[_KEY, "Rings: the least error of each curve."])


def plot_total_errors(study: WordLengthStudy) -> Figure:
    """Total error (mean over the states) against sampling frequency, every configuration."""
    col, mk = _style(study)
    fig, axes, ax = _fig()
    for c, o in zip(study.curves, study.optimum):
        ax.plot(1.0 / c.T, c.error, _STYLES.get(c.rounding, "-"), color=col[c.format], marker=mk[c.method],
                  ms=3, lw=1, label=c.label)
        if o.interior:
            ax.plot([1.0 / o.T_opt], [o.error], "o", mfc="none", mec=col[c.format], ms=10)
    ax.set_xlabel("sampling frequency 1/T (Hz)")
    ax.set_ylabel("mean over states of mean |error| / range")
    _fit(ax, [c.error for c in study.curves])
    return finish(fig, axes, title="total error against sampling frequency",
                  footnotes=[_KEY, "Rings: a minimum inside the range of T."])


def plot_error_model(z: np.ndarray, orders: Sequence[int] = (1, 2), nbs: Sequence[float] = (23, 47)) -> Figure:
    """The report's Fig. 2-1: truncation (eqs. 2-7, 2-9) and round-off bounds
    (eqs. 2-12, 2-13) against T w_c, with the crossings marked."""
    z = np.asarray(z, dtype=float)
    fig, axes, ax = _fig()
    for k, p in enumerate(orders):
        ax.plot(z, truncation_error(z, p), color=PALETTE[k % len(PALETTE)], lw=1.6, label=f"truncation, order {p}")
        for j, nb in enumerate(nbs):
            ax.plot(z, roundoff_error(z, p, nb=nb), color=PALETTE[k % len(PALETTE)], ls=["--", ":", "-."][j % 3], lw=1,
                      label=f"round-off Nb = {nb:g}, order {p}")
            zc = crossing(p, nb=nb)
            ax.plot([zc], [float(truncation_error(zc, p))], "o", color=PALETTE[k % len(PALETTE)], ms=5)
    ax.set_xlabel("T w_c")
    ax.set_ylabel("relative error per step")
    return finish(fig, axes, title="Fig. 2-1: truncation against round-off",
                  footnotes=["Colour: order; solid: truncation; dashed/dotted: round-off bounds; dots: crossings."])


def plot_model_vs_simulation(study: WordLengthStudy, method: str) -> Figure:
    """Simulated total errors of one method against |T w_c|, with the analytic
    truncation line of its order and each configuration's round-off line."""
    curves = [c for c in study.curves if c.method == method]
    if not curves:
        raise ValueError(f"the study has no curves for method {method!r}")
    col = _colors([c.format for c in study.curves])
    fig, axes, ax = _fig()
    w = abs(study.w_c)
    zmin, zmax = float(study.T.min()) * w, float(study.T.max()) * w
    zz = np.logspace(np.log10(zmin) - 0.3, np.log10(zmax) + 0.3, 200)
    first = study.models[(curves[0].method, curves[0].format, curves[0].rounding)]
    ax.plot(zz, first.truncation(zz / w), "k-", lw=1.6, label=f"truncation (order {first.order})")
    seen = set()
    for c in curves:
        m = study.models[(c.method, c.format, c.rounding)]
        ls = _STYLES.get(c.rounding, "-")
        ax.plot(c.T * w, c.error, ls, color=col[c.format], marker="o", ms=3, lw=1.2,
                  label=f"simulated {c.format} / {c.rounding}")
        if m.u not in seen:
            seen.add(m.u)
            ax.plot(zz, m.roundoff(zz / w), color=col[c.format], ls=":", lw=1,
                      label=f"round-off bound Nb = {m.nb:g}")
            if zz[0] <= m.z_cross <= zz[-1]:
                ax.axvline(m.z_cross, color=col[c.format], lw=0.6, alpha=0.6)
    ax.set_xlabel("|T w_c|")
    ax.set_ylabel("error")
    _fit(ax, [c.error for c in curves])
    return finish(fig, axes, title=f"{method}: analytic model and simulation",
                  footnotes=["Lines: analytic truncation and round-off bounds; markers: simulated; "
                             "vertical lines: truncation/round-off crossings."])
