"""FO on harder systems (the seventh-order autopilot, random systems up to order 10,
integrators), its options and constraints, bad input, and its place in the registry,
sweeps, the CLI and project files."""

import json
import math

import numpy as np
import pytest

import sdpkit as sd
from sdpkit.design import FOResult, fo, frequency_error, frequency_grid

# spec SDP.md, "Seventh-order autopilot" (Figs. 1-11, 1-12)
AP_NUM = [11832.9, 17970.9, 11923.2, 3719.74, 358.72, 32.0]
AP_DEN = [4351.82, 19049.1, 23363.8, 10433.1, 2461.6, 340.468, 26.4889, 1.0]
AP_T = 0.15708


@pytest.fixture(scope="module")
def autopilot():
    return sd.tf(AP_NUM, AP_DEN, ascending=True, name="autopilot")


@pytest.fixture(scope="module")
def lag():
    return sd.tf([1.0], [1.0, 1.0])


def _check_design(res: FOResult, system, strict: bool = True):
    assert isinstance(res, FOResult)
    assert np.all(np.isfinite(res.params)) and math.isfinite(res.cost)
    assert np.all(np.isfinite(res.num)) and np.all(np.isfinite(res.den)) and res.den[0] == 1.0
    assert res.cascade.feasible(res.params)
    free = res.poles[np.abs(res.poles - 1) > 1e-9]
    if not res.exact_poles:
        assert np.all(np.abs(free) <= res.radius + 1e-9)
    assert res.converged, res.message
    if strict:
        E_zero = float(np.sum(res.weights * np.abs(system.freqresp(res.grid)) ** 2))
        assert res.gradient_norm <= 1e-2 * res.cost + 1e-9 * E_zero
    assert res.cost == pytest.approx(frequency_error(res, system), rel=1e-9)
    y = res.model.simulate(sd.step(), 20 * res.T).y
    assert np.all(np.isfinite(y))


def test_seventh_order_autopilot(autopilot):
    res = fo(autopilot, AP_T, 7, 7, 4)
    _check_design(res, autopilot)
    # two pole pairs held by radius and angle; at the optimum one pair may sit on the real
    # axis (angle 0 or pi: a double real pole), as the best autopilot fit found does
    assert res.cascade.n_complex_poles == 4 and res.cascade.names.count("rho1") == 1
    assert int(np.sum(np.abs(res.poles.imag) > 1e-9)) in (2, 4)
    assert res.radius == pytest.approx(math.exp(AP_T * max(autopilot.poles.real)))
    # far better than the mappings on the frequency error
    for m in ("tustin", "zoh", "matched"):
        assert res.cost < 0.1 * frequency_error(sd.discretize(autopilot, AP_T, m), autopilot, res.grid)
    assert res.model.dc_gain() == pytest.approx(autopilot.dc_gain(), rel=1e-9)
    # the poles mapped exactly (eq. 1-5): only the zeros are fitted
    ex = fo(autopilot, AP_T, 7, 7, exact_poles=True, starts=2, hops=0, max_starts=2)
    _check_design(ex, autopilot)
    assert np.allclose(np.sort_complex(ex.poles), np.sort_complex(np.exp(autopilot.poles * AP_T)), atol=1e-12)
    assert ex.cost > res.cost


def _random_system(rng, n):
    poles = []
    while len(poles) < n:
        if n - len(poles) >= 2 and rng.random() < 0.5:
            a, b = -rng.uniform(0.3, 4), rng.uniform(0.3, 5)
            poles += [complex(a, b), complex(a, -b)]
        else:
            poles.append(-rng.uniform(0.2, 6))
    zeros = list(-rng.uniform(0.5, 6, size=rng.integers(0, n)))
    return sd.zpk(zeros, poles, float(np.prod(np.abs(poles)) / max(np.prod(np.abs(zeros)), 1e-9)))


@pytest.mark.parametrize("n, T", [(3, 0.2), (6, 0.2), (8, 0.2), (8, 0.8), (10, 0.8)])
def test_random_systems_up_to_order_ten(n, T):
    """Full-order models of random stable systems. At order 10 the fit is nearly exact
    (E ~ 1e-7 of sum |H|^2) and nearly singular: the optimizers stop on their own tests
    (no further progress) before the relative first-order test, so that one is checked
    below order 10 only."""
    rng = np.random.default_rng(100 + n)
    s = _random_system(rng, n)
    res = fo(s, T, n, n, starts=3, hops=2, max_starts=5, seed=1)
    _check_design(res, s, strict=n < 10)
    assert res.cost < frequency_error(sd.discretize(s, T, "tustin"), s, res.grid)


