"""Error index against sampling period (the report's Fig. 1-19)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .._figstyle import StyleMap, finish, fit_limits, new_figure
from ..study import SweepResult

__all__ = ["plot_error_vs_period"]


def _label(result: SweepResult, m: str, input: str, index: str, channel: str | None) -> str:
    try:
        fit = result.order_fit(m, input, index, channel)
    except KeyError:
        return m
    desc = fit.describe()
    if fit.label:
        return f"{m} ({desc})"
    return f"{m} (order {desc})" if desc != "n/a" else m


def plot_error_vs_period(result: SweepResult, input: str | None = None, index: str | None = None,
                         channel: str | None = None) -> Figure:
    """Error index against sampling period on log-log axes, each method's fitted order in
    the legend. Flagged points (a model that does not behave like the plant) are drawn as
    x on the top edge; exact and round-off-level points are not fitted and sit as open
    markers on the bottom edge: the y-axis spans the decades that carry information."""
    input = input or result.input_labels[0]
    index = index or result.indices[0]
    fig, axes = new_figure(1, 1, height=3.6)
    ax = axes[0, 0]
    Ts = np.array(result.periods, float)
    tab = np.asarray(result.table(input, index, channel), float)
    stab = np.asarray(result.stable_table(input, channel), bool)
    lev = np.asarray(result.level_table(input, index, channel))
    good_all = np.isfinite(tab) & (tab > 0) & stab & (lev == "")
    lim = fit_limits(tab[good_all], log=True, pad=0.08)
    lo, hi = lim if lim is not None else (1e-3, 1.0)
    styles = StyleMap(m.label for m in result.methods)
    clipped = flagged = False
    for i, m in enumerate(result.methods):
        good, at_floor, bad = good_all[i], stab[i] & (lev[i] != ""), ~stab[i]
        if not (good.any() or at_floor.any() or bad.any()):
            continue
        st = styles[m.label]
        lab = _label(result, m.label, input, index, channel)
        if good.any():
            ax.plot(Ts[good], tab[i][good], ms=4, lw=1.0, label=lab, **st.kw())
            lab = "_"
        if at_floor.any():
            ax.plot(Ts[at_floor], np.full(at_floor.sum(), lo), ls="none", marker=st.marker, mfc="none",
                    color=st.color, ms=6 + (i % 3) * 1.5, clip_on=False, label=lab, zorder=3)
            clipped, lab = True, "_"
        if bad.any():
            ax.plot(Ts[bad], np.full(bad.sum(), hi), ls="none", marker="x", color=st.color, ms=6, mew=1.4,
                    clip_on=False, label=lab, zorder=3)
            flagged = True
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(lo, hi)
    if len(Ts) > 1:
        ax.set_xlim(Ts.min() / 1.15, Ts.max() * 1.15)
    ax.grid(True, which="minor", alpha=0.12, lw=0.5)
    ax.set_xlabel("sampling period T (s)")
    ax.set_ylabel(index.upper() + (" (relative to the envelope)" if getattr(result, "relative", False) else ""))
    ch = f", {channel}" if channel else ""
    notes = []
    if flagged:
        notes.append("x on the top edge: model flagged (it does not behave like the plant; not fitted).")
    if clipped:
        notes.append("Open markers on the bottom edge: exact or at round-off (not fitted; the axis is clipped there).")
    if not good_all.any() and not flagged and not clipped:
        notes.append("No method gave a finite error.")
    return finish(fig, axes, title=f"{index.upper()} against T, input {input}{ch}", footnotes=notes)
