"""The one table reader: every bad value is one error ``FILE: [TABLE.KEY] problem``."""

from __future__ import annotations

import pytest

from sdpkit._schema import MISSING, TableReader
from sdpkit.errors import ConfigError


def _err(key, problem):
    return ConfigError(f"p.toml: [{key}] {problem}")


def reader(**table):
    return TableReader(table, "tab", _err)


def test_values_defaults_and_missing():
    r = reader(a=1, b=2.5, c=True, d="x", e=[1, 2], f=["u", "v"])
    assert r.integer("a", lo=0) == 1 and r.number("b", positive=True) == 2.5 and r.boolean("c") is True
    assert r.choice("d", ["x", "y"]) == "x" and r.numbers("e", integer=True) == [1, 2] and r.strings("f") == ["u", "v"]
    assert r.number("zz") is MISSING and r.number("zz", default=3.0) == 3.0
    r.only({"a", "b", "c", "d", "e", "f"})


@pytest.mark.parametrize("table,call,message", [
    ({"x": 1}, lambda r: r.only({"y"}), r"p.toml: \[tab\] unknown keys \['x'\]; valid keys: \['y'\]"),
    ({}, lambda r: r.number("T", required="the frame time in seconds"), r"\[tab.T\] missing: the frame time"),
    ({"T": "0.1"}, lambda r: r.number("T"), r"\[tab.T\] must be a finite number, got '0.1'"),
    ({"T": float("nan")}, lambda r: r.number("T"), r"\[tab.T\] must be a finite number"),
    ({"T": 0.0}, lambda r: r.number("T", positive=True), r"\[tab.T\] must be a positive number, got 0.0"),
    ({"n": 2.0}, lambda r: r.integer("n"), r"\[tab.n\] must be an integer, got 2.0"),
    ({"n": True}, lambda r: r.integer("n"), r"\[tab.n\] must be an integer, got True"),
    ({"n": 99}, lambda r: r.integer("n", lo=0, hi=64), r"\[tab.n\] must be from 0 to 64, got 99"),
    ({"b": 1}, lambda r: r.boolean("b"), r"\[tab.b\] must be true or false, got 1"),
    ({"c": "z"}, lambda r: r.choice("c", ["x", "y"]), r"\[tab.c\] must be one of \['x', 'y'\], got 'z'"),
    ({"L": []}, lambda r: r.numbers("L"), r"\[tab.L\] must be a non-empty list of numbers, got \[\]"),
    ({"L": [1.0, -1.0]}, lambda r: r.numbers("L", positive=True), r"\[tab.L\] must be a non-empty list of numbers > 0"),
    ({"L": list(range(11))}, lambda r: r.numbers("L", most=10), r"\[tab.L\] has 11 entries; at most 10"),
    ({"S": ["a", 1]}, lambda r: r.strings("S"), r"\[tab.S\] must be a non-empty list of names"),
])
def test_every_problem_is_one_line_naming_the_key(table, call, message):
    with pytest.raises(ConfigError, match=message) as ei:
        call(TableReader(table, "tab", _err))
    assert "\n" not in str(ei.value)


def test_a_non_table_is_refused():
    with pytest.raises(ConfigError, match=r"\[tab\] must be a table"):
        TableReader([1, 2], "tab", _err)