def test_integrator_keeps_a_pole_at_one_and_matches_the_velocity_constant():
    s = sd.tf([3.0], [1.0, 2.0, 0.0])          # 3/(s(s+2)): lim s H(s) = 1.5
    T = 0.25
    res = fo(s, T, 2, 2, grid="0.2:8:25")
    _check_design(res, s)
    assert np.sum(np.abs(res.poles - 1) < 1e-12) == 1
    assert "velocity" in res.steady_state
    z = 1 + 1e-7
    Hd = res.model.gain * np.prod(z - res.zeros) / np.prod(z - res.poles)
    assert ((z - 1) / T * Hd).real == pytest.approx(1.5, rel=1e-5)
    # so the step response (a ramp at the output) keeps the exact slope: the error settles
    ref = sd.reference(s, sd.step(), T=T, t_final=40.0)
    e = res.model.simulate(sd.step(), 40.0).y - ref.y
    assert abs(e[-1] - e[-40]) < 1e-6 * abs(ref.y[-1])
    with pytest.raises(ValueError, match="infinite"):
        fo(s, T, 2, 2, grid=[0.0, 1.0, 2.0])


def test_min_phase_and_weights(lag):
    T = math.pi / 10
    free = fo(lag, T, 2, 2, pole_radius=0.9, grid="0.35:7:20")
    assert np.max(np.abs(free.zeros)) > 1                       # the report's zeros: one outside
    mp = fo(lag, T, 2, 2, pole_radius=0.9, grid="0.35:7:20", min_phase=True)
    _check_design(mp, lag)
    assert np.all(np.abs(mp.zeros) <= 1 + 1e-9)
    assert mp.cost >= free.cost
    rel = fo(lag, T, 2, 2, pole_radius=0.9, grid="0.35:7:20", weights="relative")
    assert np.allclose(rel.weights, 1 + rel.grid**2)
    w = np.linspace(1.0, 2.0, 20)
    res = fo(lag, T, 1, 1, grid="0.35:7:20", weights=w)
    assert res.cost == pytest.approx(frequency_error(res.model, lag, "0.35:7:20", w))


def test_frequency_grids():
    assert np.allclose(frequency_grid("0.35:7:20"), 0.35 * np.arange(1, 21))
    assert np.allclose(frequency_grid("log:0.1:10:3"), [0.1, 1.0, 10.0])
    assert np.allclose(frequency_grid("1, 2 3"), [1, 2, 3])
    assert np.allclose(frequency_grid([0.5, 1.5]), [0.5, 1.5])
    assert np.allclose(frequency_grid(None, math.pi / 10), 0.35 * np.arange(1, 21))   # the report's, by default
    assert frequency_grid("0:10:5", math.pi / 10)[-1] == 10.0                          # Nyquist itself is allowed
    for bad, match in [("", "empty"), ([], "empty"), ("1:2", "start:stop:count"), ("2:1:5", "below start"),
                       ("log:0:1:5", "start > 0"), ("0.5:7:0", "count"), ("a:b:3", "not a number"),
                       ([1.0, -1.0], ">= 0"), ([1.0, 1.0], "repeated")]:
        with pytest.raises(ValueError, match=match):
            frequency_grid(bad)
    with pytest.raises(ValueError, match="above the Nyquist frequency"):
        frequency_grid("0.35:11:20", math.pi / 10)


@pytest.mark.parametrize("args, kw, match", [
    ((2, 2, 4), {}, "complex_poles"),                       # more complex poles than poles
    ((3, 3, 1), {}, "even"),                                # odd NCP
    ((2, 2), {"pole_radius": 0.0}, "pole_radius"),
    ((2, 2), {"pole_radius": 1.2}, "pole_radius"),
    ((2, 2), {"pole_radius": -0.5}, "pole_radius"),
    ((2, 2), {"grid": ""}, "empty"),
    ((2, 2), {"grid": []}, "empty"),
    ((2, 2), {"grid": "0.35:12:20"}, "Nyquist"),
    ((-1, 2), {}, "zeros"),
    ((2, 2.5), {}, "poles"),
    ((2, 2), {"optimizer": "newton"}, "optimizer"),
    ((2, 2), {"weights": [1.0, 2.0]}, "weights"),
    ((2, 2), {"starts": 0}, "starts"),
    ((6, 6), {"grid": "1:2:2"}, "free parameters"),
])
def test_bad_input_is_rejected_clearly(lag, args, kw, match):
    with pytest.raises(ValueError, match=match):
        fo(lag, math.pi / 10, *args, **kw)


