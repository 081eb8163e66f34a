"""Fuzz the model-file parser (issue #16): any text is a model or one clear error.

For a generated model file (random states, inputs, parameters -- numbers at the edges of
floating point, expressions of earlier parameters --, definitions and equations from a
small grammar of operators, functions, huge constants and exponent towers, plus raw
injection payloads), :func:`sdpkit.nonlinear.model_from_toml` either

- returns a model whose right-hand side at its initial point has one value per state, or
- raises a :class:`ValueError` (``ModelFileError``/``InputError``) whose message is one line
  naming the file,

and never anything else, never past a per-case time limit. By default a small derandomized
number of cases runs (a few seconds); ``pytest -m fuzz tests/fuzz`` runs
``SDPKIT_FUZZ_EXAMPLES`` (default 100000) random cases.
"""

from __future__ import annotations

import json
import os
import signal
from contextlib import contextmanager

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sdpkit.nonlinear import model_from_toml

N_DEFAULT = 40
N_LONG = int(os.environ.get("SDPKIT_FUZZ_EXAMPLES", "100000"))
CASE_LIMIT_S = 20
FILE = "fuzz-model.toml"

NAMES = ["x", "y", "v", "q", "theta", "h2", "_a", "alpha"]
FUNCS = ["sin", "cos", "exp", "sqrt", "log", "tanh", "atan", "abs", "atan2", "max", "min", "nosuch", "__import__"]
CONSTS = ["0", "1", "2.5", "1e308", "1e-320", "710", "exp(710)", "10**10**10", "2**2**2**40", "pi", "E", "nan",
          "inf", "1/0", "sqrt(-1)", "-0.0", "9" * 400]
PAYLOADS = ["__import__('os').system('true')", "().__class__.__bases__[0]", "lambda: 1", "x if y else v",
            "open('/etc/passwd')", "eval('1')", "x; y", "x\ny", "[x]", "{x: 1}", "x.real", "'str'", "x @ y",
            "x = 1", "(" * 200 + "x" + ")" * 200, "+".join(["x"] * 3000), "\x00", "é"]


def _settings(n: int, long: bool = False):
    return settings(max_examples=n, deadline=None, derandomize=not long, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@contextmanager
def time_limit(seconds: int):
    def handler(signum, frame):
        raise TimeoutError(f"case ran past {seconds} s")

    old = signal.signal(signal.SIGALRM, handler)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def expressions(names):
    leaf = st.one_of(st.sampled_from(names), st.sampled_from(CONSTS),
                     st.floats(allow_nan=False, allow_infinity=False).map(repr))

    def extend(inner):
        return st.one_of(
            st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**", "^", "%", "//"]), inner).map(
                lambda t: f"({t[0]} {t[1]} {t[2]})"),
            st.tuples(st.sampled_from(FUNCS), inner).map(lambda t: f"{t[0]}({t[1]})"),
            st.tuples(st.sampled_from(FUNCS), inner, inner).map(lambda t: f"{t[0]}({t[1]}, {t[2]})"),
            inner.map(lambda e: f"-{e}"),
        )

    return st.one_of(st.recursive(leaf, extend, max_leaves=12), st.sampled_from(PAYLOADS))


@st.composite
def model_files(draw) -> str:
    states = draw(st.lists(st.sampled_from(NAMES[:5]), min_size=1, max_size=3, unique=True))
    inputs = draw(st.lists(st.sampled_from(["u", "de", "x"]), max_size=2, unique=True))
    params = draw(st.lists(st.sampled_from(["k", "c", "g", "m2", "sin", "u"]), max_size=3, unique=True))
    pvals = {}
    for i, p in enumerate(params):
        pvals[p] = draw(st.one_of(st.floats(allow_nan=False, allow_infinity=False),
                                  expressions(params[:i] or ["1"]), st.booleans(), st.just([1, 2])))
    known = states + inputs + params
    eqs = {s: draw(expressions(known)) for s in states}
    if draw(st.booleans()) and states:  # an equation missing, or one for a non-state
        eqs.pop(states[0]) if draw(st.booleans()) else eqs.setdefault("nosuchstate", "1")
    init = {s: draw(st.one_of(st.floats(-1e3, 1e3), st.just(float("nan")), st.just("x"))) for s in states
            if draw(st.booleans())}
    lines = ["[model]", f"states = {json.dumps(states)}", f"inputs = {json.dumps(inputs)}", "", "[model.parameters]"]
    lines += [f"{k} = {_toml(v)}" for k, v in pvals.items()]
    lines += ["", "[model.equations]"] + [f"{k} = {_toml(v)}" for k, v in eqs.items()]
    if init:
        lines += ["", "[model.initial]"] + [f"{k} = {_toml(v)}" for k, v in init.items()]
    if draw(st.booleans()) and inputs:
        lines += ["", "[model.trim]", f"unknowns = {json.dumps(inputs[:1])}", f"zero = {json.dumps(states[-1:])}"]
    return "\n".join(lines) + "\n"


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if v == v else "nan"
    if isinstance(v, list):
        return json.dumps(v)
    return json.dumps(str(v))


def check(text: str) -> None:
    with time_limit(CASE_LIMIT_S):
        try:
            model = model_from_toml(text, file=FILE)
        except ValueError as exc:
            msg = str(exc)
            assert "\n" not in msg.strip(), msg
            assert FILE in msg, msg
            return
        f = model.rhs()
    assert f.shape == (len(model.states),)


@_settings(N_DEFAULT)
@given(model_files())
def test_model_files(text):
    check(text)


@pytest.mark.fuzz
@_settings(N_LONG, long=True)
@given(model_files())
def test_model_files_long(text):
    check(text)


@pytest.mark.parametrize("const, what", [("exp(710)", "exp(710)"), ("10**400", "10**400"), ("2**2**2**40", "")])
def test_huge_constants_name_the_file_and_line(const, what):
    init = '\n[model.initial]\nx = 1.0\n'
    text = f'[model]\nstates = ["x"]\n\n[model.parameters]\nk = "{const}"\n\n[model.equations]\nx = "-k*x"\n' + init
    with pytest.raises(ValueError) as info:
        model_from_toml(text, file=FILE)
    msg = str(info.value)
    assert f"{FILE}:5" in msg and "\n" not in msg
    text = f'[model]\nstates = ["x"]\n\n[model.equations]\nx = "-{const}*x"\n' + init
    with pytest.raises(ValueError) as info:
        model_from_toml(text, file=FILE)
    assert f"{FILE}:5" in str(info.value)
