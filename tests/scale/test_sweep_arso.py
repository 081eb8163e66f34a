"""A sweep and ARSO restarts give the same numbers whatever runs them."""

from __future__ import annotations

import warnings

import numpy as np

import sdpkit as sk
from sdpkit.nonlinear import arso_multistart
from sdpkit.study import sweep


def _args():
    rng = np.random.default_rng(16)
    poles = [complex(-0.3, 3.0), complex(-0.3, -3.0), -rng.uniform(0.5, 2.0), -rng.uniform(5.0, 40.0)]
    sys_ = sk.zpk([-rng.uniform(1.0, 3.0)], poles, 50.0)
    return (sys_, ["zoh", "tustin", "ab-2", "rk-4", "matched"], [0.005, 0.01, 0.03, 0.07, 0.15],
            [{"kind": "step"}, {"kind": "sine", "frequency": 2.0}])


def test_sweep_serial_processes_and_local_cluster_identical(dask_client):
    args = _args()
    kw = {"indices": ("mse", "max", "itae"), "t_final": 8.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        here = sweep(*args, **kw)
        serial = sweep(*args, executor="serial", **kw)
        # local processes (fork: the spawned pool of executor="processes" pays seconds of start-up per
        # worker; the tasks and results cross the process boundary the same way)
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
            procs = sweep(*args, executor=pool, **kw)
        dask = sweep(*args, executor=dask_client, **kw)
    assert len(here.records) == 5 * 5 * 2 * 3
    for other in (serial, procs, dask):
        assert other.to_csv() == here.to_csv()
        assert other.to_json() == here.to_json()
        assert other.notes == here.notes


def _objective(x):
    x = np.asarray(x, dtype=float)
    return np.array([np.sum((x - 0.3) ** 2) + 0.1 * np.sin(5 * x[0]) ** 2, np.sum((x + 0.2) ** 2)])


def test_arso_restarts_identical_whatever_runs_them(dask_client):
    from concurrent.futures import ThreadPoolExecutor

    starts = [[1.0, 0.0], [0.5, 0.5], [0.0, 1.0], [-0.5, 0.2]]
    opts = {"max_trials": 300, "n_stop": 100, "sigma0": 0.05, "criterion": "scalar", "weights": [1.0, 1.0]}
    serial = arso_multistart(_objective, starts, rng=11, workers=1, **opts)
    dask = arso_multistart(_objective, starts, rng=11, executor=dask_client, **opts)
    with ThreadPoolExecutor(3) as pool:
        threads = arso_multistart(_objective, starts, rng=11, executor=pool, **opts)
    for other in (dask, threads):
        assert other.best_index == serial.best_index
        for a, b in zip(serial.runs, other.runs):
            assert np.array_equal(a.x, b.x) and np.array_equal(a.J, b.J) and a.trials == b.trials
    assert len({tuple(r.x) for r in serial.runs}) == len(starts)
