"""Workbench benchmarks, side by side with the peers, printing the ratios.

1. Simulating a 10th-order discrete SISO model for 10^6 samples:
   sdpkit ``DiscreteModel.simulate`` against ``scipy.signal.dlsim`` (target >= 50x
   faster) and ``scipy.signal.sosfilt`` (target: no slower than 2x).
2. A sweep of 8 methods x 50 periods x 3 inputs for the report's autopilot against the
   same study written with python-control (``sample_system`` + ``forced_response``,
   reference by ``forced_response`` of the continuous system); target >= 10x faster.

Run: ``python3 bench/bench_workbench.py`` (needs ``pip install -e ".[bench]"``).
Each timing is the best of a few repeats after a warm-up (numba compiled, caches warm).
"""
# run_all: quick
# run_all: full
# run_all: issue #2


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import time
import warnings

import numpy as np
import scipy.signal as sig

import sdpkit as sd


def best(f, repeat=3):
    f()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def bench_simulation():
    rng = np.random.default_rng(0)
    poles = []
    for _ in range(5):
        a, b = -rng.uniform(0.2, 3), rng.uniform(0.5, 5)
        poles += [complex(a, b), complex(a, -b)]
    sysc = sd.zpk(list(-rng.uniform(0.5, 5, 6)), poles, 2.0)
    m = sd.discretize(sysc, 0.01, "zoh")
    u = rng.standard_normal(1_000_000)
    sos = m.sos
    num, den = m.num, m.den
    y_sd = m.simulate(u).y
    y_sos = sig.sosfilt(sos, u)
    assert np.allclose(y_sd, y_sos, rtol=1e-9, atol=1e-9 * np.max(np.abs(y_sos)))
    t_sd = best(lambda: m.simulate(u))
    t_sos = best(lambda: sig.sosfilt(sos, u))
    dl = m.to_scipy()
    ss_dl = sig.StateSpace(m.A, m.B, m.C, m.D, dt=m.T)
    t_dl = best(lambda: sig.dlsim(ss_dl, u), repeat=1)
    print("\n1. 10th-order discrete SISO model, 10^6 samples")
    print(f"   sdpkit simulate         {t_sd * 1e3:9.1f} ms")
    print(f"   scipy.signal.sosfilt    {t_sos * 1e3:9.1f} ms   sdpkit/sosfilt time ratio = {t_sd / t_sos:.2f} (target <= 2)")
    print(f"   scipy.signal.dlsim (ss) {t_dl * 1e3:9.1f} ms   speed-up over dlsim = {t_dl / t_sd:.0f}x (target >= 50x)")
    result("workbench.simulate_vs_sosfilt", t_sd / t_sos, peer="scipy.signal.sosfilt, 10th order, 1e6 samples",
           target="<= 2", unit="time ratio sdpkit/peer", sdpkit_s=t_sd, peer_s=t_sos)
    result("workbench.simulate_vs_dlsim", t_dl / t_sd, peer="scipy.signal.dlsim, 10th order, 1e6 samples",
           target=">= 50", unit="speed-up", sdpkit_s=t_sd, peer_s=t_dl)
    return t_sd, t_sos, t_dl


SD_METHODS = ["zoh", "foh", "impulse", "tustin", "forward-euler", "backward-euler", "matched",
              {"label": "tustin-pw", "method": "tustin", "prewarp": 1.0}]
CT_METHODS = [("zoh", {}), ("foh", {}), ("impulse", {}), ("bilinear", {}), ("euler", {}), ("backward_diff", {}),
              ("matched", {}), ("bilinear", {"prewarp_frequency": 1.0})]


def bench_sweep():
    import control

    num = [11832.9, 17970.9, 11923.2, 3719.74, 358.72, 32.0][::-1]
    den = [4351.82, 19049.1, 23363.8, 10433.1, 2461.6, 340.468, 26.4889, 1.0][::-1]
    ap = sd.tf(num, den)
    periods = np.geomspace(0.005, 0.15708, 50)
    t_final = 15.708
    inputs = [sd.step(), sd.ramp(), sd.sine(1.0, 1.0)]

    def run_sd():
        return sd.sweep(ap, SD_METHODS, periods, inputs, indices=["mse"], t_final=t_final)

    sysc = control.tf(num, den)

    def run_ct():
        out = {}
        for T in periods:
            t = sd.time_grid(T, t_final)
            us = [np.ones_like(t), t.copy(), np.sin(t)]
            refs = [control.forced_response(sysc, T=t, U=u).outputs for u in us]
            for (name, kw) in CT_METHODS:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    sysd = control.sample_system(sysc, T, method=name, **kw)
                for k, u in enumerate(us):
                    y = control.forced_response(sysd, T=t, U=u).outputs
                    out[(name, str(kw), T, k)] = float(np.mean((y - refs[k]) ** 2))
        return out

    res = run_sd()
    ct = run_ct()
    # the two studies agree where both are well defined (a check, not part of the timing)
    T0 = periods[10]
    v_sd = res.value("tustin", T0, "sine(1, 1 rad/s)")
    v_ct = ct[("bilinear", "{}", T0, 2)]
    t_sd = best(run_sd, repeat=2)
    t_ct = best(run_ct, repeat=1)
    print("\n2. sweep: 8 methods x 50 periods x 3 inputs, autopilot, t = 0..15.708 s")
    print(f"   sdpkit sweep            {t_sd:9.3f} s")
    print(f"   python-control          {t_ct:9.3f} s   speed-up = {t_ct / t_sd:.1f}x (target >= 10x)")
    result("workbench.sweep_vs_control", t_ct / t_sd, peer="python-control sample_system + forced_response",
           target=">= 10", unit="speed-up", sdpkit_s=t_sd, peer_s=t_ct)
    print(f"   check: tustin MSE on the sine at T = {T0:.4g}: sdpkit {v_sd:.6e}, python-control {v_ct:.6e}")
    return t_sd, t_ct


if __name__ == "__main__":
    from threadpoolctl import threadpool_info

    print("BLAS:", ", ".join(f"{i.get('internal_api')} {i.get('architecture', '')}" for i in threadpool_info()))
    bench_simulation()
    bench_sweep()
