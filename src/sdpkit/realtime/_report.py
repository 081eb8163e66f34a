"""Histogram plot and report section of a real-time run or calibration."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["calibration_section", "histogram_figure", "run_section"]


def histogram_figure(run: Any):
    """Histograms of the per-frame compute time and start lateness (us, log counts)."""
    from .._figstyle import PALETTE, finish, new_figure

    fig, axes = new_figure(1, 2, width=3.6, height=2.6)
    for ax, data, label in ((axes[0, 0], run.compute_ns, "compute time per frame"),
                            (axes[0, 1], run.lateness_ns, "frame start lateness")):
        v = np.asarray(data, float) / 1e3
        ax.hist(v, bins=60, color=PALETTE[0], log=True)
        for q, ls in ((50, ":"), (99, "--"), (99.9, "-.")):
            ax.axvline(np.percentile(v, q), color="k", ls=ls, lw=0.9, label=f"p{q:g}")
        ax.set_xlabel(f"{label} (us)")
        ax.set_ylabel("frames")
    return finish(fig, axes, title=f"{run.name}: {run.frames} frames of {run.frame_s * 1e3:g} ms, {run.overruns} "
                  f"overruns ({'SCHED_FIFO' if run.sched_fifo else 'normal scheduler'})",
                  footnotes=["Vertical lines: percentiles of each panel's data."])


def _table(summary: dict):
    from ..report import Table

    keys = ["frames", "frame_s", "overruns", "compute_p50_us", "compute_p99_us", "compute_p999_us", "compute_max_us",
            "lateness_p50_us", "lateness_p999_us", "lateness_max_us", "sched_fifo", "mlocked"]
    return Table(("quantity", "value"), tuple((k, summary[k]) for k in keys if k in summary))


def run_section(run: Any):
    from ..report import Answer, FigureItem, Section

    s = run.summary()
    ok = run.overruns == 0
    answer = Answer(
        question=f"Does {run.name} keep real time at {s['frame_rate_hz']:g} Hz ({run.frame_s * 1e3:g} ms frames) on this machine?",
        answer=(f"{'Yes' if ok else 'No'}: {run.overruns} overruns in {run.frames} frames; compute time p99.9 "
                f"{s.get('compute_p999_us', float('nan')):.4g} us, start lateness p99.9 {s.get('lateness_p999_us', float('nan')):.4g} us"
                f" ({'SCHED_FIFO' if run.sched_fifo else 'normal scheduler: other jobs can delay frames'})."),
        flagged=() if ok else (f"{run.overruns} frames overran their {run.frame_s * 1e3:g} ms slot",),
        kind="Real-time run")
    text = (f"{run.name} ({run.arith}) ran {run.frames} frames at {s['frame_rate_hz']:g} Hz on CLOCK_MONOTONIC with "
            "absolute-time sleeps; compute time and lateness were measured in the C loop. " + " ".join(run.notes))
    return Section("Real-time run", text=text, tables=(_table(s),),
                   figures=(FigureItem(f"{run.name}_realtime_histogram", histogram_figure(run),
                                       "compute time and start lateness per frame"),),
                   data=s, key="realtime", answer=answer)


def calibration_section(cal: Any):
    from ..report import Answer, Section, Table

    s = cal.summary()
    rows = [("highest sustainable frame rate (Hz)", cal.rate_hz), ("shortest frame (s)", cal.frame_min_s),
            ("margin", cal.margin)] + [(k, v) for k, v in cal.stats.items()]
    if cal.check:
        rows.append(("overruns in the check run", cal.check["overruns"]))
    text = ("frame >= (p99.9 compute + p99.9 wake-up lateness) x (1 + margin). " + " ".join(cal.notes))
    answer = Answer(question="What is the highest frame rate this machine sustains for the exported model?",
                    answer=f"{cal.rate_hz:.4g} Hz (frames of {cal.frame_min_s:.4g} s, margin {cal.margin:g}).",
                    flagged=(f"{cal.check['overruns']} overruns in the check run",) if cal.check and cal.check.get("overruns") else (),
                    kind="Real-time calibration")
    return Section("Real-time calibration", text=text, tables=(Table(("quantity", "value"), tuple(rows)),),
                   data=s, key="calibration", answer=answer)
