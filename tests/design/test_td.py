"""Time-domain optimal discrete models (report Part I 1.1.2): min-max, L1, L2 designs.

Reference systems: the spec's (SDP.md, "Reference data from the dialogs (checked)")
fourth-order system (T = 0.05 s, 0..10 s) and seventh-order autopilot (T = 0.15708 s,
0..15.708 s), coefficients in ascending powers of s as the report lists them.
"""

import importlib
import json
import math
import warnings

import numpy as np
import pytest
import scipy.signal as sig
import typer
from typer.testing import CliRunner

import sdpkit as sd
from sdpkit._stepping import SimState
from sdpkit.design._td_solve import criterion_value, epigraph_nlp, solve_linear
from sdpkit.design._td_report import cross_table, ranking_table
from sdpkit.design.td import evaluate_model, ranking, td, td_model

tdmod = importlib.import_module("sdpkit.design.td")  # the module (sdpkit.design.td is the function)

AUTOPILOT = sd.tf([11832.9, 17970.9, 11923.2, 3719.74, 358.72, 32.0],
                  [4351.82, 19049.1, 23363.8, 10433.1, 2461.6, 340.468, 26.4889, 1.0], ascending=True)
FOURTH = sd.tf([2.5, 5.5, 1.0], [2.5, 5.0, 9.5, 5.0, 1.0], ascending=True)
CASES = {"fourth": (FOURTH, 0.05, 10.0), "autopilot": (AUTOPILOT, 0.15708, 15.708)}
LAG = sd.tf([1.0], [1.0, 1.0])  # the FO example, T = pi/10


def _max_error(model, system, signal, t_final):
    """Max error of the model's z-form response: the transfer function from rest (a zero
    model state; a multistep self-start would read the input inside the first steps)."""
    ref = sd.reference(system, signal, T=model.T, t_final=t_final)
    y = model.simulate(signal, t_final, state=SimState.of(model)).y
    return float(np.max(np.abs(y - ref.y))) if np.all(np.isfinite(y)) else math.inf, float(np.ptp(ref.y))


def _registry_models(system, T):
    """Every registry method that builds at T (td itself left out), and the FO design."""
    out = {}
    for m in sd.methods():
        if m.name == "td":
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                out[m.name] = sd.discretize(system, T, m.name)
        except ValueError:
            continue
    if "fo" not in out:  # the FO design, if the registry does not hold it yet
        from sdpkit.design.fo import fo

        out["fo"] = fo(system, T, starts=2).model
    return out


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    system, T, tf = CASES[request.param]
    return request.param, system, T, tf, _registry_models(system, T)


# ---- verified optimality -----------------------------------------------------------------
def test_minmax_no_worse_than_any_registry_method(case):
    """Independent evaluation (simulate vs sdpkit.reference) on the design input (step):
    the min-max design's max error <= every registry method's (tustin, zoh, matched, sage,
    fo, ...), up to rounding (1e-11 of the response range; the design is exact here)."""
    name, system, T, tf, others = case
    assert {"tustin", "zoh", "matched", "sage", "fo"} <= set(others)
    design = td(system, T, inputs=["step"], criterion="minmax", t_final=tf)
    mine, rng = _max_error(design.model, system, sd.step(), tf)
    assert mine == pytest.approx(design.max_error, rel=1e-12, abs=1e-15)
    for m, model in others.items():
        theirs, _ = _max_error(model, system, sd.step(), tf)
        assert mine <= theirs + 1e-11 * rng, (name, m, mine, theirs)
    assert mine < 1e-10 * rng  # NZ = NP = n with mapped poles holds the step response exactly


def test_minmax_sine_beats_every_sampled_input_method(case):
    """On a sine (not exactly representable) the min-max design beats every method fed
    the same samples (z-form models); Runge-Kutta models, which read the input inside the
    step, are left out of the claim."""
    name, system, T, tf, others = case
    s = sd.sine(1.0, 1.0)
    design = td(system, T, inputs=[s], exact_poles=True, t_final=tf)
    mine, _ = _max_error(design.model, system, s, tf)
    assert mine == pytest.approx(design.prototypes[0].errors[s.label]["max_error"], rel=1e-12)
    assert mine > 1e-8  # a real optimum, not an exact fit
    for m, model in others.items():
        if model.stages:
            continue
        theirs, _ = _max_error(model, system, s, tf)
        assert mine <= theirs * (1 + 1e-9), (name, m, mine, theirs)


