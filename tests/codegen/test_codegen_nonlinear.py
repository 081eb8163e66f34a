"""Nonlinear model files exported to C: equal to sdpkit's nonlinear simulator."""

import numpy as np
import pytest

from sdpkit import codegen
from sdpkit.nonlinear import load_model, simulate


def _pendulum(tmp_path):
    rng = np.random.default_rng(0)
    times = np.arange(0.0, 1000.0 + 1e-9, 5.0)
    vals = rng.uniform(-0.5, 0.5, times.size)
    text = f"""
[model]
name = "forced pendulum"
states = ["th", "om"]
inputs = {{ tau = 0.0 }}
[model.parameters]
g = 9.81
l = 1.3
c = 0.15
[model.equations]
th = "om"
om = "-(g/l)*sin(th) - c*om + tau + 0.05*cos(th)^2*om - 0.01*om^3"
[model.initial]
th = 0.6
om = 0.0
[maneuvers.long]
t_final = 1000.0
inputs.tau = {{ kind = "piecewise", times = {times.tolist()}, values = {vals.tolist()} }}
"""
    p = tmp_path / "pendulum.toml"
    p.write_text(text)
    return load_model(p)


CASES = [("ab2", "rk4"), ("rk4", "rk4"), ("rk2", "rk4"), ("forward-difference", "rk4"),
         ([1.9, -1.25, 0.35], "steady"), ([1.6, -0.6], "euler"), ("milne-reynolds", "rk4"),
         ("hamming", "rk4"), ("hamming", "steady"), ("milne-reynolds", "euler")]


@pytest.mark.parametrize("method,startup", CASES)
def test_nonlinear_double_equals_simulator_1e5_steps(method, startup, tmp_path, build_dir):
    nl = _pendulum(tmp_path)
    T = 0.01
    tr = simulate(nl, method, T, start=startup)
    assert tr.completed and tr.X.shape[0] == 100_001
    code = codegen.export_c(nl, T=T, method=method, startup=startup, name="pend")
    assert "#include <math.h>" in code.source and "sin(" in code.source
    y, _ = codegen.load(code, build_dir=build_dir).run(tr.U[:-1])
    X = tr.X[:-1]
    err = np.max(np.abs(y - X) / np.max(np.abs(X), axis=0))
    assert err <= 1e-13, err


def test_aircraft_ab2_and_fmu(tmp_path, build_dir):
    nl = load_model("examples/aircraft_model.toml")
    for meth, st in (("ab2", "rk4"), ("rk4", "rk4"), ([1.5, -0.5], "steady")):
        tr = simulate(nl, meth, 0.5, start=st)
        code = codegen.export_c(nl, T=0.5, method=meth, startup=st, name="aircraft")
        y, _ = codegen.load(code, build_dir=build_dir).run(tr.U[:-1])
        assert np.max(np.abs(y - tr.X[:-1]) / np.max(np.abs(tr.X), axis=0)) <= 1e-13
    h = code.header
    assert f"#define AIRCRAFT_NX {len(nl.states)}" in h and nl.name in h
    assert "AIRCRAFT_STARTUP \"steady\"" in h or "AIRCRAFT_STARTUP \"repeat\"" in h
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    code = codegen.export_c(nl, T=0.5, method="ab2", name="aircraft")
    p = codegen.export_fmu(nl, tmp_path / "aircraft.fmu", name="aircraft", T=0.5, method="ab2", build_dir=build_dir)
    assert validate_fmu(str(p)) == []
    tr = simulate(nl, "ab2", 0.5)
    n = tr.U.shape[0]
    sig = np.zeros(n, dtype=[("time", float), ("u[1]", float)])
    sig["time"] = tr.t
    sig["u[1]"] = tr.U[:, 0]
    r = fmpy.simulate_fmu(str(p), stop_time=tr.t[-1], step_size=0.5, output_interval=0.5, input=sig,
                          output=[f"y[{i + 1}]" for i in range(6)])
    Y = np.column_stack([r[f"y[{i + 1}]"] for i in range(6)])
    # FMU output at t_{k+1} is the frame's y = x(k)
    assert np.max(np.abs(Y[1:] - tr.X[:-1]) / np.max(np.abs(tr.X), axis=0)) <= 1e-12


def test_nonlinear_refusals(tmp_path):
    nl = _pendulum(tmp_path)
    with pytest.raises(ValueError, match="implicit"):
        codegen.export_c(nl, "float", T=0.01, method="am3")
    with pytest.raises(ValueError, match="unknown integr"):
        codegen.export_c(nl, T=0.01, method="gear")
    # implicit formulas need a Newton solve per frame: refused (or unknown before sdpkit.integration)
    with pytest.raises(ValueError, match="implicit|unknown integr"):
        codegen.export_c(nl, T=0.01, method="trapezoid")
    with pytest.raises(ValueError, match="T must be"):
        codegen.export_c(nl, T=-1.0)
    with pytest.raises(ValueError, match="start-up|startup"):
        codegen.export_c(nl, T=0.01, startup="magic")
