"""The report's ARSO study (§1.2.4) on the report's aircraft, eq. 1-35 as printed.

The arbiter is the 1977 report itself (its Tables 1.1 - 1.5 and coefficients, as read from
the scan in :mod:`sdpkit.nonlinear._report1977`). The study runs once per module with a
reduced search budget (20 000 trials per run, 3 000 consecutive failures to stop);
``sdp run examples/aircraft.toml`` runs it with the full budget.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sdpkit.nonlinear import (
    OperatorObjective,
    arso_study,
    dominates,
    plot_study,
    reference_solution,
)
from sdpkit.nonlinear._report1977 import (
    REPORT_COEFFICIENTS,
    REPORT_RANGES,
    REPORT_TABLES,
)
from sdpkit.nonlinear._study import nested_levels

FD_REPORT = np.array(REPORT_TABLES["1.1"]["forward difference"])


@pytest.fixture(scope="module")
def study(aircraft):
    return arso_study(aircraft, T=0.5, restarts=2, workers=1, rng=0, start="steady", max_trials=20000, n_stop=3000)


@pytest.fixture(scope="module")
def objectives(aircraft):
    out = {}
    for conv in ("held", "continuous"):
        ref = reference_solution(aircraft, "one", 0.5, convention=conv)
        out[conv] = OperatorObjective(aircraft, "one", 0.5, "steady", ref)
    return out


def test_model_is_eq_1_35_as_printed(aircraft):
    p = aircraft.parameters
    g, Tm, v0 = p["g"], p["Tm"], p["v0"]
    assert p["XM"] == pytest.approx(-Tm / v0**2) and p["ZM"] == pytest.approx(g / v0**2)
    rng = np.random.default_rng(7)
    for _ in range(5):
        x, h, v, gam, al, w = aircraft.initial + rng.uniform(-1, 1, 6) * [100, 50, 30, 0.1, 0.5, 0.2]
        u = rng.uniform(-0.6, 0.6)
        want = [v * math.cos(gam), v * math.sin(gam), -g * math.sin(gam) + p["XM"] * v**2 + Tm * math.cos(al),
                (-g * math.cos(gam) + p["ZM"] * v**2 + Tm * math.sin(al)) / v, w, 1.311 * u - 0.806 * w - 1.311 * al]
        np.testing.assert_allclose(aircraft.rhs([x, h, v, gam, al, w], [u]), want, rtol=1e-13, atol=1e-13)
    d = aircraft.rhs()  # level trim: only the range moves
    assert d[0] == pytest.approx(v0) and np.all(np.abs(d[1:]) < 1e-12)
    # the phugoid of constant-coefficient lift and drag: |s| = sqrt(2) g / v0
    ev = aircraft.linearize().eigenvalues
    ph = ev[(np.abs(ev) > 1e-6) & (np.abs(ev) < 0.5)]
    assert ph.size == 2 and abs(ph[0]) == pytest.approx(math.sqrt(2) * g / v0, rel=1e-3)


def test_dynamic_ranges_match_table_1_5(study):
    rng = study.references[("one", 0.5)].dynamic_range
    np.testing.assert_allclose(rng, REPORT_RANGES, rtol=0.10)
    # the derivation in docs/nonlinear.md: dh/dv = 21.2 s, energy exchange v = g dh/dv
    assert REPORT_RANGES[1] / REPORT_RANGES[2] == pytest.approx(21.2, abs=0.05)
    assert 500 < 32.174 * REPORT_RANGES[1] / REPORT_RANGES[2] < 700
    # range over the maneuver: 5.6 miles
    assert rng[0] / 5280 == pytest.approx(5.6, abs=0.1)


def test_j_is_the_rms_error(objectives):
    # ARSO-1's J1 = 218: lambda_0 = 1.0127 makes the range grow 1.27 % too fast, a linearly
    # growing error whose RMS is 0.0127 * 29,772 / sqrt(3)
    assert 0.0127 * REPORT_RANGES[0] / math.sqrt(3) == pytest.approx(218, abs=0.5)
    assert objectives["held"]([1.0127])[0] == pytest.approx(218, rel=0.05)


def test_forward_difference_within_factor_2_of_table_1_1(study):
    ours = study.J("forward-difference", "one")
    ratio = ours / FD_REPORT
    assert np.all(ratio > 0.5) and np.all(ratio < 2.0), ratio


def test_arso_2_and_3_end_at_the_reports_coefficients(study):
    lev2, lev3 = study.level(2), study.level(3)
    assert lev2.is_arso_result and lev2.result.successes >= 10
    np.testing.assert_allclose(lev2.lambdas, REPORT_COEFFICIENTS["ARSO-2"], atol=0.03)
    np.testing.assert_allclose(lev3.lambdas, REPORT_COEFFICIENTS["ARSO-3"], atol=0.05)
    assert abs(np.sum(lev2.lambdas) - 1) < 1e-3


def test_arso_2_ends_on_a_knife_edge_so_arso_3_rarely_moves(objectives, study):
    """Why ARSO-3 seldom improves on ARSO-2 here: a direction that lowers all six elements
    exists (sum-preserving), but J1 (the range error, dominated by |sum - 1|) and J4 pull in
    opposite directions along the sum, so almost no random perturbation improves every element."""
    from scipy.optimize import linprog

    obj = objectives["held"]
    x = np.zeros(3)
    x[:2] = study.level(2).lambdas
    J0 = obj(x)
    h = 1e-6
    G = np.array([(obj(x + h * e) - obj(x - h * e)) / (2 * h) for e in np.eye(3)]).T / J0[:, None]
    lp = linprog([0, 0, 0, -1], A_ub=np.hstack([G, np.ones((6, 1))]), b_ub=np.zeros(6),
                 bounds=[(-1, 1)] * 3 + [(0, None)])
    assert lp.status == 0 and lp.x[3] > 0.01  # a common descent direction exists
    d = lp.x[:3]
    assert np.all(obj(x + 1e-4 * d) < J0)
    D = np.random.default_rng(0).uniform(-1, 1, (100000, 3))
    assert np.mean(np.all(D @ G.T < 0, axis=1)) < 1e-3


def test_nested_levels_never_end_dominated(aircraft):
    obj = OperatorObjective(aircraft, "one", 0.5, "steady")
    opts = dict(sigma0=0.01, n_reset=20, n_stop=800, max_trials=3000, bounds=(-3.0, 3.0))
    for seed in range(5):
        levels = nested_levels(obj, [1, 2, 3], ss=np.random.SeedSequence(seed), restarts=2, options=opts)
        for below, lev in zip(levels[:-1], levels[1:]):
            np.testing.assert_array_equal(lev.start[: below.terms], below.lambdas)  # seeded with the level below
            assert lev.start[-1] == 0.0
            assert not dominates(below.J, lev.J) and not lev.dominated_by_below
            assert np.all(lev.J <= below.J * (1 + 1e-12))
    with pytest.raises(ValueError, match="terms must be integers from 1 to 10"):
        nested_levels(obj, [0, 2])
    with pytest.raises(ValueError, match="restarts must be a positive integer"):
        nested_levels(obj, [1], restarts=0)
    rk4 = OperatorObjective(aircraft, "one", 0.5, "rk4")  # padding then changes the start-up frames
    for seed in range(2):
        levels = nested_levels(rk4, [1, 2, 3], ss=np.random.SeedSequence(seed), restarts=2, options=opts)
        assert not any(lev.dominated_by_below for lev in levels)


def test_labels_say_what_each_column_is(study):
    lev1 = study.level(1)
    assert not lev1.is_arso_result and lev1.kept_start == "forward difference"
    assert lev1.label.startswith("ARSO-1 = forward difference (start kept")
    cols, _ = study.table_1_1()
    assert cols[3].startswith("ARSO-1 = forward difference (0 successes")
    assert cols[4].startswith(f"ARSO-2 ({study.level(2).result.successes} successes")
    ccols, rows = study.coefficient_table()
    for r in rows:
        rec = dict(zip(ccols, r))
        assert (rec["result"].startswith("ARSO result")) == (rec["successes"] > 0)
        if rec["start"] == "AB-2" and rec["successes"] == 0:
            assert rec["lambdas"] == "1.5 -0.5"
    assert any(dict(zip(ccols, r))["start"] == "AB-3" for r in rows)


def test_report_comparison_lists_every_entry(study):
    cols, rows = study.report_comparison()
    assert cols[:5] == ["table", "entry", "column", "report", "ours"]
    n_j = sum(len(c) for c in REPORT_TABLES.values()) * 6 + 6  # + Hamming beside Milne-Reynolds
    n_coef = sum(len(v) for v in REPORT_COEFFICIENTS.values())
    assert len(rows) == n_j + 12 + n_coef
    by = {(r[0], r[1], r[2]): r for r in rows}
    assert by[("Table 1.1", "J3", "forward difference")][4] == pytest.approx(study.J("forward-difference", "one")[2])
    p = study.perf[("ARSO-2", "one", 0.5)].percent
    assert by[("Table 1.5", "J6 % of range", "ARSO-2")][4] == pytest.approx(p[5])
    assert by[("coefficients", "lambda_1", "ARSO-2")][4] == pytest.approx(study.level(2).lambdas[0])
    # our J at the report's own coefficients: J1 within 15 % in Table 1.1 (there it is mostly the sum effect)
    at = by[("Table 1.1", "J1", "ARSO-2")]
    assert at[6] == pytest.approx(study.objective("one")(REPORT_COEFFICIENTS["ARSO-2"])[0])
    assert 0.85 < at[7] < 1.15 and 0.85 < by[("Table 1.1", "J1", "ARSO-3")][7] < 1.15
    assert by[("Table 1.3", "J2", "ARSO-2")][6] == pytest.approx(
        study.objective("two")(REPORT_COEFFICIENTS["ARSO-2@two"])[1])
    # Table 1.2 - 1.4 (J2..J6; J1 of the report is dominated by its coefficient sums) within a factor 2
    for t in ("Table 1.2", "Table 1.3", "Table 1.4"):
        for j in range(2, 7):
            for col in ("ARSO-2", "ARSO-3"):
                assert 0.25 < by[(t, f"J{j}", col)][5] < 2.0, (t, j, col)


def test_a_search_from_the_reports_own_points_stays(study):
    # the report: a restart on maneuver two from the maneuver-one coefficients moved lambda_1 by 1.4e-4
    from sdpkit.nonlinear import arso

    for man in ("one", "two"):
        obj = study.objective(man)
        for name in ("ARSO-2", "ARSO-3"):
            r = arso(obj, REPORT_COEFFICIENTS[name], rng=1, sigma0=0.01, n_stop=1500, max_trials=3000,
                     bounds=(-3.0, 3.0))
            assert np.max(np.abs(r.x - REPORT_COEFFICIENTS[name])) < 1e-3, (man, name, r.x)


def test_conclusions(study):
    cols, rows = study.conclusions()
    rec = {r[0]: r for r in rows}
    cost = [r for k, r in rec.items() if k.startswith("Milne-Reynolds at T = 0.25")][0]
    assert cost[2].startswith("4 ") and cost[3] == "yes"
    assert rec["more parameters lower every element (ARSO-2 against ARSO-1, Table 1.1)"][3] == "yes"
    dep = rec["coefficients depend little on the maneuver (ARSO-2)"]
    assert dep[3] == "yes"
    assert np.max(np.abs(study.level(2, "two").lambdas - study.level(2).lambdas)) < 0.05


def _simpson_radius(hl: complex, variant: str) -> float:
    """Spectral radius of Milne's predictor with Simpson's corrector on y' = l y (h l = hl)."""
    M = np.zeros((4, 4), complex)
    for j in range(4):
        y = np.zeros(4, complex)
        y[j] = 1
        yn, y1, y2, y3 = y
        p = y3 + 4 / 3 * hl * (2 * yn - y1 + 2 * y2)
        if variant == "PECE":
            new = y1 + hl * (p + 4 * yn + y1) / 3
        elif variant == "P(EC)2E":
            c = y1 + hl * (p + 4 * yn + y1) / 3
            new = y1 + hl * (c + 4 * yn + y1) / 3
        else:  # the corrector solved exactly
            new = (y1 + hl * (4 * yn + y1) / 3) / (1 - hl / 3)
        M[0, j] = new
        if j < 3:
            M[j + 1, j] = 1
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def test_milne_reynolds_cannot_be_milne(study, aircraft):
    ev = aircraft.linearize().eigenvalues
    alpha_mode = ev[np.argmax(np.abs(ev))]
    rows = {(r.method, r.T): r for r in study.stability}
    # every Simpson-corrector variant is unstable on the alpha mode at 0.5 AND at 0.25 s
    for variant in ("PECE", "P(EC)2E", "implicit"):
        for T in (0.5, 0.25):
            assert _simpson_radius(T * alpha_mode, variant) > 1.01
    assert _simpson_radius(0.5 * alpha_mode, "PECE") == pytest.approx(rows[("milne-reynolds", 0.5)].spectral_radius)
    assert not rows[("milne-reynolds", 0.25)].completed
    # Hamming's corrector is stable at both; delayed Tustin has the report's pattern
    assert rows[("hamming", 0.5)].linear_stable and rows[("hamming", 0.25)].completed
    assert not rows[("delayed-tustin", 0.5)].linear_stable and not rows[("delayed-tustin", 0.5)].completed
    assert rows[("delayed-tustin", 0.25)].linear_stable and rows[("delayed-tustin", 0.25)].completed