def test_lp_matches_general_nonlinear_solver():
    """The LP optimum equals SLSQP's on the epigraph form (eqs. 1-16, 1-17) of the same
    problem, built here independently (scipy.signal.lfilter regressors)."""
    T, tf = 0.05, 10.0
    s = sd.sine(1.0, 1.0)
    d = td_model(FOURTH, T, inputs=[s], criterion="minmax", exact_poles=True, t_final=tf, normalize=False)
    assert d.linear and d.solver.startswith("highs-lp")
    ref = sd.reference(FOURTH, s, T=T, t_final=tf)
    den = np.real(np.poly(np.exp(np.asarray(FOURTH.poles) * T)))        # mapped poles, ascending z^-1
    n = len(den) - 1
    basis = [np.real(np.poly(np.ones(i))) if i else np.array([1.0]) for i in range(n + 1)]  # (1 - x)^i
    P = np.column_stack([sig.lfilter(b, den, ref.u) for b in basis])
    M = np.zeros((n + 1, n + 1))
    for i, b in enumerate(basis):
        M[:len(b), i] = b
    g = np.ones(n + 1) @ M
    eq = (g, FOURTH.dc_gain() * float(np.sum(den)))
    lp = solve_linear(P, ref.y, "minmax", eq)
    nl = epigraph_nlp(P, ref.y, eq, maxiter=1000)
    assert d.objective == pytest.approx(lp.value, rel=1e-6)
    assert lp.value <= nl.value * (1 + 1e-9)
    assert nl.value == pytest.approx(lp.value, rel=1e-4)
    # and on random problems, for min-max, L1 and L2
    rng = np.random.default_rng(7)
    A = rng.standard_normal((80, 4))
    r = rng.standard_normal(80)
    e1 = (np.ones(4), 0.5)
    mm = solve_linear(A, r, "minmax", e1)
    assert mm.value == pytest.approx(epigraph_nlp(A, r, e1).value, rel=1e-6)
    assert mm.theta.sum() == pytest.approx(0.5, abs=1e-10)
    l1 = solve_linear(A, r, "l1")
    from scipy.optimize import minimize

    # L1 as a general NLP: min sum t  s.t.  t -+ (A x - r) >= 0 (SLSQP, no linearity used)
    k, p = A.shape
    x0 = np.concatenate([np.zeros(p), np.abs(r) + 1.0])
    cons = {"type": "ineq", "fun": lambda x: np.concatenate([x[p:] - (A @ x[:p] - r), x[p:] + (A @ x[:p] - r)])}
    l1_ref = minimize(lambda x: np.sum(x[p:]), x0, constraints=[cons], method="SLSQP",
                      options={"maxiter": 2000, "ftol": 1e-13}).fun
    assert l1.value <= l1_ref * (1 + 1e-9)
    assert l1.value == pytest.approx(l1_ref, rel=1e-6)
    l2 = solve_linear(A, r, "l2")
    assert l2.value == pytest.approx(criterion_value(A @ np.linalg.lstsq(A, r, rcond=None)[0] - r, "l2"), rel=1e-12)


# ---- criteria and input classes ----------------------------------------------------------------
def test_prototypes_best_on_own_class_and_each_criterion_best_on_its_index():
    T, tf = 0.05, 10.0
    user = sd.sampled(np.linspace(0, tf, 41), np.sin(np.linspace(0, tf, 41)) ** 2)
    classes = [sd.step(), sd.ramp(), sd.sine(1.0, 1.0), sd.sine(1.0, 3.0), user]
    res = {c: td(FOURTH, T, inputs=classes, criterion=c, exact_poles=True, t_final=tf, combined=True)
           for c in ("minmax", "l1", "l2")}
    key = {"minmax": "max", "l1": "l1", "l2": "l2"}
    atol = {"max": 1e-9, "l1": 1e-7, "l2": 1e-8}   # rounding (step and ramp are fitted exactly)
    for c, r in res.items():
        X = r.cross(key[c])
        assert X.shape == (len(classes) + 1, len(classes))
        for i in range(len(classes)):           # a prototype is optimal on its own class
            assert np.all(X[i, i] <= X[:, i] * (1 + 1e-7) + atol[key[c]]), (c, i, X[:, i])
        assert r.weighted is not None and r.design is r.weighted
        assert r.choose().label in [d.label for d in r.designs]
        assert cross_table(r, key[c]).columns[0] == "design"
    for j, s in enumerate(classes):             # each criterion wins its own index
        for c in res:
            assert res[c].prototypes[j].errors[s.label][key[c]] <= min(
                res[o].prototypes[j].errors[s.label][key[c]] for o in res) * (1 + 1e-6) + atol[key[c]]


