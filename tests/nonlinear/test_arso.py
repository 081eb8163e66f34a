"""ARSO exactly as the report describes it (eqs. 1-24 .. 1-34), the wrappers and CMA-ES."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sdpkit.nonlinear import (
    ARSO,
    OperatorObjective,
    arso,
    arso_multistart,
    cmaes,
    compare_with_arso,
    dominates,
    evaluations_to_reach,
)


def never(_x):
    return np.array([1.0, 1.0])  # no trial can improve: every trial fails


def bowl(x):
    """A vector objective whose elements share the minimum at (0.3, -0.2)."""
    x = np.asarray(x)
    d = x - np.array([0.3, -0.2])
    return np.array([np.sum(d**2), np.sum(np.abs(d)), abs(d[0]) + 2 * d[1] ** 2])


def test_first_ask_is_x0_and_trials_are_uniform_around_the_best():
    opt = ARSO([1.0, 2.0], sigma0=[0.1, 0.2], mu0=[0.3, -0.1], n_reset=10**6, n_stop=10**6, max_trials=20000, rng=0)
    x = opt.ask()
    np.testing.assert_array_equal(x, [1.0, 2.0])
    opt.tell(x, never(x))
    X = []
    while opt.stop() is None:
        x = opt.ask()
        X.append(x)
        opt.tell(x, never(x))
    X = np.array(X) - np.array([1.0, 2.0])
    # dX = mu + sqrt(3) sigma (2 RND - 1): uniform with mean mu and variance sigma^2 (eq. 1-25)
    np.testing.assert_allclose(X.mean(axis=0), [0.3, -0.1], atol=0.005)
    np.testing.assert_allclose(X.std(axis=0), [0.1, 0.2], rtol=0.02)
    half = math.sqrt(3) * np.array([0.1, 0.2])
    assert np.all(X.min(axis=0) >= np.array([0.3, -0.1]) - half - 1e-12)
    assert np.all(X.max(axis=0) <= np.array([0.3, -0.1]) + half + 1e-12)
    assert opt.stop() == "max-trials" and opt.result.successes == 0


def test_update_after_success_follows_eqs_1_26_to_1_34():
    opt = ARSO([0.0], sigma0=0.5, n_stop=100, rng=1)
    opt.tell(opt.ask(), [10.0, 10.0])
    # hand-fed successes at 1, 2, 4: the five last best values, most recent first
    for x, J in ((1.0, 9.0), (2.0, 8.0), (4.0, 7.0)):
        assert opt.tell([x], [J, J])
    c = np.array([4.0, 2.0, 1.0, 0.0, 0.0])
    m = c[0] / 2 + c[1] / 4 + c[2] / 8 + c[3] / 16 + c[4] / 16
    np.testing.assert_allclose(opt.c[:, 0], c)
    assert opt.mean_rule == "scan"  # the default: eq. 1-26 as printed
    mu = 4.0 - m  # "scan": X* - m, toward recent progress
    assert opt.mu[0] == pytest.approx(mu)
    assert opt.sigma[0] == pytest.approx(abs(mu - c[1] + c[0]) / math.sqrt(3))
    # the density has one end at the previous best c(2): X* + mu - sqrt(3) sigma = c(2)
    assert 4.0 + opt.mu[0] - math.sqrt(3) * opt.sigma[0] == pytest.approx(c[1])
    assert ARSO([0.0], mean_rule="forward").mean_rule == "scan"  # former names still accepted
    assert ARSO([0.0], mean_rule="literal").mean_rule == "reversed"
    with pytest.raises(ValueError, match=r"mean_rule must be one of \['scan', 'reversed'\]"):
        ARSO([0.0], mean_rule="backward")
    lit = ARSO([0.0], sigma0=0.5, mean_rule="reversed", rng=1)
    lit.tell(lit.ask(), [10.0])
    for x, J in ((1.0, 9.0), (2.0, 8.0), (4.0, 7.0)):
        lit.tell([x], [J])
    assert lit.mu[0] == pytest.approx(m - 4.0)  # the reversed sign: back toward the older bests


def test_vector_criterion_needs_every_element_to_improve():
    opt = ARSO([0.0, 0.0], rng=0)
    opt.tell([0.0, 0.0], [1.0, 1.0, 1.0])
    assert not opt.tell([0.1, 0.0], [0.5, 0.5, 1.5])  # one element worse: a failure
    assert not opt.tell([0.1, 0.0], [0.5, 0.5, 1.0])  # equal is not better
    assert not opt.tell([0.1, 0.0], [0.5, np.inf, 0.5])  # an aborted run
    assert opt.tell([0.1, 0.0], [0.9, 0.9, 0.9])
    assert opt.successes == 1 and opt.trials == 4
    # scalar variant: the weighted sum decides
    sc = ARSO([0.0], criterion="scalar", weights=[1.0, 10.0], rng=0)
    sc.tell([0.0], [1.0, 1.0])
    assert sc.tell([0.1], [3.0, 0.5])  # 8 < 11 although the first element got worse
    assert dominates([1, 1], [2, 2]) and not dominates([1, 3], [2, 2]) and dominates([0, 1], [0, 2])


def test_reset_after_failures_and_stop_reasons():
    opt = ARSO([0.0], sigma0=0.1, n_reset=5, n_stop=12, rng=0)
    opt.tell([0.0], [1.0])
    opt.tell([1.0], [0.5])  # a success changes mu and sigma
    assert opt.mu[0] != 0.0
    for _ in range(5):
        opt.tell(opt.ask(), [2.0])
    assert opt.mu[0] == 0.0 and opt.sigma[0] == pytest.approx(0.1)  # reset to the fixed values
    while opt.stop() is None:
        opt.tell(opt.ask(), [2.0])
    assert opt.stop() == "stalled" and opt.trials == 13
    t = arso(bowl, [1.0, 1.0], rng=0, target=[1e-2, 1e-1, 1e-1], max_trials=10**5)
    assert t.stop_reason == "target" and np.all(t.J <= [1e-2, 1e-1, 1e-1])


def test_bounds_are_respected():
    for rule in ("redraw", "clip"):
        r = arso(bowl, [0.9, 0.9], rng=3, bounds=(0.5, 1.0), sigma0=0.5, max_trials=500, bound_handling=rule)
        X = r.history.X
        assert np.all(X >= 0.5) and np.all(X <= 1.0)
    with pytest.raises(ValueError, match="outside the bounds"):
        ARSO([2.0], bounds=(0, 1))


def test_seeded_reproducible_history_and_frozen_result():
    a = arso(bowl, [1.0, 1.0], rng=7, max_trials=300)
    b = arso(bowl, [1.0, 1.0], rng=7, max_trials=300)
    c = arso(bowl, [1.0, 1.0], rng=8, max_trials=300)
    np.testing.assert_array_equal(a.history.X, b.history.X)
    assert not np.array_equal(a.history.X, c.history.X)
    h = a.history
    assert h.X.shape == (a.evaluations, 2) and h.J.shape == (a.evaluations, 3) and a.evaluations == a.trials + 1
    assert h.success.sum() == a.successes + 1  # row 0 is the start
    assert np.all(np.diff(h.best_J, axis=0) <= 0)  # the best never gets worse, element by element
    assert np.all(a.J < a.J0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.trials = 0
    with pytest.raises(ValueError, match="criterion must be one of"):
        arso(bowl, [1.0, 1.0], criterion="pareto")
    with pytest.raises(ValueError, match="sigma0 must be > 0"):
        ARSO([0.0], sigma0=0.0)


def test_arso_converges_on_a_shared_minimum():
    r = arso(bowl, [1.0, 1.0], rng=0, sigma0=0.1, max_trials=5000, n_stop=500)
    np.testing.assert_allclose(r.x, [0.3, -0.2], atol=2e-2)


def test_literal_mean_rule_crawls():
    fwd = arso(bowl, [3.0, 3.0], rng=0, sigma0=0.05, max_trials=2000, n_stop=2000)
    lit = arso(bowl, [3.0, 3.0], rng=0, sigma0=0.05, max_trials=2000, n_stop=2000, mean_rule="literal")
    assert np.all(fwd.J < lit.J)


def test_multistart_in_worker_processes_matches_serial(aircraft):
    """Workers re-create the numba-compiled model from its source; seeds come from SeedSequence.spawn."""
    obj = OperatorObjective(aircraft, "one", 0.5, start="steady")
    starts = [[1.0, 0.0], [1.2, -0.2]]
    kw = dict(rng=11, sigma0=0.01, max_trials=300, n_stop=1000, bounds=(-3, 3))
    serial = arso_multistart(obj, starts, workers=1, **kw)
    parallel = arso_multistart(obj, starts, workers=2, **kw)
    for a, b in zip(serial.runs, parallel.runs):
        np.testing.assert_array_equal(a.history.X, b.history.X)
        np.testing.assert_array_equal(a.J, b.J)
    assert serial.best_index == parallel.best_index
    assert serial.trials == 600


def test_cmaes_and_evaluations_to_reach():
    f = lambda x: np.array([np.sum((np.asarray(x) - 0.5) ** 2)])  # noqa: E731
    r = cmaes(f, [0.0, 0.0], sigma0=0.3, rng=1, max_evals=2000)
    np.testing.assert_allclose(r.x, [0.5, 0.5], atol=1e-4)
    r2 = cmaes(f, [0.0, 0.0], sigma0=0.3, rng=1, max_evals=2000)
    np.testing.assert_array_equal(r.best_f, r2.best_f)
    assert np.all(np.diff(r.best_f) <= 0)
    n, s = evaluations_to_reach(r.best_f, r.seconds, 1e-3)
    assert n is not None and r.best_f[n - 1] <= 1e-3 and (n == 1 or r.best_f[n - 2] > 1e-3) and s >= 0
    assert evaluations_to_reach(r.best_f, r.seconds, -1.0) == (None, None)
    t = cmaes(f, [0.0, 0.0], sigma0=0.3, rng=1, target=1e-2)
    assert t.stop_reason == "target" and t.f <= 1e-2


def test_compare_with_arso_on_a_vector_objective():
    res = arso(bowl, [1.0, 1.0], rng=0, max_trials=2000, n_stop=300)
    c = compare_with_arso(bowl, res, rng=0, weights=[1.0, 1.0, 1.0])
    assert c.arso_evaluations <= res.evaluations
    assert c.cma_dominate_evaluations is not None and c.cma_sum_evaluations is not None
    assert np.all(bowl(c.cma_dominate_x) <= res.J * (1 + 1e-12))
    assert c.ratio_dominate == pytest.approx(c.arso_evaluations / c.cma_dominate_evaluations)
