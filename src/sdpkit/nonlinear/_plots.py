"""Figures for nonlinear simulations and ARSO (matplotlib only; no computation here).

Every function returns a new ``matplotlib.figure.Figure`` (not shown, not saved).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

__all__ = ["plot_trajectories", "plot_errors", "plot_arso_history", "plot_study"]


def _figure(n: int, ncols: int = 2, height: float = 2.3):
    from matplotlib.figure import Figure

    nrows = int(np.ceil(n / ncols))
    fig = Figure(figsize=(5.2 * ncols, height * nrows + 0.6), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes


def plot_trajectories(reference, runs: Mapping[str, object], *, units: Sequence[str] | None = None, title: str = ""):
    """Each state of the ``runs`` (label -> Trajectory) over time, against ``reference``."""
    states = reference.states
    fig, axes = _figure(len(states))
    for i, (ax, s) in enumerate(zip(axes, states)):
        ax.plot(reference.t, reference.X[:, i], color="k", lw=2.2, alpha=0.35, label="reference")
        for label, tr in runs.items():
            g = tr.last_good + 1
            ax.plot(tr.t[:g], tr.X[:g, i], lw=1.0, label=label)
        u = f" ({units[i]})" if units and units[i] else ""
        ax.set_ylabel(f"{s}{u}")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


def plot_errors(reference, runs: Mapping[str, object], *, units: Sequence[str] | None = None, title: str = ""):
    """``x - x_ref`` of each state for each run (the trajectories are too close to tell apart)."""
    states = reference.states
    fig, axes = _figure(len(states))
    for i, (ax, s) in enumerate(zip(axes, states)):
        for label, tr in runs.items():
            g = tr.last_good + 1
            ax.plot(tr.t[:g], tr.X[:g, i] - reference.X[:g, i], lw=1.0, label=label)
        u = f" ({units[i]})" if units and units[i] else ""
        ax.set_ylabel(f"error in {s}{u}")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


def plot_arso_history(results: Mapping[str, object], *, states: Sequence[str] | None = None, title: str = ""):
    """Best J (each element relative to its starting value) against the trial number.

    ``results``: label -> :class:`~sdpkit.nonlinear.ARSOResult`. One panel per result,
    one line per element of J; the dots mark the successful trials.
    """
    fig, axes = _figure(len(results), ncols=min(2, max(1, len(results))), height=2.8)
    for ax, (label, r) in zip(axes, results.items()):
        h = r.history
        J0 = np.where(h.best_J[0] > 0, h.best_J[0], 1.0)
        rel = h.best_J / J0
        n = np.arange(rel.shape[0])
        for j in range(rel.shape[1]):
            name = states[j] if states is not None and j < len(states) else f"J{j + 1}"
            ax.step(n, rel[:, j], where="post", lw=1.0, label=f"J{j + 1} {name}" if states is not None else name)
        succ = np.nonzero(h.success)[0]
        ax.plot(succ, np.min(rel[succ], axis=1), "k.", ms=3, label="successes")
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_ylabel("best J / J at start")
        ax.set_title(f"{label}: {r.trials} trials, {r.successes} successes", fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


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
