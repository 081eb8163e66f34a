"""Exported multistep models start as simulate starts them (registry start-ups).

The arbiter is ``DiscreteModel.simulate`` with its default start-up (RK4 self-start on
the continuous plant) or the one named: the exported double code must equal it to 1e-13
relative over 1e5 steps, the first frames included (an export that started from rest
differed by 2.6e-4..7.5e-4 of the peak in the first 50 frames).
"""

import numpy as np
import pytest

import sdpkit as sd
from sdpkit import codegen

from .cases import AUTOPILOT, random_siso

pytestmark = pytest.mark.filterwarnings("ignore::sdpkit.diagnostics.PeriodWarning",
                                        "ignore::sdpkit.diagnostics.PoleMappingWarning")

N = 100_000


def rel(a, b):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _input(rng, n):
    return np.cumsum(rng.standard_normal(n)) * 0.05 + rng.standard_normal(n) + 1.0


# (method, seed, order, startup): every multistep family, every start-up once
CASES = [("ab2", 11, 5, None), ("ab3", 12, 4, "euler"), ("am4", 13, 6, None), ("trapezoid", 14, 3, None),
         ("hamming", 15, 4, None), ("milne", 16, 3, "repeat"), ("delayed-tustin", 17, 5, "zero"), ("am3", 18, 8, None)]


@pytest.mark.parametrize("method,seed,order,startup", CASES)
def test_multistep_export_equals_default_simulate(method, seed, order, startup, build_dir):
    rng = np.random.default_rng(seed)
    for _ in range(50):  # a random system this method keeps stable at a random period
        sysm = random_siso(rng, order)
        wmax = float(np.max(np.abs(sysm.poles)))
        T = float(np.exp(rng.uniform(np.log(0.005), np.log(0.3)))) / wmax
        m = sd.discretize(sysm, T, method)
        if m.spectral_radius < (1.003 if method == "milne" else 0.99999):  # Milne's parasitic root: weakly unstable
            break
    else:  # pragma: no cover - the seeds above find one
        pytest.skip("no stable case")
    u = _input(rng, 3000 if method == "milne" else N)
    code = codegen.export_c(m, startup=startup, name="ms")
    assert code.info["startup"] == (startup or "rk4") and code.info["form"] == "ss"
    y, _ = codegen.load(code, build_dir=build_dir).run(u)
    ref = m.simulate(u, startup=startup).y
    assert rel(y[:, 0], ref) <= 1e-13, (method, T)
    assert rel(y[:50, 0], ref[:50]) <= 1e-13  # the start-up frames themselves
    # a plant state x(0) (not rest) starts the same way in both
    x0 = rng.standard_normal(m.history.n)
    y0, _ = codegen.load(code, build_dir=build_dir).run(u[:3000], x0=x0)
    assert rel(y0[:, 0], m.simulate(u[:3000], x0=x0, startup=startup).y) <= 1e-13
    # on the state space (3000 samples: no sections) the start-up and the z-form after it
    # are the same operations in the same order: bit for bit (sdpkit._startup_kernels)
    assert np.array_equal(y[:3000, 0], m.simulate(u[:3000], startup=startup).y), (method, T)
    assert np.array_equal(y0[:, 0], m.simulate(u[:3000], x0=x0, startup=startup).y), (method, T)


def test_autopilot_ab2_first_frames_and_header(build_dir):
    m = sd.discretize(AUTOPILOT, 0.05, "ab2")
    u = np.ones(2000)
    code = codegen.export_c(m, name="ap")
    assert '#define AP_STARTUP "rk4"' in code.header and "AP_STARTUP_FRAMES 1" in code.header
    y, _ = codegen.load(code, build_dir=build_dir).run(u)
    ref = m.simulate(u).y
    assert rel(y[:, 0], ref) <= 1e-13
    # and it is not the z-form from rest, which differs in the first frames
    zf = m.simulate(u, state=sd.SimState.of(m)).y
    assert rel(zf[:50], ref[:50]) > 1e-5


def test_startup_options_refused_where_they_cannot_hold():
    m = sd.discretize(AUTOPILOT, 0.05, "ab2")
    with pytest.raises(ValueError, match="unknown startup"):
        codegen.export_c(m, startup="magic")
    with pytest.raises(ValueError, match="double only"):
        codegen.export_c(m, "float", startup="rk4")
    with pytest.raises(ValueError, match="state space"):
        codegen.export_c(m, form="sos", startup="rk4")
    assert codegen.export_c(m, form="sos").info["startup"] is None  # the sections: from rest
    # float and fixed exports of a multistep model: the z-form from rest
    assert codegen.export_c(m, "float").info["startup"] is None
    # one-step methods have no start-up
    assert codegen.export_c(sd.discretize(AUTOPILOT, 0.05, "tustin"), startup="rk4").info["startup"] is None
