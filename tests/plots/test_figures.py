"""Every public plotting function: a Figure laid out by the shared style (legend outside
the data area, footnotes under the axes, decorations inside the figure), axes that contain
the informative data, unstable traces left out and named."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from matplotlib.figure import Figure

import sdpkit as sp
from sdpkit import plots

from .conftest import check_layout, footnote, labels, line_data

METHODS = ["tustin", "zoh", "foh", "matched", "ab2", "rk2", "rk4", "sage"]
T_UNSTABLE = 1.5  # AB-2's stability region ends near |lambda T| = 1: unstable here, the others not


@pytest.fixture(scope="module")
def case(lti):
    models = [sp.discretize(lti, T_UNSTABLE, m) for m in METHODS]
    u = sp.step()
    ref = sp.reference(lti, u, T=T_UNSTABLE, t_final=45.0)
    resp = [replace(m.simulate(u, 45.0), method=lab) for m, lab in zip(models, METHODS)]
    return models, ref, resp


def test_unstable_model_exists(case):
    models, _, _ = case
    assert [m.method for m in models if not m.stable] == ["ab2"]


def test_responses_leave_out_unstable_and_name_it(case):
    models, ref, resp = case
    fig = plots.plot_responses(ref, resp, unstable=[lab for lab, m in zip(METHODS, models) if not m.stable])
    assert isinstance(fig, Figure)
    check_layout(fig)
    assert "ab2" not in " ".join(labels(fig)) and "tustin" in labels(fig)
    assert "ab2 (unstable)" in footnote(fig) and fig.sdp_left_out == (("ab2", "unstable"),)
    top, bottom = fig.axes[:2]
    lo, hi = top.get_ylim()
    ry = np.asarray(ref.y)
    assert lo < ry.min() and hi > ry.max() and (hi - lo) < 2.0 * np.ptp(ry)   # fitted, not flattened
    for y in line_data(top):
        assert y.min() >= lo and y.max() <= hi          # every drawn trace fits the frame
    elo, ehi = bottom.get_ylim()
    for y in line_data(bottom):
        assert y.min() >= elo and y.max() <= ehi


def test_responses_detect_growth_without_a_flag(case):
    _, ref, resp = case
    fig = plots.plot_responses(ref, resp)   # no stability told: the growing AB-2 is still caught
    assert "ab2" not in " ".join(labels(fig)) and "ab2" in footnote(fig)


def test_periods_error_panel_and_styles(lti):
    u = sp.step()
    Ts = [0.05, 0.1, 0.2, 0.4, 1.5]
    refs = [sp.reference(lti, u, T=0.0125, t_final=20.0)]
    resp = [sp.discretize(lti, T, "ab2").simulate(u, 20.0) for T in Ts]
    fig = plots.plot_periods(refs, resp, unstable=[T for T in Ts if not sp.discretize(lti, T, "ab2").stable])
    check_layout(fig)
    assert len(fig.axes) == 2                                   # outputs and an error panel
    labs = labels(fig)
    assert [lab for lab in labs if lab.startswith("T =")] == ["T = 0.05 s", "T = 0.1 s", "T = 0.2 s", "T = 0.4 s"]
    assert "T = 1.5 s (unstable)" in footnote(fig)
    marks = {(ln.get_color(), ln.get_marker()) for ln in fig.axes[1].get_lines() if ln.get_marker() not in ("None", "")}
    assert len(marks) == 4                                     # distinguishable


def test_pzmap_one_entry_per_model_fitted_square(case):
    models, _, _ = case
    fig = plots.plot_pzmap(models, labels=METHODS)
    check_layout(fig)
    assert labels(fig) == METHODS
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert abs((x1 - x0) - (y1 - y0)) < 1e-9 * (x1 - x0)        # square
    pts = np.concatenate([np.r_[m.poles, m.zeros if m.zeros is not None else []] for m in models])
    pts = pts[np.abs(pts) <= 12]
    assert x0 <= min(pts.real.min(), -1) and x1 >= max(pts.real.max(), 1)
    assert y0 <= min(pts.imag.min(), -1) and y1 >= max(pts.imag.max(), 1)
    span = max(np.ptp(np.r_[pts.real, -1, 1]), np.ptp(np.r_[pts.imag, -1, 1]))
    assert (x1 - x0) <= 1.25 * span                             # fitted, not a fixed +-3


def test_error_vs_period(lti):
    res = sp.sweep(lti, ["tustin", "zoh", "ab2", "rk4"], [0.05, 0.1, 0.2, 0.5, 1.5], [sp.step()], t_final=40.0)
    fig = plots.plot_error_vs_period(res)
    check_layout(fig)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    tab = np.asarray(res.table(res.input_labels[0], res.indices[0]), float)
    ok = (np.isfinite(tab) & (tab > 0) & np.asarray(res.stable_table(res.input_labels[0]), bool)
          & (np.asarray(res.level_table(res.input_labels[0], res.indices[0])) == ""))
    assert lo < tab[ok].min() and hi > tab[ok].max()
    assert np.log10(hi / lo) < np.log10(tab[ok].max() / tab[ok].min()) + 1.5
    assert "flagged" in footnote(fig)                           # AB-2 at 1.5 s on the top edge


def test_frequency_figures(lti, case):
    models, _, _ = case
    for fig in (plots.plot_bode(lti, models, labels=METHODS),
                plots.plot_frequency_errors(lti, models, METHODS, w_mark=0.5)):
        check_layout(fig)
        assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert "ab2 (unstable)" in labels(plots.plot_bode(lti, models, labels=METHODS))


def test_many_series_legend_stays_outside(lti):
    Ts = np.linspace(0.05, 0.5, 40)
    models = [sp.discretize(lti, float(T), "tustin") for T in Ts]
    fig = plots.plot_bode(lti, models)
    check_layout(fig)
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label() and not ln.get_label().startswith("_")][1:]
    assert len({(ln.get_color(), ln.get_marker(), ln.get_linestyle()) for ln in lines}) == 40


def test_domain_figures_share_the_style():
    from types import SimpleNamespace

    from sdpkit.precision._plots import plot_error_model
    from sdpkit.realtime._report import histogram_figure

    fig = plot_error_model(np.logspace(-7, -0.5, 60))
    check_layout(fig)
    assert len(labels(fig)) == 6 and "crossings" in footnote(fig)
    rng = np.random.default_rng(2)
    run = SimpleNamespace(compute_ns=rng.gamma(2.0, 2e3, 5000), lateness_ns=rng.gamma(1.5, 1e4, 5000), name="x",
                          frames=5000, frame_s=1e-3, overruns=0, sched_fifo=False)
    fig = histogram_figure(run)
    check_layout(fig)
    assert labels(fig) == ["p50", "p99", "p99.9"] and len(fig.axes) == 2


def test_fo_off_period_versions_share_colour_and_marker(lti):
    from types import SimpleNamespace

    u = sp.step()
    recs = []
    for lab, T in (("fo-1 designed at 0.2, run at 0.1", 0.1), ("fo-1 designed at 0.1", 0.1), ("tustin at 0.1", 0.1)):
        m = sp.discretize(lti, T, "zoh" if "run at" in lab else "tustin")
        r = m.simulate(u, 10.0)
        ref = sp.reference(lti, u, T=T, t_final=10.0)
        recs.append(SimpleNamespace(label=lab, input="step", T=T, response=r, reference=ref, errors={"mse": 1e-3},
                                    stable=True))
    from sdpkit.design._plots_fo import plot_fo_off_period

    fig = plot_fo_off_period(recs)
    check_layout(fig)
    lines = [ln for ln in fig.axes[0].get_lines() if not ln.get_label().startswith("_")]
    a, b, c = lines
    assert (a.get_color(), a.get_marker()) == (b.get_color(), b.get_marker()) != (c.get_color(), c.get_marker())
    assert a.get_linestyle() != b.get_linestyle()
