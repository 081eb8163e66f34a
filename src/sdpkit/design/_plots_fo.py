"""Figures of FO designs (matplotlib, no pyplot state), in the style of :mod:`sdpkit._figstyle`.
Computation never lives here: the functions take models, results and
:class:`~sdpkit.design.fo.ModelResponse` records computed by :mod:`sdpkit.design.fo` and
return a ``matplotlib.figure.Figure``.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .._figstyle import EXACT, StyleMap, finish, fit_limits, left_out_note, new_figure, trace_problem

__all__ = ["plot_fo_bode", "plot_fo_responses", "plot_fo_off_period", "plot_fo_history"]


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
    fig, axes = new_figure(2, 1, sharex=True, height=2.5)
    ax, ax2 = axes[:, 0]
    h = system.freqresp(w)
    with np.errstate(divide="ignore"):
        ax.plot(w, 20 * np.log10(np.abs(h)), label="continuous", **EXACT)
    phases = [np.unwrap(np.angle(h)) * 180 / np.pi]
    ax2.plot(w, phases[0], **EXACT)
    styles = StyleMap(lab for lab, _ in models)
    one_T = len({m.T for _, m in models}) <= 1
    for k, (label, m) in enumerate(models):
        ww = w[w <= np.pi / m.T * (1 + 1e-12)]
        hd = m.freqresp(ww)
        st = styles[label]
        n = max(1, ww.size // 12)
        lab = label if one_T else f"{label} (T = {m.T:g} s)"
        with np.errstate(divide="ignore"):
            ax.plot(ww, 20 * np.log10(np.abs(hd)), lw=1.0, ms=3.5, markevery=(k % n, n), label=lab, **st.kw())
        ph = np.unwrap(np.angle(hd)) * 180 / np.pi
        ax2.plot(ww, ph, lw=1.0, ms=3.5, markevery=(k % n, n), **st.kw())
        phases.append(ph)
    notes = ["Dotted: Nyquist frequency pi/T."]
    if grid is not None:
        g = np.asarray(grid, float)
        g = g[g > 0]
        if g.size:
            for a in (ax, ax2):
                a.axvspan(g.min(), g.max(), color="0.92", zorder=0)
            hg = system.freqresp(g)
            ax.plot(g, 20 * np.log10(np.abs(hg)), "k|", ms=8, label="FO grid")
            notes.append("Shaded: the span of the FO design grid.")
    for a in (ax, ax2):
        a.axvline(wn, color="0.35", ls=":", lw=0.9)
    ax.set_xscale("log")
    db = 20 * np.log10(np.abs(h[np.isfinite(h) & (h != 0)]))
    if db.size:   # a zero at the Nyquist frequency (Tustin) would flatten the rest
        ax.set_ylim(float(db.min()) - 30.0, float(db.max()) + 20.0)
    allph = np.concatenate(phases)
    lim = fit_limits(allph[np.isfinite(allph)], pad=0.06)
    if lim:
        ax2.set_ylim(*lim)
    ax.set_ylabel("magnitude (dB)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (rad/s)")
    return finish(fig, axes, title=title or "frequency response", footnotes=notes)


def plot_fo_responses(records: Sequence[Any], input: str, title: str = "") -> Figure:
    """Responses to one input of several models (``ModelResponse`` records) against the
    exact response, with their errors below; unstable or diverged models are left out
    and named under the axes."""
    recs = [r for r in records if r.input == input]
    fig, axes = new_figure(2, 1, height_ratios=[1.6, 1.0], sharex=True, height=2.4)
    ax, ax2 = axes[:, 0]
    if not recs:
        return finish(fig, axes, title=title or f"no responses to {input}", footnotes=[f"No model was run on {input}."])
    ref = max((r.reference for r in recs), key=lambda x: len(x.t))
    ry = np.asarray(ref.y, float)
    ax.plot(ref.t, ry, label="exact", **EXACT)
    styles = StyleMap(r.label for r in recs)
    one_T = len({r.T for r in recs}) <= 1
    left, errs = [], []
    for r in recs:
        lab = r.label if one_T else f"{r.label} (T = {r.T:g} s)"
        y = np.asarray(r.response.y, float)
        why = trace_problem(y, ry, diverged=r.response.diverged, stable=r.stable)
        if why:
            left.append((lab, why))
            continue
        st = styles[r.label]
        ms = 3.0 if len(y) <= 80 else 1.6
        ax.plot(r.response.t, y, lw=0.8, ms=ms, label=lab, **st.kw())
        e = y - np.asarray(r.reference.y, float)
        ax2.plot(r.response.t, e, lw=0.7, ms=ms * 0.8, **st.kw())
        errs.append(e)
    ax.set_ylim(*(fit_limits(ry, pad=0.12) or (-1, 1)))
    if errs:
        lim = fit_limits(np.concatenate(errs), pad=0.08)
        if lim:
            ax2.set_ylim(*lim)
    ax2.axhline(0, color="0.5", lw=0.6, zorder=1)
    ax.set_ylabel("output")
    ax2.set_ylabel("model - exact")
    ax2.set_xlabel("t (s)")
    fig.sdp_left_out = tuple(left)  # type: ignore[attr-defined]
    return finish(fig, axes, title=title or f"responses to {input}",
                  footnotes=[left_out_note(left, "models")] if left else [])


def _design_key(label: str) -> tuple[str, bool]:
    """``"fo-3 designed at 0.1, run at 0.2"`` -> ("fo-3", True); ``"fo-3 designed at 0.2"``
    -> ("fo-3", False): the two versions of one design share colour and marker."""
    base, sep, rest = label.partition(" designed at ")
    return (base if sep else label), (", run at" in rest)


def plot_fo_off_period(records: Sequence[Any], title: str = "") -> Figure:
    """The report's Fig. 1-6: error of a model designed at one T and run at another,
    against a model designed at the new T (``ModelResponse`` records of one input).
    Both versions of a design share colour and marker: run off its period dashed with
    open markers, redesigned at the new period solid. Unstable runs are left out and named."""
    fig, axes = new_figure(1, 1, height=3.4)
    ax = axes[0, 0]
    styles = StyleMap(_design_key(r.label)[0] for r in records)
    left, errs = [], []
    for k, r in enumerate(records):
        key, off = _design_key(r.label)
        e = np.asarray(r.response.y, float) - np.asarray(r.reference.y, float)
        why = trace_problem(r.response.y, r.reference.y, diverged=r.response.diverged, stable=r.stable)
        if why:
            left.append((r.label, why))
            continue
        st = styles[key]
        n = max(1, len(e) // 16)   # ~16 markers a trace, staggered so coincident traces stay visible
        ax.plot(r.response.t, e, color=st.color, marker=st.marker, ls="--" if off else "-", lw=0.9, ms=4.0,
                markevery=(k % n, n),
                mfc="none" if off else st.color, label=f"{r.label}: MSE {r.errors.get('mse', float('nan')):.3g}")
        errs.append(e)
    ax.axhline(0, color="k", lw=0.8)
    if errs:
        lim = fit_limits(np.concatenate(errs), pad=0.08)
        if lim:
            ax.set_ylim(*lim)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("error against the exact response")
    notes = ["Dashed, open markers: designed at one T and run at another; solid: designed at the new T "
             "(one colour and marker per design)."]
    if left:
        notes.append(left_out_note(left, "runs"))
    fig.sdp_left_out = tuple(left)  # type: ignore[attr-defined]
    return finish(fig, axes, title=title or "designed at one T, run at another", footnotes=notes)


def plot_fo_history(results: Sequence[tuple[str, Any]], title: str = "") -> Figure:
    """Convergence history (E per iteration of the best start and the polish) of FO designs."""
    fig, axes = new_figure(1, 1, height=3.0)
    ax = axes[0, 0]
    styles = StyleMap(lab for lab, _ in results)
    allh = []
    handles = []
    for label, res in results:
        h = np.asarray(res.history, float)
        h = h[np.isfinite(h) & (h > 0)]
        st = styles[label]
        if h.size:
            n = max(1, h.size // 10)
            ax.plot(np.arange(h.size), h, lw=1.0, ms=3.5, markevery=n, **st.kw())
            handles.append(Line2D([], [], lw=1.0, ms=3.5, label=f"{label} (E = {res.cost:.4g})", **st.kw()))
            allh.append(h)
    ax.set_yscale("log")
    if allh:
        lim = fit_limits(np.concatenate(allh), log=True, pad=0.05)
        if lim:
            ax.set_ylim(*lim)
    ax.set_xlabel("iteration")
    ax.set_ylabel("E")
    return finish(fig, axes, title=title or "FO convergence history", handles=handles)
