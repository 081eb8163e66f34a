"""The sizes and values issue #16 left: one line, exit 2, the limit named, before any allocation."""

from __future__ import annotations

import time

import numpy as np
import pytest
from typer.testing import CliRunner

from sdpkit.cli import app
from sdpkit.errors import InputError, LimitError
from sdpkit.precision import wordlength_study

runner = CliRunner()
A = np.array([[0.0, 1.0], [-4.0, -0.4]])
B = np.array([[0.0], [4.0]])


def _one_error(args, *expect, limit_s=15.0):
    t0 = time.perf_counter()
    res = runner.invoke(app, args)
    elapsed = time.perf_counter() - t0
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    for e in expect:
        assert e in lines[0], lines[0]
    assert "Traceback" not in res.output and elapsed < limit_s
    return lines[0]


def test_fo_grid_points():
    _one_error(["design", "fo", "--num", "1", "--den", "1 1", "--T", "0.1", "--grid", "0.1:2:1000000000"],
               "number of frequencies", "100,000")


def test_td_samples_and_numerator_size():
    _one_error(["design", "td", "--num", "1", "--den", "1 1", "--T", "0.1", "--t-final", "1e6"],
               "samples", "1,000,000")
    _one_error(["design", "td", "--num", "1", "--den", "1 1", "--T", "0.1", "--zeros", "1000"], "zeros (NZ)", "50")
    _one_error(["design", "td", "--num", "1", "--den", "1 1", "--T", "0.1", "--poles", "1000"], "poles (NP)", "50")


def test_wordlength_claim_steps_amplitude_and_no_finite_optimum():
    with pytest.raises(LimitError, match="claim.fast.*20,000,000"):
        wordlength_study(A, B, T=[0.01, 0.02], claim={"fast": {"method": "ab2", "format": "binary32", "T": 1e-9},
                                                      "slow": {"method": "ab2", "format": "sdp47", "T": 0.01}})
    with pytest.raises(InputError, match="amplitude = 1e"):
        wordlength_study(A, B, T=[0.01, 0.02], amplitude=1e308, claim=False)
    with pytest.raises(InputError, match="no optimum"):
        wordlength_study(A, B, amplitude=1e6, formats=["binary16"], roundings=["nearest"], methods=["euler"],
                         T_min=0.01, T_max=0.1, n_T=3, claim=False)


def test_wordlength_help_names_its_tables():
    out = runner.invoke(app, ["wordlength", "--help"]).output
    assert "[system]" in out and "[wordlength]" in out