def test_bad_period_and_systems(lag):
    for T in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="sampling period"):
            fo(lag, T)
    with pytest.warns(UserWarning):
        unstable = sd.tf([1.0], [1.0, -1.0])
    with pytest.raises(ValueError, match="stable"):
        fo(unstable, 0.1)
    with pytest.raises(ValueError, match="SISO"):
        fo(sd.ss(np.eye(2) * -1, np.eye(2), np.eye(2)), 0.1)
    with pytest.raises(ValueError, match="exact poles"):
        fo(lag, 0.1, 1, 0, exact_poles=True)


def test_result_is_frozen_and_plain(lag):
    res = fo(lag, math.pi / 10, 1, 1)
    with pytest.raises(Exception):
        res.cost = 0.0
    with pytest.raises(ValueError):
        res.params[0] = 1.0
    d = res.as_dict()
    assert set(d) >= {"num", "den", "gain", "cost", "poles", "zeros"}
    assert d["gain"] == res.model.gain == res.num[0]
    assert len(res.history) >= 2 and res.history[-1] == pytest.approx(res.cost, rel=1e-9)
    assert res.history[0] >= res.history[-1]
    sc = res.model.to_scipy()
    assert sc.dt == pytest.approx(math.pi / 10)


def test_registry_and_sweep(lag):
    T = math.pi / 10
    m = sd.get_method("fo")
    assert m.family == "design" and {o.name for o in m.options} >= {
        "zeros", "poles", "complex_poles", "pole_radius", "exact_poles", "grid", "seed"}
    model = sd.discretize(lag, T, "fo", zeros=2, poles=2, pole_radius=0.9, grid="0.35:7:20")
    direct = fo(lag, T, 2, 2, pole_radius=0.9, grid="0.35:7:20")
    assert np.allclose(model.num, direct.num) and np.allclose(model.den, direct.den)
    assert model.method == "fo" and model.info["cost"] == pytest.approx(direct.cost)
    with pytest.raises(ValueError, match="pole_radius"):
        sd.discretize(lag, T, "fo", pole_radius=2.0)
    with pytest.raises(ValueError, match="Nyquist"):
        sd.discretize(lag, T, "fo", grid="1:20:5")
    res = sd.sweep(lag, ["tustin", {"method": "fo", "label": "fo-2", "zeros": 2, "poles": 2}],
                   [0.1, T], [sd.step(), sd.sine(1.0, 1.0)], t_final=6.0)
    vals = res.table(res.input_labels[1])
    assert np.all(np.isfinite(vals))
    assert all(r.stable for r in res.records)


def test_cli_json():
    from typer.testing import CliRunner

    from sdpkit.cli import app

    runner = CliRunner()
    out = runner.invoke(app, ["design", "fo", "--num", "1", "--den", "1 1", "--T", "0.3141592653589793",
                              "--zeros", "2", "--poles", "2", "--pole-radius", "0.9", "--grid", "0.35:7:20", "--json"])
    assert out.exit_code == 0, out.output
    d = json.loads(out.stdout)
    assert set(d) >= {"num", "den", "gain", "cost", "poles", "zeros"}
    assert d["den"][0] == 1.0 and len(d["num"]) == len(d["den"]) == 3
    # num/den descending in z: K (1 + a1 z^-1 + a2 z^-2) -> [K, K a1, K a2]
    assert d["num"][1] / d["num"][0] == pytest.approx(2.78393, rel=5e-3)
    assert d["gain"] == pytest.approx(0.114034, rel=5e-3)
    assert sorted(p["re"] for p in d["poles"]) == pytest.approx([-0.9, 0.728308], rel=5e-3)
    bad = runner.invoke(app, ["design", "fo", "--num", "1", "--den", "1 1", "--T", "0.3141592653589793",
                              "--grid", "0.35:17:20"])
    assert bad.exit_code == 2 and "Nyquist" in bad.output
    both = runner.invoke(app, ["design", "fo", "--num", "1", "--den", "1 1", "--T", "0.1", "--exact-poles",
                               "--pole-radius", "0.9"])
    assert both.exit_code == 2
    ex = runner.invoke(app, ["design", "fo", "--num", "1", "--den", "1 1", "--T", "0.1", "--exact-poles", "--json"])
    assert ex.exit_code == 0 and json.loads(ex.stdout)["poles"][0]["re"] == pytest.approx(math.exp(-0.1))


