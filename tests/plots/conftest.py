"""Shared figure checks: the geometry of a laid-out figure, measured with its renderer."""

from __future__ import annotations

import numpy as np
import pytest


def boxes(fig):
    """(renderer, figure box, [axes boxes], [legend boxes], [text boxes]) in pixels."""
    r = fig.canvas.get_renderer()
    fb = fig.bbox
    axes = [ax.get_window_extent(r) for ax in fig.axes if ax.get_visible()]
    legs = [lg.get_window_extent(r) for lg in fig.legends] + [ax.get_legend().get_window_extent(r)
                                                               for ax in fig.axes if ax.get_legend()]
    texts = [t.get_window_extent(r) for t in fig.texts if t.get_text()]
    if fig._suptitle is not None:
        texts.append(fig._suptitle.get_window_extent(r))
    return r, fb, axes, legs, texts


def check_layout(fig):
    """Legends never overlap an axes' data area; every decoration lies inside the figure;
    footnotes sit under the lowest axes."""
    r, fb, axes, legs, texts = boxes(fig)
    tol = 0.5
    for lb in legs:
        for ab in axes:
            ov_w = min(lb.x1, ab.x1) - max(lb.x0, ab.x0)
            ov_h = min(lb.y1, ab.y1) - max(lb.y0, ab.y0)
            assert ov_w <= tol or ov_h <= tol, f"legend {lb} overlaps axes {ab}"
        assert lb.x0 >= fb.x0 - tol and lb.x1 <= fb.x1 + tol and lb.y0 >= fb.y0 - tol and lb.y1 <= fb.y1 + tol
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        tb = ax.get_tightbbox(r)
        assert tb.x0 >= fb.x0 - 1 and tb.x1 <= fb.x1 + 1 and tb.y0 >= fb.y0 - 1 and tb.y1 <= fb.y1 + 1, \
            f"axes decorations {tb} leave the figure {fb}"
    for tx in texts:
        assert tx.x0 >= fb.x0 - tol and tx.x1 <= fb.x1 + tol and tx.y0 >= fb.y0 - tol and tx.y1 <= fb.y1 + tol
    low = min((ab.y0 for ab in axes), default=0)
    for t in fig.texts:
        if t.get_text() and t.get_va() == "top" and t.get_ha() == "left":  # footnotes
            assert t.get_window_extent(r).y1 < low


def footnote(fig) -> str:
    return " ".join(t.get_text() for t in fig.texts if t.get_ha() == "left")


def labels(fig) -> list[str]:
    out = []
    for lg in fig.legends:
        out += [t.get_text() for t in lg.get_texts()]
    return out


def line_data(ax):
    """Finite y data of every labelled or unlabelled data line of an axes (not ax[hv]lines)."""
    ys = []
    for ln in ax.get_lines():
        x, y = (np.asarray(v, float) for v in ln.get_data())
        if x.size > 2:
            ys.append(y[np.isfinite(y)])
    return ys


@pytest.fixture(scope="module")
def lti():
    import sdpkit as sp

    sys = sp.tf([1.0, 2.0], [1.0, 1.4, 1.0, 0.3])
    return sys