def test_weighted_design_and_weights():
    r1 = td(FOURTH, 0.05, inputs=["step", "ramp"], exact_poles=True, t_final=10.0, weights=[1.0, 0.0])
    r2 = td(FOURTH, 0.05, inputs=["step"], exact_poles=True, t_final=10.0)
    # a zero weight leaves the step alone: the weighted model is the step prototype
    np.testing.assert_allclose(r1.weighted.num, r2.prototypes[0].num, rtol=1e-6, atol=1e-12)
    with pytest.raises(ValueError, match="weights"):
        td(FOURTH, 0.05, inputs=["step", "ramp"], weights=[1.0])


# ---- sage-ls (the least-squares reading of Sage) is the same code path ----------------------------
def test_sage_runs_through_td_l2(monkeypatch):
    calls = []
    real = tdmod.td_model

    def spy(*a, **k):
        calls.append(k)
        return real(*a, **k)

    monkeypatch.setattr(tdmod, "td_model", spy)
    d = sd.discretize(FOURTH, 0.05, "sage-ls", t_final=10.0)
    assert len(calls) == 1 and calls[0]["criterion"] == "l2" and calls[0]["exact_poles"] is True
    assert [s.kind for s in calls[0]["inputs"]] == ["step", "ramp"]
    monkeypatch.undo()
    t = td_model(FOURTH, 0.05, 4, 4, inputs=["step", "ramp"], criterion="l2", exact_poles=True, t_final=10.0)
    np.testing.assert_allclose(d.num, t.num, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(d.den, t.den, rtol=1e-12)
    assert d.method == "sage-ls" and d.dc_gain() == pytest.approx(FOURTH.dc_gain(), rel=1e-9)
    assert set(d.info) >= {"horizon", "residual", "dc_matched"}
    # the least-squares reading ranks below Tustin on the step (MSE), the td design below both
    res = sd.sweep(FOURTH, ["tustin", "sage-ls", "td"], [0.05], [sd.step()], t_final=10.0)
    assert res.value("td", 0.05) <= res.value("sage-ls", 0.05) < res.value("tustin", 0.05)


# ---- stability and constraints -------------------------------------------------------------------
@pytest.mark.parametrize("criterion", ["minmax", "l1", "l2"])
def test_poles_never_outside_the_constraint(criterion):
    T = math.pi / 10
    for system, nz, npl, r, inp in [(LAG, 2, 2, 0.9, "step"), (LAG, 1, 2, 0.999, "ramp"),
                                    (FOURTH, 4, 4, 0.95, "sine")]:
        res = td(system, T if system is LAG else 0.05, nz, npl, inputs=[inp], criterion=criterion, pole_radius=r,
                 t_final=10.0, max_iter=60)
        d = res.design
        assert not d.linear
        assert np.max(np.abs(d.poles)) <= r * (1 + 1e-9)
        assert d.objective <= d.start_objective * (1 + 1e-12)   # started from the linear solution
    # extra poles beyond the mapped ones stay in the circle too
    res = td(FOURTH, 0.05, 4, 5, exact_poles=True, pole_radius=0.5, inputs=["sine"], t_final=10.0, max_iter=40)
    fixed = np.exp(np.asarray(FOURTH.poles) * 0.05)
    extra = [p for p in res.design.poles if np.min(np.abs(fixed - p)) > 1e-9]
    assert len(extra) == 1 and abs(extra[0]) <= 0.5 * (1 + 1e-9)


def test_constraints_that_cannot_be_met_say_so():
    with pytest.warns(UserWarning, match="unstable"):
        unstable = sd.tf([1.0], [1.0, -0.5])
    with pytest.raises(ValueError, match="cannot be met"):
        td(unstable, 0.1, t_final=2.0)
    ok = td(unstable, 0.1, exact_poles=True, t_final=2.0)           # mapped poles are the constraint
    assert ok.design.poles[0].real == pytest.approx(math.exp(0.05), rel=1e-12)
    stable = td(unstable, 0.1, pole_radius=1.0, t_final=2.0)         # forced stable
    assert np.max(np.abs(stable.design.poles)) <= 1.0 + 1e-12
    with pytest.raises(ValueError, match="poles \\(NP\\)"):
        td(FOURTH, 0.05, 4, 3, exact_poles=True)
    with pytest.raises(ValueError, match="pole_radius"):
        td(FOURTH, 0.05, pole_radius=1.5)


def test_gain_rule_dc_and_integrator():
    d = td(FOURTH, 0.05, inputs=["sine"], exact_poles=True, t_final=10.0).model
    assert d.dc_gain() == pytest.approx(FOURTH.dc_gain(), rel=1e-9)
    free = td(FOURTH, 0.05, inputs=["sine"], exact_poles=True, t_final=10.0, gain_rule=False).design
    assert free.max_error <= td(FOURTH, 0.05, inputs=["sine"], exact_poles=True, t_final=10.0).max_error * (1 + 1e-9)
    integ = sd.tf([2.0], [1.0, 1.0, 0.0])                           # 2/(s(s+1)): velocity constant 2
    T = 0.1
    r = td(integ, T, inputs=["step"], exact_poles=True, t_final=5.0)
    m = r.model
    assert np.min(np.abs(m.poles - 1.0)) < 1e-12
    z = 1.0 + 1e-6
    h = m.gain * np.prod(z - m.zeros) / np.prod(z - m.poles)
    assert (z - 1) / T * h == pytest.approx(2.0, rel=1e-4)


# ---- validation -----------------------------------------------------------------------------------
def test_arguments_are_checked():
    with pytest.raises(ValueError, match="criterion"):
        td(FOURTH, 0.05, criterion="l3")
    with pytest.raises(ValueError, match="input class"):
        td(FOURTH, 0.05, inputs=["impulse"])
    with pytest.raises(ValueError, match="inputs is empty"):
        td(FOURTH, 0.05, inputs=[])
    with pytest.raises(ValueError, match="t_final"):
        td(FOURTH, 0.05, t_final=0.01)
    with pytest.raises(ValueError, match="zeros"):
        td(FOURTH, 0.05, zeros=-1)
    with pytest.raises(ValueError, match="sampling period"):
        td(FOURTH, -1.0)
    with pytest.raises(ValueError, match="exact_poles"):
        td(FOURTH, 0.05, exact_poles="yes")
    with pytest.raises(ValueError, match="max_iter"):
        td(FOURTH, 0.05, max_iter=0)


# ---- registry, CLI, project, report, ranking --------------------------------------------------------
def test_registry_td_in_sweep_and_options():
    m = sd.get_method("td")
    assert m.family == "optimal"
    res = sd.sweep(FOURTH, ["tustin", {"method": "td", "label": "td-sine", "input": "sine"}], [0.05, 0.1],
                   [sd.sine(1.0, 1.0)], indices=("max",), t_final=10.0)
    for T in (0.05, 0.1):
        assert res.value("td-sine", T) < res.value("tustin", T)
    d = sd.discretize(FOURTH, 0.05, "td", criterion="l1", input="ramp", t_final=10.0)
    assert d.info["criterion"] == "l1" and d.info["inputs"] == ["ramp"]
    with pytest.raises(ValueError, match="criterion"):
        sd.discretize(FOURTH, 0.05, "td", criterion="bad")


def test_cli_json():
    from sdpkit.design._td_cli import register_td

    app = typer.Typer()
    design_app = typer.Typer()
    app.add_typer(design_app, name="design")
    register_td(design_app)
    run = CliRunner()
    args = ["design", "td", "--num", "2.5 5.5 1", "--den", "2.5 5 9.5 5 1", "--ascending", "--T", "0.05",
            "--zeros", "4", "--poles", "4", "--exact-poles", "--input", "sine", "--amplitude", "1", "--frequency", "1",
            "--criterion", "minmax", "--t-final", "10", "--json"]
    r = run.invoke(app, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert set(out) == {"num", "den", "gain", "max", "l1", "l2", "coefficient_order"}  # sdpkit.scoring's names
    ref = td(FOURTH, 0.05, 4, 4, inputs=[sd.sine(1, 1)], exact_poles=True, t_final=10.0)
    np.testing.assert_allclose(out["num"], ref.num, rtol=1e-9, atol=1e-15)
    assert out["max"] == pytest.approx(ref.max_error, rel=1e-9)
    r = run.invoke(app, args[:-1])                       # table output
    assert r.exit_code == 0 and "max error" in r.output
    r = run.invoke(app, ["design", "td", "--num", "1", "--den", "1 1", "--T", "0.1", "--pole-radius", "2"])
    assert r.exit_code == 2 and "pole_radius" in r.output
    from sdpkit.cli import app as sdp_app

    if "td" in [c.name for g in sdp_app.registered_groups for c in g.typer_instance.registered_commands]:
        r = run.invoke(sdp_app, args)
        assert r.exit_code == 0 and json.loads(r.stdout)["num"] == out["num"]


def test_project_section_and_report(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from sdpkit.design._td_report import project_section
    from sdpkit.project import ProjectContext, ProjectError
    from sdpkit.report import write_report

    doc = {"system": {"num": [2.5, 5.5, 1.0], "den": [2.5, 5.0, 9.5, 5.0, 1.0], "ascending": True}}
    ctx = ProjectContext(path=tmp_path / "p.toml", project=doc)
    table = {"T": 0.05, "exact_poles": True, "criterion": ["minmax", "l2"], "t_final": 10.0,
             "inputs": ["step", {"kind": "sine", "frequency": 1.0}], "combined": True, "fo": False}
    secs = project_section(table, ctx)
    assert len(secs) == 3 and secs[-1].tables[0].columns[0] == "model"
    files = write_report(tmp_path / "out", "td", secs)
    assert any(n.startswith("td_minmax_") and n.endswith(".png") for n in files)
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    assert "td-minmax" in data["sections"] and "td-ranking" in data["sections"]
    with pytest.raises(ProjectError, match="unknown keys"):
        project_section({"T": 0.05, "critrion": "l1"}, ctx)
    with pytest.raises(ProjectError, match=r"\[design.td.T\] missing: the sampling period"):
        project_section({}, ctx)


def test_ranking_table():
    rk = ranking(FOURTH, 0.05, 10.0, exact_poles=True, include_fo=False)
    assert rk.models[:2] == ("tustin", "sage") and "td-minmax" in rk.models and "td-minmax weighted" in rk.models
    for inp in rk.inputs:
        for m in ("tustin", "sage"):
            assert rk.value("td-minmax", inp, "max") <= rk.value(m, inp, "max")
            assert rk.value("td-l2", inp, "mse") <= rk.value(m, inp, "mse")
    assert len(ranking_table(rk).rows) == len(rk.models)
    # the report's Sage (backward difference, first order) is last on the step against the exact
    # response; the report printed Sage below Tustin, which no MSE definition we tried reproduces
    # (docs/sage.md, examples/report_mse_definitions.py)
    assert rk.order("step")[-1] == "sage"
    assert "MSE step" in rk.as_text()


def test_evaluate_model_and_zone():
    from sdpkit.design.td import zone

    d = td(FOURTH, 0.05, inputs=["sine"], exact_poles=True, t_final=10.0).design
    e = evaluate_model(d.model, FOURTH, ["sine", "step"], 10.0)
    assert e["sine(1, 1 rad/s)"]["max_error"] == pytest.approx(d.max_error, rel=1e-12)
    z = zone(d, FOURTH, "sine", 10.0)
    assert np.all(np.abs(z.simulated - z.exact) <= z.half_width * (1 + 1e-12))
    assert z.half_width == pytest.approx(d.max_error, rel=1e-12)
    assert isinstance(d.as_dict()["num"], list)


def test_td_indices_are_the_scoring_modules_with_the_former_names_as_aliases():
    """One set of index names: TD's errors are sdpkit.scoring's max/l1/l2/mse/mae, computed
    by scoring.score_model (checked here against numpy on the simulated error); the former
    keys max_error/l1_error/l2_error read the same values."""
    from sdpkit.scoring import canonical_index, score_model

    tf, T = 6.0, 0.1
    r = td(FOURTH, T, 2, 2, inputs=[sd.step(), sd.ramp()], t_final=tf)
    d = r.design
    for cls in ("step", "ramp"):
        sig = sd.step() if cls == "step" else sd.ramp()
        e = np.asarray(d.model.simulate(sig, tf).y) - np.asarray(sd.reference(FOURTH, sig, T=T, t_final=tf).y)
        errs = d.errors[cls]
        assert errs["max"] == errs["max_error"] == float(np.max(np.abs(e)))
        assert errs["l1"] == errs["l1_error"] == pytest.approx(float(np.sum(np.abs(e))), rel=1e-14)
        assert errs["l2_error"] == pytest.approx(float(np.linalg.norm(e)), rel=1e-14)
        _, _, sc = score_model(d.model, FOURTH, sig, tf, ("max", "l1", "l2", "mse", "mae"))
        assert dict(sc) == dict(errs)
    np.testing.assert_array_equal(r.cross("max_error"), r.cross("max"))
    assert canonical_index("L2_error") == "l2"
    with pytest.raises(ValueError, match="valid keys"):
        r.cross("itae")
