"""Time responses of discrete models against the exact one (one method at one T, or
one method at several T). Unstable or diverged traces are left out and named."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .._figstyle import EXACT, StyleMap, finish, fit_limits, left_out_note, new_figure, trace_problem
from ..model import DiscreteResponse
from ..reference import Response

__all__ = ["plot_responses", "plot_periods"]


def _y(r) -> np.ndarray:
    y = np.asarray(r.y, float)
    return y if y.ndim == 1 else y[:, 0]


def _ref_at(ref: Response, t: np.ndarray) -> np.ndarray:
    rt, ry = np.asarray(ref.t, float), _y(ref)
    if len(rt) == len(t) and np.allclose(rt, t, rtol=0, atol=1e-12 * max(1.0, float(rt[-1]))):
        return ry
    return np.interp(t, rt, ry)


def _ms(n: int) -> float:
    return 3.2 if n <= 60 else (2.4 if n <= 200 else 1.4)


def plot_responses(reference: Response, responses: Sequence[DiscreteResponse], title: str = "",
                   unstable: Sequence[str] = ()) -> Figure:
    """Responses of several discrete models (markers at the samples) against the exact
    one, with their errors below. A response whose model is unstable (its label in
    ``unstable``), that diverged, or that grows out of the exact response's range is
    left out and named under the axes."""
    fig, axes = new_figure(2, 1, height_ratios=[1.6, 1.0], sharex=True, height=2.4)
    ax, ax2 = axes[:, 0]
    ry = _y(reference)
    ax.plot(reference.t, ry, label=f"exact ({reference.method})", **EXACT)
    styles = StyleMap(r.method for r in responses)
    Ts = {r.T for r in responses}
    one_T = len(Ts) == 1
    left: list[tuple[str, str]] = []
    kept_err = []
    for r, lab, y, t in _drawable(responses, ry, lambda r: r.method if one_T else f"{r.method} (T = {r.T:g} s)",
                                  lambda r: r.method, unstable, left):
        st = styles[r.method]
        ax.plot(t, y, ms=_ms(len(t)), lw=0.8, label=lab, **st.kw())
        e = y - _ref_at(reference, t)
        ax2.plot(t, e, ms=_ms(len(t)) * 0.8, lw=0.7, **st.kw())
        kept_err.append(e)
    _two_panels(ax, ax2, ry, kept_err, "model - exact")
    T_txt = f" at T = {next(iter(Ts)):g} s" if one_T else ""
    notes = [left_out_note(left, "models")] if left else []
    fig.sdp_left_out = tuple(left)
    return finish(fig, axes, title=title or f"responses to {reference.label}{T_txt}", footnotes=notes)


def _drawable(responses, ry, label, key, unstable, left: list):
    """``(response, label, y, t)`` of each trace that may be drawn as numbers; the others
    (unstable: ``key(r)`` in ``unstable``, diverged, or growing out of the exact response's
    range) are appended to ``left`` as ``(label, reason)``."""
    bad = set(unstable)
    for r in responses:
        lab = label(r)
        y = _y(r)
        why = trace_problem(y, ry, diverged=r.diverged, stable=key(r) not in bad)
        if why:
            left.append((lab, why))
            continue
        yield r, lab, y, np.asarray(r.t, float)


def _two_panels(ax, ax2, ry, errs, err_label: str) -> None:
    """The output panel fitted to the exact response, the error panel to the errors drawn
    (with a zero line), and both panels' labels."""
    ax.set_ylim(*(fit_limits(ry, pad=0.12) or (-1, 1)))
    if errs:
        lim = fit_limits(np.concatenate(errs), pad=0.08)
        if lim is not None:
            ax2.set_ylim(*lim)
    ax2.axhline(0.0, color="0.5", lw=0.6, zorder=1)
    ax.set_ylabel("output")
    ax2.set_ylabel(err_label)
    ax2.set_xlabel("t (s)")


def plot_periods(references: Sequence[Response], responses: Sequence[DiscreteResponse], title: str = "",
                 unstable: Sequence[float] = ()) -> Figure:
    """One method at several sampling periods (held between samples) against the exact
    response, with the error at the samples below (one colour, marker and line style per
    period). Unstable or diverged runs are left out and named."""
    fig, axes = new_figure(2, 1, height_ratios=[1.5, 1.0], sharex=True, height=2.4)
    ax, ax2 = axes[:, 0]
    fine = max(references, key=lambda r: len(r.t))
    ry = _y(fine)
    ax.plot(fine.t, ry, label="exact", **EXACT)
    styles = StyleMap(sorted({r.T for r in responses}))
    left: list[tuple[str, str]] = []
    errs = []
    handles = [Line2D([], [], label="exact", **EXACT)]
    for r, lab, y, t in _drawable(sorted(responses, key=lambda r: r.T), ry, lambda r: f"T = {r.T:g} s",
                                  lambda r: r.T, unstable, left):
        st = styles[r.T]
        ax.step(t, y, where="post", lw=0.9, color=st.color, ls=st.linestyle)
        ax.plot(t, y, ls="none", marker=st.marker, ms=_ms(len(t)), color=st.color)
        handles.append(Line2D([], [], lw=0.9, ms=4, label=lab, **st.kw()))
        e = y - _ref_at(fine, t)
        ax2.plot(t, e, lw=0.8, ms=_ms(len(t)), **st.kw())
        errs.append(e)
    _two_panels(ax, ax2, ry, errs, "error at the samples")
    notes = ["Top: each model's output held between its samples (markers at the samples)."]
    if left:
        notes.append(left_out_note(left, "runs"))
    fig.sdp_left_out = tuple(left)
    return finish(fig, axes, title=title or "one method at several sampling periods", footnotes=notes,
                  handles=handles)
