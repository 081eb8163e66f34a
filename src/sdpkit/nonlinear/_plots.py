"""Figures for nonlinear simulations and ARSO (matplotlib only; no computation here), in
the style of :mod:`sdpkit._figstyle`.

Every function returns a new ``matplotlib.figure.Figure`` (not shown, not saved).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.ticker import NullFormatter

from .._figstyle import StyleMap, finish, fit_limits, new_figure

__all__ = ["plot_trajectories", "plot_errors", "plot_arso_history", "plot_study"]


def _grid(n: int, ncols: int = 2, height: float = 1.9, width: float = 3.9):
    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols))
    fig, axes = new_figure(nrows, ncols, width=width, height=height)
    flat = axes.ravel()
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, axes, flat


def _stopped(runs: Mapping[str, object]) -> list[str]:
    out = []
    for label, tr in runs.items():
        if not getattr(tr, "completed", True):
            g = tr.last_good
            out.append(f"{label} stopped at t = {tr.t[max(g, 0)]:.4g} s ({tr.reason or 'left the finite range'})")
    return out


def plot_trajectories(reference, runs: Mapping[str, object], *, units: Sequence[str] | None = None, title: str = ""):
    """Each state of the ``runs`` (label -> Trajectory) over time, against ``reference``.
    A run that stopped (diverged) is drawn up to its last good sample and named under the axes."""
    states = reference.states
    fig, axes, flat = _grid(len(states))
    styles = StyleMap(runs)
    for i, (ax, s) in enumerate(zip(flat, states)):
        ax.plot(reference.t, reference.X[:, i], color="k", lw=2.4, alpha=0.35, label="reference", zorder=1.5)
        for label, tr in runs.items():
            g = tr.last_good + 1
            st = styles[label]
            ax.plot(tr.t[:g], tr.X[:g, i], lw=1.0, ms=2.5, markevery=max(1, g // 10), label=label, **st.kw())
        lim = fit_limits(reference.X[:, i], pad=0.15)
        if lim:
            ax.set_ylim(*lim)
        u = f" ({units[i]})" if units and units[i] else ""
        ax.set_ylabel(f"{s}{u}")
        ax.set_xlabel("t (s)")
    stop = _stopped(runs)
    return finish(fig, axes, title=title, footnotes=["Stopped runs: " + "; ".join(stop) + "."] if stop else [])


def plot_errors(reference, runs: Mapping[str, object], *, units: Sequence[str] | None = None, title: str = ""):
    """``x - x_ref`` of each state for each run (the trajectories are too close to tell apart)."""
    states = reference.states
    fig, axes, flat = _grid(len(states))
    styles = StyleMap(runs)
    for i, (ax, s) in enumerate(zip(flat, states)):
        for label, tr in runs.items():
            g = tr.last_good + 1
            st = styles[label]
            ax.plot(tr.t[:g], tr.X[:g, i] - reference.X[:g, i], lw=1.0, ms=2.5, markevery=max(1, g // 10),
                    label=label, **st.kw())
        ax.axhline(0, color="0.5", lw=0.6, zorder=1)
        u = f" ({units[i]})" if units and units[i] else ""
        ax.set_ylabel(f"error in {s}{u}")
        ax.set_xlabel("t (s)")
    stop = _stopped(runs)
    return finish(fig, axes, title=title, footnotes=["Stopped runs: " + "; ".join(stop) + "."] if stop else [])


def plot_arso_history(results: Mapping[str, object], *, states: Sequence[str] | None = None, title: str = ""):
    """Best J (each element relative to its starting value) against the trial number.

    ``results``: label -> :class:`~sdpkit.nonlinear.ARSOResult`. One panel per result,
    one line per element of J (the same style in every panel); the dots mark the
    successful trials.
    """
    fig, axes, flat = _grid(len(results), ncols=2, height=2.2)
    styles = StyleMap()
    for ax, (label, r) in zip(flat, results.items()):
        h = r.history
        J0 = np.where(h.best_J[0] > 0, h.best_J[0], 1.0)
        rel = h.best_J / J0
        n = np.arange(rel.shape[0])
        for j in range(rel.shape[1]):
            name = f"J{j + 1} {states[j]}" if states is not None and j < len(states) else f"J{j + 1}"
            st = styles[name]
            ax.step(n, rel[:, j], where="post", lw=1.0, color=st.color, ls=st.linestyle, label=name)
        succ = np.nonzero(h.success)[0]
        ax.plot(succ, np.min(rel[succ], axis=1), "k.", ms=3, label="successful trials")
        ax.set_yscale("log")
        ax.yaxis.set_minor_formatter(NullFormatter())
        lim = fit_limits(rel, log=True, pad=0.05)
        if lim:
            ax.set_ylim(*lim)
        ax.set_xlabel("trial")
        ax.set_ylabel("best J / J at start")
        ax.set_title(f"{label}: {r.trials} trials, {r.successes} success{'' if r.successes == 1 else 'es'}", fontsize=8)
    return finish(fig, axes, title=title)


def plot_study(study, maneuver: str | None = None):
    """The study's figures for one maneuver: (trajectories, errors, ARSO history)."""
    man = study.maneuvers[0] if maneuver is None else maneuver
    ref = study.references[(man, study.T)]
    labels = ["forward-difference"] + [f"ARSO-{k}" for k in study.terms]
    runs = {lab: study.trajectories[(lab, man)] for lab in labels if (lab, man) in study.trajectories}
    f1 = plot_trajectories(ref, runs, units=study.units, title=f"{study.model_name}: maneuver {man}, T = {study.T:g} s")
    f2 = plot_errors(ref, runs, units=study.units, title=f"errors against the reference, maneuver {man}, T = {study.T:g} s")
    hist = {}
    for (m, k), lev in study.levels.items():
        if m != man:
            continue
        for i, r in enumerate(lev.search.runs):
            start = " ".join(f"{v:.4g}" for v in r.x0)
            hist[f"ARSO-{k} from [{start}]{' (kept)' if i == lev.chosen else ''}"] = r
    f3 = plot_arso_history(hist, states=study.states,
                           title=f"ARSO runs on maneuver {man}: best J against trials (vector criterion)")
    return f1, f2, f3
