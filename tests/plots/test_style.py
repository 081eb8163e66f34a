"""The shared style: distinct series styles, limits fitted to the informative data,
traces that must not be drawn."""

from __future__ import annotations

import numpy as np
import pytest

from sdpkit._figstyle import MAX_DISTINCT, StyleMap, fit_limits, left_out_note, series_styles, trace_problem


@pytest.mark.parametrize("n", [20, 40])
def test_style_tuples_distinct(n):
    st = series_styles(n)
    tuples = [(s.color, s.marker, s.linestyle) for s in st]
    assert len(set(tuples)) == n
    # neighbours differ in colour and marker (the eye compares neighbours in a legend)
    for a, b in zip(st, st[1:]):
        assert a.color != b.color and a.marker != b.marker
    assert MAX_DISTINCT >= 40


def test_style_colours_are_real_and_distinct():
    from matplotlib.colors import to_rgb

    cols = {s.color for s in series_styles(10)}
    rgb = np.array([to_rgb(c) for c in cols])
    assert len(cols) == 10
    d = np.sqrt(((rgb[:, None] - rgb[None]) ** 2).sum(-1)) + np.eye(10)
    assert d.min() > 0.2


def test_stylemap_same_key_same_style():
    m = StyleMap(["a", "b"])
    assert m["a"] == m["a"] and m["a"] != m["b"] and m["c"] == series_styles(3)[2] and len(m) == 3


def test_series_styles_rejects_negative():
    with pytest.raises(ValueError, match=">= 0"):
        series_styles(-1)


def test_fit_limits_contains_informative_data():
    rng = np.random.default_rng(5)
    for _ in range(50):
        v = 10.0 ** rng.uniform(-14, 3, size=rng.integers(1, 30))
        bad = np.array([np.nan, np.inf, -np.inf, 0.0, -1.0])
        lo, hi = fit_limits(np.concatenate([v, bad]), log=True)
        assert lo < v.min() and hi > v.max()
        assert np.log10(hi / lo) <= np.log10(v.max() / v.min()) + 2.0  # no decades wasted
        lin = rng.normal(size=20) * 10.0 ** rng.uniform(-6, 6)
        lo, hi = fit_limits(np.concatenate([lin, [np.nan]]))
        assert lo < lin.min() and hi > lin.max()
        assert (hi - lo) < 1.2 * np.ptp(lin) + 1e-300
    assert fit_limits([np.nan, -1.0], log=True) is None
    lo, hi = fit_limits([2.0, 2.0])
    assert lo < 2.0 < hi


def test_trace_problem():
    ref = np.sin(np.linspace(0, 6, 50))
    assert trace_problem(ref + 0.01, ref) is None
    assert trace_problem(ref, ref, stable=False) == "unstable"
    assert trace_problem(np.r_[ref[:-1], np.nan], ref) == "diverged"
    assert trace_problem(ref, ref, diverged=True) == "diverged"
    assert trace_problem(ref * 50, ref) == "grows out of range"
    assert "ab2 (unstable)" in left_out_note([("ab2", "unstable")]) and "1 trace," in left_out_note([("x", "y")])
    assert left_out_note([]) == ""
