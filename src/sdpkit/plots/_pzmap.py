"""Poles and zeros of discrete models in the z-plane."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .._figstyle import StyleMap, finish, new_figure
from ..model import DiscreteModel

__all__ = ["plot_pzmap"]

#: points farther than this from the origin are listed, not drawn (they would shrink the rest)
FAR = 12.0


def plot_pzmap(models: Sequence[DiscreteModel], title: str = "", labels: Sequence[str] | None = None) -> Figure:
    """Poles (x) and zeros (o) of discrete models in the z-plane with the unit circle:
    one legend entry per model (its colour and marker size), square axes fitted to the
    points and the circle. Points beyond ``|z| = 12`` are listed under the axes."""
    labels = list(labels) if labels is not None else [m.method for m in models]
    fig, axes = new_figure(1, 1, width=4.4, height=4.4)
    ax = axes[0, 0]
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(th), np.sin(th), color="0.3", lw=0.8, zorder=1)
    ax.axhline(0, color="0.7", lw=0.5, zorder=0)
    ax.axvline(0, color="0.7", lw=0.5, zorder=0)
    styles = StyleMap(zip(labels, (m.T for m in models)))
    pts = [np.array([1 + 0j, -1 + 0j, 1j, -1j])]
    far, handles = [], []
    for k, (m, lab) in enumerate(zip(models, labels)):
        st = styles[(lab, m.T)]
        size = 8.0 - 3.0 * k / max(1, len(models) - 1)   # later models smaller: coincident points stay visible
        p = np.asarray(m.poles, complex)
        z = np.asarray(m.zeros, complex) if m.zeros is not None else np.zeros(0, complex)
        fin_p, fin_z = p[np.isfinite(p) & (np.abs(p) <= FAR)], z[np.isfinite(z) & (np.abs(z) <= FAR)]
        n_far = (len(p) - len(fin_p)) + (len(z) - len(fin_z))
        if n_far:
            far.append(f"{lab}: {n_far} beyond |z| = {FAR:g}")
        ax.plot(fin_p.real, fin_p.imag, "x", color=st.color, ms=size, mew=1.3, ls="none")
        ax.plot(fin_z.real, fin_z.imag, "o", color=st.color, ms=size, mfc="none", mew=1.0, ls="none")
        pts += [fin_p, fin_z]
        handles.append(Line2D([], [], color=st.color, marker="x", ms=6, mew=1.3, ls="none", label=lab))
    allp = np.concatenate(pts)
    xlo, xhi = float(allp.real.min()), float(allp.real.max())
    ylo, yhi = float(allp.imag.min()), float(allp.imag.max())
    half = 0.5 * max(xhi - xlo, yhi - ylo) * 1.1
    cx, cy = 0.5 * (xlo + xhi), 0.5 * (ylo + yhi)
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    notes = ["x: poles, o: zeros (one colour per model; later models drawn smaller)."]
    if far:
        notes.append("Not drawn: " + "; ".join(far) + ".")
    return finish(fig, axes, title=title or "pole-zero map", handles=handles, footnotes=notes)
