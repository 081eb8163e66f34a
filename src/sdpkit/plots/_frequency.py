"""Frequency-domain figures: Bode plots and frequency-domain errors of discrete models,
each drawn up to its own Nyquist frequency."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .._figstyle import EXACT, StyleMap, finish, fit_limits, new_figure
from ..model import DiscreteModel
from ..systems import LTISystem

__all__ = ["plot_bode", "plot_frequency_errors"]


def _label(lab: str, T: float, one_T: bool) -> str:
    return lab if one_T else f"{lab} (T = {T:g} s)"


def plot_frequency_errors(system: LTISystem, models: Sequence[DiscreteModel], labels: Sequence[str] | None = None,
                          w: Any = None, title: str = "", w_mark: float | None = None) -> Figure:
    """|H(jw) - Hd(e^{jwT})| / |H(jw)| and the phase error (degrees) against frequency, up to
    each model's Nyquist frequency; ``w_mark`` marks the user's frequency of interest."""
    from ..metrics import frequency_errors

    labels = list(labels) if labels is not None else [m.method for m in models]
    if w is None:
        Tmin = min(m.T for m in models) if models else 0.1
        ev = np.abs(system.eigenvalues)
        ev = ev[ev > 0]
        wlo = min(0.01, 0.1 * float(np.min(ev, initial=1.0)))
        w = np.logspace(np.log10(wlo), np.log10(0.999 * np.pi / Tmin), 300)
    w = np.asarray(w, float)
    fig, axes = new_figure(2, 1, sharex=True, height=2.5)
    ax, ax2 = axes[:, 0]
    one_T = len({m.T for m in models}) <= 1
    styles = StyleMap(zip(labels, (m.T for m in models)))
    rels, phs, none = [], [], []
    for k, (m, lab) in enumerate(zip(models, labels)):
        ww = w[w < np.pi / m.T]
        if ww.size == 0:
            none.append(lab)
            continue
        fe = frequency_errors(system, m, ww)
        rel = np.where(np.isfinite(fe["rel"]) & (fe["rel"] > 0), fe["rel"], np.nan)
        if np.all(np.isnan(rel)):
            none.append(lab)
            continue
        st = styles[(lab, m.T)]
        every = (k % max(1, ww.size // 12), max(1, ww.size // 12))  # markers staggered
        ax.plot(ww, rel, lw=1.0, ms=3.5, markevery=every, label=_label(lab, m.T, one_T), **st.kw())
        ax2.plot(ww, fe["phase"], lw=1.0, ms=3.5, markevery=every, **st.kw())
        rels.append(rel)
        phs.append(fe["phase"])
    ax.set_xscale("log")
    ax.set_yscale("log")
    if rels:
        lim = fit_limits(np.concatenate(rels), log=True, floor=1e-16)
        if lim:
            ax.set_ylim(*lim)
        lim = fit_limits(np.concatenate(phs), pad=0.08)
        if lim:
            ax2.set_ylim(*lim)
    notes = []
    if w_mark:
        for a in (ax, ax2):
            a.axvline(w_mark, color="k", ls="--", lw=0.8)
        notes.append(f"Dashed: the frequency of interest w = {w_mark:g} rad/s.")
    if none:
        notes.append("No finite error below Nyquist (not drawn): " + ", ".join(none) + ".")
    ax.set_ylabel("|H - Hd| / |H|")
    ax2.set_ylabel("phase error (deg)")
    ax2.set_xlabel("frequency (rad/s)")
    if one_T and models:
        title = title or f"frequency-domain error at T = {models[0].T:g} s"
    return finish(fig, axes, title=title or "frequency-domain error", footnotes=notes)


def plot_bode(system: LTISystem, models: Sequence[DiscreteModel], w: Any = None, title: str = "",
              labels: Sequence[str] | None = None) -> Figure:
    """Bode magnitude and phase of discrete models against the continuous system, up to
    each model's Nyquist frequency (dotted). The magnitude axis spans the continuous
    response +-40 dB, so a zero at z = -1 does not flatten the rest."""
    labels = list(labels) if labels is not None else [m.method for m in models]
    if w is None:
        Tmin = min(m.T for m in models) if models else 0.1
        pmax = float(np.max(np.abs(system.eigenvalues), initial=1.0))
        w = np.logspace(np.log10(min(0.01, 0.1 * pmax)), np.log10(np.pi / Tmin), 400)
    w = np.asarray(w, float)
    fig, axes = new_figure(2, 1, sharex=True, height=2.5)
    ax, ax2 = axes[:, 0]
    h = system.freqresp(w)
    with np.errstate(divide="ignore"):
        mag_c = 20 * np.log10(np.abs(h))
    ph_c = np.unwrap(np.angle(h)) * 180 / np.pi
    ax.plot(w, mag_c, label="continuous", **EXACT)
    ax2.plot(w, ph_c, **EXACT)
    one_T = len({m.T for m in models}) <= 1
    styles = StyleMap(zip(labels, (m.T for m in models)))
    phases = [ph_c]
    for k, (m, lab) in enumerate(zip(models, labels)):
        ww = w[w <= np.pi / m.T]
        hd = m.freqresp(ww)
        with np.errstate(divide="ignore"):
            mag = 20 * np.log10(np.abs(hd))
        st = styles[(lab, m.T)]
        every = (k % max(1, ww.size // 12), max(1, ww.size // 12))  # markers staggered
        ax.plot(ww, mag, lw=1.0, ms=3.5, markevery=every, label=_label(lab, m.T, one_T) + ("" if m.stable else " (unstable)"), **st.kw())
        ph = np.unwrap(np.angle(hd)) * 180 / np.pi
        ax2.plot(ww, ph, lw=1.0, ms=3.5, markevery=every, **st.kw())
        phases.append(ph)
    for T in sorted({m.T for m in models}):
        for a in (ax, ax2):
            a.axvline(np.pi / T, color="0.35", ls=":", lw=0.9)
    ax.set_xscale("log")
    fin = mag_c[np.isfinite(mag_c)]
    if fin.size:
        ax.set_ylim(float(fin.min()) - 40, float(fin.max()) + 40)
    allph = np.concatenate(phases)
    lim = fit_limits(allph[np.abs(allph) < 1e5], pad=0.06)
    if lim:
        ax2.set_ylim(*lim)
    ax.set_ylabel("magnitude (dB)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (rad/s)")
    notes = ["Dotted: Nyquist frequency pi/T; the magnitude axis spans the continuous response +-40 dB."]
    if one_T and models:
        title = title or f"frequency response at T = {models[0].T:g} s"
    return finish(fig, axes, title=title or "frequency response", footnotes=notes)