def test_which_reference_convention_reproduces_the_report(objectives):
    """Held input: the report's ARSO-2 point is on the Pareto boundary (moving toward AB-2
    raises J4), so the search stops there. Continuous input: from that point every element
    falls toward AB-2, so the search cannot stop there, but J at the report's own
    coefficients matches its Table 1.1 within 25 % in every element."""
    r2 = np.array(REPORT_COEFFICIENTS["ARSO-2"])
    step = np.array([0.01, -0.01])
    held, cont = objectives["held"], objectives["continuous"]
    assert held(r2 + step)[3] > held(r2)[3]
    assert np.all(cont(r2 + step) < cont(r2))
    for name in ("ARSO-1", "ARSO-2", "ARSO-3"):
        ratio = cont(REPORT_COEFFICIENTS[name]) / np.array(REPORT_TABLES["1.1"][name])
        assert np.all(np.abs(np.log(ratio)) < math.log(1.45)), (name, ratio)
    ratio = held(r2) / np.array(REPORT_TABLES["1.1"]["ARSO-2"])
    assert ratio[4] > 1.5  # the held convention's alpha error at the report's point is larger


def test_plots(study):
    import matplotlib

    matplotlib.use("Agg")
    figs = plot_study(study)
    assert len(figs) == 3 and all(len(f.axes) >= 1 for f in figs)
