"""Configuration errors are errors (exit 2, one line), not unstable models or tracebacks (#16)."""

import math

import mpmath as mp
import numpy as np
import pytest
from typer.testing import CliRunner

import sdpkit as sd
from sdpkit.cli import app
from sdpkit.errors import ConfigError, SdpkitError
from sdpkit.methods.mapping import prewarped_period
from sdpkit.project import ProjectError, project_sections

runner = CliRunner()

BASE = ('[system]\nnum=[1.0]\nden=[1.0,1.0]\n[study]\nmethods=["tustin"]\nperiods=[0.1]\n'
        'inputs=[{kind="step"}]\nt_final=1.0\n')

CASES = {
    "ascending string": (BASE.replace("num=[1.0]", 'num=[1.0]\nascending="no"'), r"\[system.ascending\] must be true or false"),
    "prewarp above nyquist": (BASE.replace('methods=["tustin"]', 'methods=[{method="tustin", prewarp=1e6}]'),
                              "prewarp.*Nyquist"),
    "operator without coefficients": (BASE.replace('methods=["tustin"]', 'methods=[{method="operator"}]'),
                                      "needs the option 'coefficients'"),
    "unknown option": (BASE.replace('methods=["tustin"]', 'methods=[{method="tustin", nosuchopt=1}]'),
                       r"unknown options \['nosuchopt'\]"),
    "methods as a string": (BASE.replace('methods=["tustin"]', 'methods="tustin"'), "must be a list.*string"),
    "indices empty": (BASE + "indices=[]\n", r"\[study.indices\] must be a non-empty list"),
    "indices repeated": (BASE + 'indices=["mse","mse"]\n', "must not repeat"),
    "state space without B": ('[system]\nA=[[-1.0]]\nC=[[1.0]]\n[study]\nmethods=["tustin"]\n', r"\[system.B\] missing"),
    "nested arrays": (BASE.replace("periods=[0.1]", "periods=" + "[" * 3000 + "]" * 3000), "nested too deeply"),
    "period count": (BASE.replace("periods=[0.1]", "periods={start=0.01, stop=0.1, count=1000000000}"),
                     r"\[study.periods.count\] must be from 1 to 10000"),
    "t_final 1e308": (BASE.replace("t_final=1.0", "t_final=1e308"), "limit is 50,000,000"),
    "nan amplitude": (BASE.replace('inputs=[{kind="step"}]', 'inputs=[{kind="step", amplitude=nan}]'), "finite"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_project_config_errors(tmp_path, name):
    text, match = CASES[name]
    p = tmp_path / "p.toml"
    p.write_text(text)
    with pytest.raises(ProjectError, match=match) as ei:
        project_sections(p)
    assert isinstance(ei.value, ConfigError) and isinstance(ei.value, ValueError)
    msg = str(ei.value)
    assert "\n" not in msg and msg.count(str(p)) == 1  # names the file once


def test_binary_project_file_named(tmp_path):
    p = tmp_path / "bin.toml"
    p.write_bytes(b"\xff\xfe\x00garbage\x80")
    with pytest.raises(ProjectError, match=r"bin.toml: not a text"):
        project_sections(p)


CLI = [
    ["sweep", "--num", "1", "--den", "1 1", "--methods", "tustin", "--periods", "0.1", "--t-final", "1e308"],
    ["sweep", "--num", "1", "--den", "1 1", "--methods", "tustin", "--periods", "1e-320"],
]


@pytest.mark.parametrize("argv", CLI, ids=["t-final-1e308", "periods-1e-320"])
def test_cli_one_line_errors(argv):
    r = runner.invoke(app, argv)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.output


def test_error_hierarchy_maps_to_exit_2():
    from sdpkit.cli import error_message

    for exc in (ConfigError("x"), OverflowError("big"), ZeroDivisionError("z"), RecursionError(),
                PermissionError(13, "Permission denied", "/x"), MemoryError()):
        assert error_message(exc)
        assert "\n" not in error_message(exc)
    assert error_message(KeyError("bug")) is None  # a bug keeps its traceback
    assert issubclass(ProjectError, SdpkitError)


@pytest.mark.parametrize("w0", [5e-324, 1e-300, 1e-9, 1e-5, 1e-4 * 0.999, 1e-4 * 1.001, 0.5, 20.0])
def test_prewarped_period_against_mpmath(w0):
    T = 0.1
    mp.mp.dps = 50
    x = mp.mpf(w0) * T
    exact = 2 * mp.tan(x / 2) / mp.mpf(w0)
    assert abs(prewarped_period(T, w0) - float(exact)) <= 4e-16 * T


def test_prewarp_near_zero_is_plain_tustin():
    s = sd.tf([1.0], [1.0, 0.7, 4.0])
    a = sd.discretize(s, 0.1, "tustin")
    for w0 in (5e-324, 1e-300, 1e-12):
        b = sd.discretize(s, 0.1, "tustin", prewarp=w0)
        np.testing.assert_allclose(b.num, a.num, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(b.den, a.den, rtol=1e-13, atol=1e-15)
    r = runner.invoke(app, ["discretize", "--num", "1", "--den", "1 1", "--T", "0.1", "--method", "tustin",
                            "--prewarp", "5e-324", "--json"])
    assert r.exit_code == 0, r.output


@pytest.mark.parametrize("method", ["tustin", "gbt", "sage", "zoh"])
def test_static_gain_discretizes_to_itself(method):
    m = sd.discretize(sd.tf([2.5], [1.0]), 0.1, method)
    assert np.allclose(m.num, [2.5]) and np.allclose(m.den, [1.0]) and math.isclose(float(np.real(m.dc_gain())), 2.5)


@pytest.mark.parametrize("T", [1e-320, 5e-324, 1e-5])
def test_nonlinear_frames_limited_before_allocation(T):
    from sdpkit.errors import LimitError
    from sdpkit.nonlinear._inputs import MAX_FRAMES, frame_count

    with pytest.raises(LimitError, match="limit of 2,000,000 frames"):
        frame_count(44.5, T)
    assert frame_count(44.5, 0.5) == 89 and MAX_FRAMES == 2_000_000


@pytest.mark.parametrize("T", ["1e-320", "5e-324", "1e-13"])
def test_tiny_periods_refused(T):
    r = runner.invoke(app, ["discretize", "--num", "1", "--den", "1 1", "--T", T, "--method", "tustin"])
    assert r.exit_code == 2 and "smallest supported" in r.output


def test_usage_errors_are_one_line(capsys):
    from sdpkit.cli import main

    for argv in (["discretize", "--num", "1", "--den", "1 1", "--T", "x"], ["nosuch"],
                 ["discretize", "--num", "1", "--den", "1 1"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: ") and "--help" in lines[0], err


@pytest.mark.parametrize("text, match", [
    ("x**2**2**40", "exponent 1099511627776 is above the limit of 1000"),
    ("10**10**10", "exponent 10000000000 is above the limit"),
    ("+".join(["x"] * 20000), "above the limit of 20,000"),
    ("+".join(["x"] * 3000), "nested too deeply|above the limit"),
    ("2**1000 * x", r"beyond floating point"),
])
def test_model_expression_limits(text, match):
    import time

    import sympy as sp

    from sdpkit.nonlinear._expr import ModelFileError, _Locator, _parse_expr, _Where

    t0 = time.perf_counter()
    with pytest.raises(ModelFileError, match=match) as ei:
        _parse_expr(text, {"x": sp.Symbol("x")}, _Where("m.toml", _Locator(None)), "model.equations", "v")
    assert time.perf_counter() - t0 < 2.0 and str(ei.value).startswith("m.toml")


def test_model_expression_ordinary_powers_kept():
    import sympy as sp

    from sdpkit.nonlinear._expr import _Locator, _parse_expr, _Where

    x = sp.Symbol("x")
    w = _Where("m.toml", _Locator(None))
    assert _parse_expr("x**2 + 2**10*x**-3", {"x": x}, w, "t", "k") == x**2 + 1024 * x**-3


@pytest.mark.parametrize("text, match", [("sqrt(-1)*x", "imaginary"), ("1/0*x", "non-finite"),
                                         ("log(0) + x", "non-finite")])
def test_model_expression_non_real_refused_at_load(text, match):
    import sympy as sp

    from sdpkit.nonlinear._expr import ModelFileError, _Locator, _parse_expr, _Where

    with pytest.raises(ModelFileError, match=match):
        _parse_expr(text, {"x": sp.Symbol("x")}, _Where("m.toml", _Locator(None)), "model.equations", "v")


def test_fo_default_pole_radius_underflow_is_explained():
    from sdpkit.design import default_pole_radius

    assert math.isclose(default_pole_radius(sd.tf([1.0], [1.0, 1.0]), 0.1), math.exp(-0.1), rel_tol=1e-15)
    with pytest.raises(ValueError, match="default pole radius.*underflows.*give pole_radius"):
        default_pole_radius(sd.tf([1.0], [1.0, 1000.0]), 1.0)


def test_cli_warnings_are_one_line_without_paths():
    import subprocess
    import sys

    code = ("import warnings; from sdpkit.cli import main; main(['methods', '--json']); "
            "warnings.warn('overflow encountered\\n in exp', RuntimeWarning)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stderr.strip() == "warning: overflow encountered in exp", r.stderr
