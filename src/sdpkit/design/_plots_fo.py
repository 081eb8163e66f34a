"""Figures of FO designs (matplotlib, no pyplot state). Computation never lives here:
the functions take models, results and :class:`~sdpkit.design.fo.ModelResponse` records
computed by :mod:`sdpkit.design.fo` and return a ``matplotlib.figure.Figure``.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_fo_bode", "plot_fo_responses", "plot_fo_off_period", "plot_fo_history"]


def _fig(w: float = 7.5, h: float = 4.5) -> Figure:
    return Figure(figsize=(w, h), layout="constrained")


def plot_fo_bode(system: Any, models: Sequence[tuple[str, Any]], grid: Any = None, w: Any = None,
                 title: str = "") -> Figure:
    """Bode magnitude and phase of labelled discrete models against the continuous system,
    up to the Nyquist frequency; the FO grid (if given) is shaded and marked."""
    Tmin = min((m.T for _, m in models), default=0.1)
    wn = np.pi / Tmin
    if w is None:
        lo = float(np.min(grid)) / 5 if grid is not None and np.min(grid) > 0 else 1e-2 * wn
        w = np.logspace(np.log10(max(lo, 1e-4 * wn)), np.log10(wn), 400)
    w = np.asarray(w, float)
    fig = _fig(7.5, 6.0)
    ax, ax2 = fig.subplots(2, 1, sharex=True)
    h = system.freqresp(w)
    ax.semilogx(w, 20 * np.log10(np.abs(h)), "k-", lw=1.8, label="continuous")
    ax2.semilogx(w, np.unwrap(np.angle(h)) * 180 / np.pi, "k-", lw=1.8)
    for label, m in models:
        ww = w[w <= np.pi / m.T * (1 + 1e-12)]
        hd = m.freqresp(ww)
        line, = ax.semilogx(ww, 20 * np.log10(np.abs(hd)), lw=1.1, label=f"{label} (T = {m.T:g} s)")
        ax2.semilogx(ww, np.unwrap(np.angle(hd)) * 180 / np.pi, lw=1.1, color=line.get_color())
    if grid is not None:
        g = np.asarray(grid, float)
        g = g[g > 0]
        if g.size:
            for a in (ax, ax2):
                a.axvspan(g.min(), g.max(), color="0.9", zorder=0)
            hg = system.freqresp(g)
            ax.plot(g, 20 * np.log10(np.abs(hg)), "k|", ms=8, label="FO grid")
    for a in (ax, ax2):
        a.axvline(wn, color="0.4", ls=":", lw=0.8)
        a.grid(True, which="both", alpha=0.3)
    db = 20 * np.log10(np.abs(h[np.isfinite(h) & (h != 0)]))
    if db.size:   # a zero at the Nyquist frequency (Tustin) would flatten the rest
        ax.set_ylim(float(db.min()) - 30.0, float(db.max()) + 20.0)
    ax.set_ylabel("magnitude (dB)")
    ax.set_title(title or "frequency response (dotted: Nyquist)")
    ax.legend(fontsize=8)
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (rad/s)")
    return fig


def plot_fo_responses(records: Sequence[Any], input: str, title: str = "") -> Figure:
    """Responses to one input of several models (``ModelResponse`` records) against the
    exact response, with their errors below."""
    recs = [r for r in records if r.input == input]
    fig = _fig(7.5, 5.5)
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    if not recs:
        ax.set_title(f"no responses to {input}")
        return fig
    ref = max((r.reference for r in recs), key=lambda x: len(x.t))
    ax.plot(ref.t, ref.y, "k-", lw=1.6, label="exact")
    R = max(float(np.ptp(ref.y)), 1e-12)
    emax = 0.0
    for r in recs:
        ax.plot(r.response.t, r.response.y, ".-", ms=3, lw=0.8, label=f"{r.label} (T = {r.T:g} s)")
        e = r.response.y - r.reference.y
        ax2.plot(r.response.t, e, ".-", ms=2, lw=0.7, label=r.label)
        m = float(np.nanmax(np.abs(e))) if e.size else 0.0
        if np.isfinite(m) and m < 2 * R:
            emax = max(emax, m)
    ax.set_ylim(float(np.min(ref.y)) - 0.3 * R, float(np.max(ref.y)) + 0.3 * R)
    if emax > 0:
        ax2.set_ylim(-1.1 * emax, 1.1 * emax)
    ax.set_ylabel("output")
    ax.set_title(title or f"responses to {input}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("error")
    ax2.grid(alpha=0.3)
    return fig


def plot_fo_off_period(records: Sequence[Any], title: str = "") -> Figure:
    """The report's Fig. 1-6: error of a model designed at one T and run at another,
    against a model designed at the new T (``ModelResponse`` records of one input)."""
    fig = _fig(7.5, 4.5)
    ax = fig.subplots()
    for r in records:
        ax.plot(r.response.t, r.response.y - r.reference.y, ".-", ms=3, lw=0.9,
                label=f"{r.label}: MSE {r.errors.get('mse', float('nan')):.3g}")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("error against the exact response")
    ax.set_title(title or "designed at one T, run at another")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def plot_fo_history(results: Sequence[tuple[str, Any]], title: str = "") -> Figure:
    """Convergence history (E per iteration of the best start and the polish) of FO designs."""
    fig = _fig(7.5, 4.0)
    ax = fig.subplots()
    for label, res in results:
        h = np.asarray(res.history, float)
        h = h[np.isfinite(h) & (h > 0)]
        if h.size:
            ax.semilogy(np.arange(h.size), h, lw=1, label=f"{label} (E = {res.cost:.4g})")
    ax.set_xlabel("iteration")
    ax.set_ylabel("E")
    ax.set_title(title or "FO convergence history")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return fig
