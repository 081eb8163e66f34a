"""Figures of the parallel study (computation lives in :mod:`._study`), in the style of
:mod:`sdpkit._figstyle`."""

from __future__ import annotations

from matplotlib.figure import Figure

from .._figstyle import StyleMap, finish, new_figure
from ._study import ParallelStudy

__all__ = ["plot_answer", "plot_error_vs_rate"]


def plot_answer(study: ParallelStudy, case: str) -> Figure:
    """Error against frame rate reached with P processors of the target processor (one
    colour and marker per method, synchronous solid, pipelined dashed with open markers)
    and the long-word baseline (stars)."""
    fig, axes = new_figure(1, 1, height=3.4)
    ax = axes[0, 0]
    rows = [a for a in study.answer if a.case == case]
    styles = StyleMap(a.method for a in rows)
    for m in dict.fromkeys(a.method for a in rows):
        rs = sorted((a for a in rows if a.method == m), key=lambda a: a.P)
        st = styles[m]
        ax.plot([a.rate_hz for a in rs], [a.error_synchronous for a in rs], color=st.color, marker=st.marker,
                ls="-", ms=5, lw=1.0, label=f"{m} synchronous")
        ax.plot([a.rate_hz for a in rs], [a.error_pipelined for a in rs], color=st.color, marker=st.marker,
                ls="--", mfc="none", ms=5, lw=1.0, label=f"{m} pipelined")
        for a in rs:
            ax.annotate(f"P={a.P}", (a.rate_hz, a.error_synchronous), fontsize=6.5, xytext=(3, 3),
                        textcoords="offset points", color="0.3")
        if rs:
            ax.plot([1.0 / rs[0].baseline_T], [rs[0].baseline_error], "*", color=st.color, markersize=11,
                    label=f"{m} long word, one processor")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"frame rate reached on {study.target} (Hz)")
    ax.set_ylabel("error (largest state, mean |x - x_ref| / range)")
    bT = next((a.baseline_T for a in study.answer if a.case == case), None)
    at = f" at T = {bT:g} s" if bT else ""
    return finish(fig, axes, title=f"{case}: P processors at their frame rate",
                  footnotes=[f"Stars: one long-word processor{at}; labels: number of processors P."])


def plot_error_vs_rate(study: ParallelStudy, case: str, format: str) -> Figure:
    """Error against T for each method and scheme at the largest P of the case."""
    fig, axes = new_figure(1, 1, height=3.4)
    ax = axes[0, 0]
    cs = [c for c in study.configs if c.case == case and c.format == format]
    title = f"{case}, {format}: error against frame time"
    if cs:
        Pm = max(c.P for c in cs)
        lines = {"synchronous": "-", "pipelined": "--", "multirate": ":"}
        styles = StyleMap(c.method for c in cs)
        for m in dict.fromkeys(c.method for c in cs):
            st = styles[m]
            for sch, ls in lines.items():
                pts = sorted((c.T, c.error) for c in cs if c.method == m and c.scheme == sch and c.P == Pm)
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], color=st.color, marker=st.marker, ls=ls,
                            mfc=st.color if sch == "synchronous" else "none", ms=4.5, lw=1.0, label=f"{m} {sch}")
        title = f"{case}, {format}, P = {Pm}: error against frame time"
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("T (s)")
    ax.set_ylabel("error")
    return finish(fig, axes, title=title,
                  footnotes=["Colour and marker: method; solid: synchronous, dashed: pipelined, dotted: multirate."])
