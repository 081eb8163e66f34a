"""sdpkit.design._zpk2sos against scipy.signal.zpk2sos (the peer it replaces on the
designer's path): the same sections on seeded random zpk of orders 0-12 (real, complex,
repeated, on and outside the unit circle, at the origin), the same filtered output, and
the designer's run importing no scipy.signal."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from sdpkit import kernels
from sdpkit.design._zpk2sos import zpk2sos_nearest

sig = pytest.importorskip("scipy.signal")


def _roots(rng: np.random.Generator, n: int) -> np.ndarray:
    out: list[complex] = []
    while len(out) < n:
        if len(out) and rng.random() < 0.15:  # repeat the last root (with its conjugate)
            last = out[-1]
            unit = [last] if last.imag == 0 else [last, out[-2]]
        elif n - len(out) >= 2 and rng.random() < 0.5:
            r = rng.choice([rng.uniform(0.0, 1.3), 0.999, 1.0, 1e-3])
            c = r * np.exp(1j * rng.uniform(1e-3, np.pi - 1e-3))
            unit = [c, np.conj(c)]
        else:
            unit = [complex(rng.choice([rng.uniform(-1.2, 1.2), 1.0, 0.0, -1.0, 0.999]))]
        if len(out) + len(unit) <= n:
            out += unit
    order = rng.permutation(len(out))
    return np.array(out, complex)[order]


def _case(seed: int) -> tuple[np.ndarray, np.ndarray, float]:
    rng = np.random.default_rng(seed)
    n_p = int(rng.integers(0, 13))
    n_z = int(rng.integers(0, n_p + 1))
    return _roots(rng, n_z), _roots(rng, n_p), float(rng.uniform(-3, 3))


@pytest.mark.parametrize("block", range(4))
def test_sections_equal_scipy_on_seeded_cases(block):
    for seed in range(block * 250, (block + 1) * 250):
        z, p, k = _case(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = sig.zpk2sos(z, p, k)
        got = zpk2sos_nearest(z, p, k)
        assert got.shape == ref.shape, seed
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-15 * max(1.0, float(np.max(np.abs(ref)))),
                                   err_msg=f"seed {seed}")


def test_filtered_output_equals_scipy_sosfilt():
    """What the designer uses the sections for: the regressor u -> Nfix/D u."""
    for seed in range(200):
        z, p, k = _case(10_000 + seed)
        p = p * 0.95 / max(1.0, float(np.max(np.abs(p), initial=0.0)))  # stable: a bounded regressor
        u = np.random.default_rng(seed).standard_normal(300)
        sos = zpk2sos_nearest(z, p, k)
        y, bad = kernels.sos_filter(np.ascontiguousarray(sos), u)
        assert bad < 0
        ref = sig.sosfilt(sig.zpk2sos(z, p, k), u)
        np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-12 * max(1.0, float(np.max(np.abs(ref)))))


_DEGENERATE = [
    ([], [0.9]),  # zero-free, one real pole
    ([], [0.5, 0.5, 0.5]),  # repeated real poles, zero-free
    ([0.2, -0.3], [0.9, 0.8, -0.1, 0.4]),  # real only
    ([0.0, 0.0], [0.0, 0.0, 0.0]),  # everything at the origin
    ([1.0, 1.0, 1.0], [0.99, 0.98, 0.97]),  # the designer's difference basis (1 - x)^i
    ([], [0.6 + 0.3j, 0.6 - 0.3j, 0.6 + 0.3j, 0.6 - 0.3j]),  # a repeated complex pair
    ([0.5j, -0.5j], [np.exp(0.3j), np.exp(-0.3j), 1.0]),  # on the unit circle, odd order
    ([0.1, 0.2 + 0.1j, 0.2 - 0.1j], [0.3, 0.4 + 0.2j, 0.4 - 0.2j]),  # one real pole and zero left
    ([0.7, 0.7], [0.7 + 1e-9j, 0.7 - 1e-9j]),  # a nearly real pair
]


@pytest.mark.parametrize("z, p", _DEGENERATE)
def test_degenerate_cases_equal_scipy(z, p):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = sig.zpk2sos(np.asarray(z, complex), np.asarray(p, complex), 1.5)
    np.testing.assert_allclose(zpk2sos_nearest(z, p, 1.5), ref, rtol=0, atol=1e-15)


def test_edge_cases():
    np.testing.assert_array_equal(zpk2sos_nearest([], [], 2.5), [[2.5, 0, 0, 1, 0, 0]])
    # one real pole: [b0 b1 0 1 a1 0], scipy pads with a zero and a pole at the origin
    np.testing.assert_allclose(zpk2sos_nearest([], [0.5], 1.0), sig.zpk2sos([], [0.5], 1.0))
    with pytest.raises(ValueError, match="conjugate"):
        zpk2sos_nearest([], [0.5 + 0.5j, 0.2], 1.0)


def test_sage_ls_run_imports_no_scipy_signal():
    code = ("import sys, sdpkit\n"
            "m = sdpkit.discretize(sdpkit.tf([1.0, 2.0], [1.0, 3.0, 2.0, 0.5]), 0.1, 'sage-ls')\n"
            "assert m.stable\n"
            "print('scipy.signal' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
