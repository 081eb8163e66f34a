"""rng= is the one name for randomness (seed= still works, with a DeprecationWarning), and
``sdp arso`` is a thin call into :func:`sdpkit.nonlinear.tune_operator`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sdpkit.nonlinear import arso, arso_multistart, cmaes, tune_operator


def bowl(x):
    x = np.asarray(x, dtype=float)
    return np.array([(x[0] - 0.3) ** 2 + 0.1 * (x[1] + 0.2) ** 2, abs(x[0] + x[1] - 0.1), (x[1] - 0.5) ** 2 * 0.5])


def test_seed_is_the_deprecated_name_of_rng():
    a = arso(bowl, [1.0, 1.0], rng=5, max_trials=200)
    with pytest.warns(DeprecationWarning, match="arso: seed= is deprecated"):
        b = arso(bowl, [1.0, 1.0], seed=5, max_trials=200)
    np.testing.assert_array_equal(a.history.J, b.history.J)
    c = arso(bowl, [1.0, 1.0], rng=np.random.default_rng(5), max_trials=200)
    np.testing.assert_array_equal(a.history.J, c.history.J)
    with pytest.raises(TypeError, match="give the randomness once"):
        arso(bowl, [1.0, 1.0], rng=1, seed=1)
    m1 = arso_multistart(bowl, [[1.0, 1.0], [0.0, 0.0]], rng=3, workers=1, max_trials=100)
    with pytest.warns(DeprecationWarning):
        m2 = arso_multistart(bowl, [[1.0, 1.0], [0.0, 0.0]], seed=3, workers=1, max_trials=100)
    for r1, r2 in zip(m1.runs, m2.runs):
        np.testing.assert_array_equal(r1.x, r2.x)
    with pytest.raises(ValueError, match="Generator cannot be split"):
        arso_multistart(bowl, [[1.0, 1.0]], rng=np.random.default_rng(0))


def test_cmaes_rng():
    f = lambda x: np.array([np.sum((np.asarray(x) - 0.5) ** 2)])  # noqa: E731
    a = cmaes(f, [0.0, 0.0], sigma0=0.3, rng=2, max_evals=300)
    with pytest.warns(DeprecationWarning, match="cmaes: seed="):
        b = cmaes(f, [0.0, 0.0], sigma0=0.3, seed=2, max_evals=300)
    np.testing.assert_array_equal(a.best_f, b.best_f)
    with pytest.raises(ValueError, match="rng must be a whole number >= 0"):
        cmaes(f, [0.0, 0.0], rng=-1)


def test_tune_operator_is_what_sdp_arso_prints(pendulum):
    t = tune_operator(pendulum, 0.2, terms=2, rng=4, max_trials=300, n_stop=300)
    assert t.lambdas.shape == (2,) and t.levels and t.levels[-1].terms == 2
    assert not t.levels[-1].dominated_by_below  # nested: never worse in every element than ARSO-1
    with pytest.raises(ValueError, match="give the frame time T"):
        tune_operator(pendulum, None)
    with pytest.raises(ValueError, match="T must be a positive number"):
        tune_operator(pendulum, -0.1)
    with pytest.raises(ValueError, match="terms must be from 1 to 10"):
        tune_operator(pendulum, 0.2, terms=11)


def test_sdp_arso_matches_the_library_and_needs_a_frame_time(tmp_path):
    from typer.testing import CliRunner

    from sdpkit.cli import app
    from sdpkit.nonlinear import model_from_toml

    from .conftest import PENDULUM

    p = tmp_path / "pend.toml"
    p.write_text(PENDULUM)
    r = CliRunner().invoke(app, ["arso", str(p), "--terms", "2", "--seed", "4", "--max-trials", "300", "--json"])
    assert r.exit_code == 2 and "give the frame time --T" in r.output
    r = CliRunner().invoke(app, ["arso", str(p), "--T", "0.2", "--terms", "2", "--seed", "4", "--max-trials", "300",
                                 "--json", "--flat"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.output)
    lib = tune_operator(model_from_toml(PENDULUM, file=str(p)), 0.2, terms=2, rng=4, max_trials=300, nested=False)
    assert got == json.loads(json.dumps(lib.to_dict()))
