"""Short __repr__ and escaped _repr_html_ on every public frozen dataclass of sdpkit."""

from __future__ import annotations

import dataclasses
import html
import importlib
import pkgutil

import numpy as np
import pytest

import sdpkit
from sdpkit._repr import MAX_REPR, _generated, notebook_repr, short_repr, summarize


def public_frozen_dataclasses():
    mods = ["sdpkit"] + [f"sdpkit.{m.name}" for m in pkgutil.iter_modules(sdpkit.__path__) if m.ispkg]
    seen = {}
    for mn in mods:
        m = importlib.import_module(mn)
        for n in getattr(m, "__all__", []):
            obj = getattr(m, n)
            if isinstance(obj, type) and dataclasses.is_dataclass(obj) and obj.__dataclass_params__.frozen:
                seen.setdefault(obj, f"{mn}.{n}")
    return seen


CLASSES = public_frozen_dataclasses()


def test_there_are_many():
    assert len(CLASSES) >= 60


@pytest.mark.parametrize("cls", list(CLASSES), ids=[v for v in CLASSES.values()])
def test_every_public_frozen_dataclass_has_short_repr_and_html(cls):
    assert not _generated(cls.__repr__), f"{CLASSES[cls]}: dataclass-generated repr (decorate with @notebook_repr)"
    assert callable(getattr(cls, "_repr_html_", None)), f"{CLASSES[cls]} has no _repr_html_"


def test_summaries():
    assert summarize(np.arange(3.0)) == "array([0, 1, 2])"
    assert summarize(np.zeros((200, 3))) == "array(shape=(200, 3), float64)"
    assert summarize(tuple(range(100))) == "[100 numbers, 0 .. 99]"
    assert summarize("x" * 200).endswith("...'") and len(summarize("x" * 200)) <= 48
    assert summarize({"a": 1}) == "{a}"
    assert summarize(float("nan")) == "nan"


def test_escaped_html_and_limit():
    @notebook_repr
    @dataclasses.dataclass(frozen=True)
    class Evil:
        label: str
        values: tuple

    e = Evil("<script>alert(1)</script>", tuple(range(5000)))
    h = e._repr_html_()
    assert "<script>" not in h and html.escape("<script>") in h
    assert len(repr(e)) <= MAX_REPR
    assert len(short_repr(Evil("a" * 1000, ()))) <= MAX_REPR


def test_common_results_in_a_notebook():
    from sdpkit import discretize, sweep, tf

    s = tf([1.0, 2.0], [1.0, 1.4, 1.0, 0.3])
    m = discretize(s, 0.05, "tustin")
    r = m.simulate(np.ones(4001))
    for obj in (s, m, r):
        text = repr(obj)
        assert len(text) <= MAX_REPR and "\n" not in text
        assert "<div>" in obj._repr_html_()
    assert "0.0" not in repr(r).replace("T=0.05", "")   # no array values dumped
    res = sweep(s, ["zoh", "tustin", "rk4"], np.linspace(0.01, 0.2, 12), [{"kind": "step"}, {"kind": "ramp"}],
                indices=("mse", "max"), t_final=3.0)
    assert len(repr(res)) < 400 and len(res._repr_html_()) < 20000
    assert len(repr(res.records[0])) <= MAX_REPR
