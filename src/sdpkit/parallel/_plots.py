"""Figures of the parallel study (computation lives in :mod:`._study`)."""

from __future__ import annotations

from matplotlib.figure import Figure

from ._study import ParallelStudy

__all__ = ["plot_answer", "plot_error_vs_rate"]


def plot_answer(study: ParallelStudy, case: str) -> Figure:
    """Error against frame rate reached with P processors of the target processor (one
    line per method, synchronous solid, pipelined dashed) and the long-word baseline."""
    fig = Figure(figsize=(7.0, 4.6))
    ax = fig.add_subplot(111)
    rows = [a for a in study.answer if a.case == case]
    for i, m in enumerate(dict.fromkeys(a.method for a in rows)):
        rs = sorted((a for a in rows if a.method == m), key=lambda a: a.P)
        col = f"C{i % 10}"
        ax.loglog([a.rate_hz for a in rs], [a.error_synchronous for a in rs], "o-", color=col, label=f"{m} synchronous")
        ax.loglog([a.rate_hz for a in rs], [a.error_pipelined for a in rs], "s--", color=col, alpha=0.7,
                  label=f"{m} pipelined")
        for a in rs:
            ax.annotate(f"P={a.P}", (a.rate_hz, a.error_synchronous), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
        if rs:
            ax.loglog([1.0 / rs[0].baseline_T], [rs[0].baseline_error], "*", color=col, markersize=12)
    ax.set_xlabel(f"frame rate reached on {study.target} (Hz)")
    ax.set_ylabel("error (largest state, mean |x - x_ref| / range)")
    bT = next((a.baseline_T for a in study.answer if a.case == case), None)
    at = f" at T = {bT:g} s" if bT else ""
    ax.set_title(f"{case}: P processors at their frame rate; stars: one long-word processor{at}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


def plot_error_vs_rate(study: ParallelStudy, case: str, format: str) -> Figure:
    """Error against T for each method and scheme at the largest P of the case."""
    fig = Figure(figsize=(7.0, 4.6))
    ax = fig.add_subplot(111)
    cs = [c for c in study.configs if c.case == case and c.format == format]
    if cs:
        Pm = max(c.P for c in cs)
        styles = {"synchronous": "o-", "pipelined": "s--", "multirate": "^:"}
        for i, m in enumerate(dict.fromkeys(c.method for c in cs)):
            for sch, sty in styles.items():
                pts = sorted((c.T, c.error) for c in cs if c.method == m and c.scheme == sch and c.P == Pm)
                if pts:
                    ax.loglog([p[0] for p in pts], [p[1] for p in pts], sty, color=f"C{i % 10}", label=f"{m} {sch}")
        ax.set_title(f"{case}, {format}, P = {Pm}: error against frame time")
    ax.set_xlabel("T (s)")
    ax.set_ylabel("error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig
