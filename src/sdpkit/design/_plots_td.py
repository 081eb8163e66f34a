"""Figure of a time-domain design's error zone (matplotlib, no computation here)."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .._figstyle import EXACT, PALETTE, finish, fit_limits, new_figure

__all__ = ["plot_zone", "degenerate_zone"]

#: a zone narrower than this fraction of the exact response's range is round-off: the
#: design reduced to a hold equivalent (zoh/foh) that is exact at the samples
DEGENERATE = 1e-9


def degenerate_zone(z: Any, rel: float = DEGENERATE) -> bool:
    """True when the zone's half-width is at round-off level against the exact response
    (``half_width <= rel * range``): its figure would show a line, not a zone."""
    ex = np.asarray(z.exact, float)
    span = float(np.ptp(ex)) if ex.size else 0.0
    scale = max(span, float(np.max(np.abs(ex), initial=0.0)), 1e-300)
    return bool(np.isfinite(z.half_width)) and float(z.half_width) <= rel * scale


def plot_zone(z: Any, title: str = "") -> Figure:
    """Both responses in the zone ``exact +- eta`` (top) and the error against ``+-eta``
    (a :class:`~sdpkit.design.td.Zone`)."""
    fig, axes = new_figure(2, 1, height_ratios=[1.6, 1.0], sharex=True, height=2.4)
    ax, ax2 = axes[:, 0]
    eta = float(z.half_width)
    zone_c, model_c = PALETTE[0], PALETTE[3]
    ax.fill_between(z.t, z.exact - eta, z.exact + eta, color=zone_c, alpha=0.2, lw=0,
                    label=f"zone exact +- {eta:.3g}")
    ax.plot(z.t, z.exact, label="exact", **EXACT)
    ms = 3.0 if len(z.t) <= 120 else 1.8
    ax.plot(z.t, z.simulated, ls="none", marker="o", ms=ms, color=model_c, label=f"model ({z.label})")
    ax.set_ylim(*(fit_limits(np.concatenate([z.exact - eta, z.exact + eta]), pad=0.08) or (-1, 1)))
    e = np.asarray(z.simulated, float) - np.asarray(z.exact, float)
    ax2.plot(z.t, e, ls="-", marker="o", ms=ms * 0.8, lw=0.7, color=model_c)
    ax2.axhline(eta, color=zone_c, lw=0.9, ls="--", label="+- half-width")
    ax2.axhline(-eta, color=zone_c, lw=0.9, ls="--")
    ax2.set_ylim(-1.15 * max(eta, 1e-300), 1.15 * max(eta, 1e-300))
    ax.set_ylabel("output")
    ax2.set_ylabel("model - exact")
    ax2.set_xlabel("t (s)")
    return finish(fig, axes, title=title or f"min-max zone, input {z.input}")