PROJECT = """
title = "FO test"
[system]
num = [1.0]
den = [1.0, 1.0]

[design.fo]
T = 0.3141592653589793
grid = "0.35:7:20"
compare = ["tustin"]
inputs = [ { kind = "step" } ]
t_final = 5.0
run_at = [0.1]

[[design.fo.cases]]
label = "1-7"
zeros = 1
poles = 1

[[design.fo.cases]]
label = "1-10"
zeros = 2
poles = 2
pole_radius = 0.9
"""


def test_project_section(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from sdpkit.project import ProjectError, project_sections, run_project

    p = tmp_path / "fo.toml"
    p.write_text(PROJECT)
    title, secs = project_sections(p)
    sec = next(s for s in secs if s.key == "design.fo")
    designs = sec.tables[0]
    assert designs.export == "fo_designs"
    rows = {r[0]: r for r in designs.rows}
    assert rows["1-10"][5] == pytest.approx(0.114034, rel=5e-3)        # K of eq. 1-10
    assert "2.78" in rows["1-10"][6]
    assert sec.data["frequency_error"]["1-10"] < sec.data["frequency_error"]["tustin"]
    assert any(f.name == "fo_off_period_0" for f in sec.figures)
    assert {r["method"] for r in sec.records} >= {"1-7", "1-10", "tustin"}
    files = run_project(p, tmp_path / "out")
    assert "fo_designs.csv" in files and "fo_bode.png" in files and "report.html" in files
    bad = tmp_path / "bad.toml"
    bad.write_text(PROJECT.replace("run_at = [0.1]", "run_at = [0.1]\ngrdi = 3"))
    with pytest.raises(ProjectError, match="grdi"):
        project_sections(bad)
    bad.write_text(PROJECT.replace("[design.fo]", "[design.fx]"))
    with pytest.raises(ProjectError, match="fx"):
        project_sections(bad)


def test_compiled_optimizer_is_the_default_and_no_worse(autopilot):
    """The default ``"lbfgsbjit"`` (compiled projected L-BFGS search, scipy L-BFGS-B polish)
    reaches the autopilot optimum of the ``"lbfgsb"`` design, or a lower one."""
    new = fo(autopilot, AP_T, 7, 7, 4)
    old = fo(autopilot, AP_T, 7, 7, 4, optimizer="lbfgsb")
    assert new.optimizer == "lbfgsbjit" and old.optimizer == "lbfgsb"
    assert new.converged and new.evaluations > 1000
    assert new.cost <= old.cost * (1 + 1e-9)
    assert fo(autopilot, AP_T, 7, 7, 4, optimizer="lbfgsb-jit", starts=2, hops=0, max_starts=2).optimizer == "lbfgsbjit"


def test_compiled_optimizer_on_python_objectives():
    """Without a compiled form the same projected L-BFGS runs in Python (bounds active at
    the optimum), with the OptimizeResult of the other methods."""
    from sdpkit.design.optimizers import OPTIMIZERS, minimize

    assert "lbfgsbjit" in OPTIMIZERS

    def rosen(x):
        a, b = x[1] - x[0] ** 2, 1.0 - x[0]
        return 100 * a * a + b * b, np.array([-400 * a * x[0] - 2 * b, 200 * a])

    bounds = [(-2.0, 0.8), (None, None)]
    r = minimize(rosen, [-1.2, 1.0], bounds, "lbfgsb-jit", gtol=1e-12, ftol=1e-15)
    ref = minimize(rosen, [-1.2, 1.0], bounds, "lbfgsb", gtol=1e-12, ftol=1e-15)
    assert r.method == "lbfgsbjit" and r.converged and r.seconds >= 0
    assert r.fun == pytest.approx(0.04, abs=1e-9) and r.fun <= ref.fun + 1e-9
    assert r.x == pytest.approx([0.8, 0.64], abs=1e-6)
    assert len(r.history) == r.nit + 1 and r.history[-1] == r.fun and r.nfev >= r.nit
    # the pole-only objective of search="projected" has no compiled form
    lag = sd.tf([1.0], [1.0, 1.0])
    p = fo(lag, math.pi / 10, 2, 2, pole_radius=0.9, grid="0.35:7:20", search="projected")
    assert p.converged and p.cost == pytest.approx(4.63337606e-04, rel=1e-6)
