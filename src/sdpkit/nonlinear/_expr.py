"""Model-file expressions: the whitelist parser (Python syntax, the file's names and a fixed
set of functions and constants) into sympy, and the ``file:line: [table] key: problem``
errors of :class:`ModelFileError`. Nothing in a model file is ever evaluated as Python.
"""

from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass
from typing import Any, Mapping


class ModelFileError(ValueError):
    """A model file that cannot be used; the message names the file, line, key and problem."""


_FUNCS1 = ("sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "exp", "log", "sqrt", "abs", "sign")
_FUNCS2 = ("atan2",)
_FUNCSN = ("min", "max")
_CONSTS = ("pi", "e")
_RESERVED = set(_FUNCS1) | set(_FUNCS2) | set(_FUNCSN) | set(_CONSTS)
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


# --------------------------------------------------------------------------- locating keys


class _Locator:
    """Line numbers of ``[table] key = ...`` lines in a TOML text (best effort)."""

    _header = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
    _key = re.compile(r"""^\s*((?:[A-Za-z0-9_\-]+|"[^"]*"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_\-]+|"[^"]*"|'[^']*'))*)\s*=""")

    def __init__(self, text: str | None):
        self.lines: dict[str, int] = {}
        if not text:
            return
        table = ""
        for i, line in enumerate(text.splitlines(), start=1):
            m = self._header.match(line)
            if m:
                table = self._norm(m.group(1))
                self.lines.setdefault(table, i)
                continue
            m = self._key.match(line)
            if m:
                key = self._norm(m.group(1))
                self.lines.setdefault(f"{table}.{key}" if table else key, i)

    @staticmethod
    def _norm(dotted: str) -> str:
        parts = [p.strip().strip("\"'") for p in re.split(r"\.(?=(?:[^\"']*[\"'][^\"']*[\"'])*[^\"']*$)", dotted)]
        return ".".join(parts)

    def line(self, path: str) -> int | None:
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path.rpartition(".")[0]
        return None


@dataclass
class _Where:
    file: str
    locator: _Locator
    prefix: str = ""  # table prefix when the model lives inside another table

    def err(self, table: str, key: str | None, problem: str) -> ModelFileError:
        full = ".".join(p for p in (self.prefix, table) if p)
        line = self.locator.line(f"{full}.{key}" if key else full)
        loc = f"{self.file}:{line}" if line else self.file
        what = f"[{full}] {key}" if key else f"[{full}]"
        return ModelFileError(f"{loc}: {what}: {problem}")


# --------------------------------------------------------------------------- expressions


#: limits on one expression of a model file (checked before sympy builds it)
MAX_EXPR_CHARS = 20_000
MAX_EXPR_NODES = 4_000
MAX_EXPONENT = 1_000


def _parse_expr(text: Any, namespace: Mapping[str, Any], where: _Where, table: str, key: str, hint: str = ""):
    """Parse one expression string (or number) into a sympy expression."""
    import sympy as sp

    if isinstance(text, bool):
        raise where.err(table, key, f"expected an expression or a number, got {text!r}")
    if isinstance(text, (int, float)):
        if not math.isfinite(float(text)):
            raise where.err(table, key, f"non-finite number {text!r}")
        return sp.Integer(text) if isinstance(text, int) else sp.Float(text)
    if not isinstance(text, str):
        raise where.err(table, key, f"expected an expression string or a number, got {type(text).__name__}")
    src = text.strip().replace("^", "**")  # '^' is power, as in the report's notation
    if not src:
        raise where.err(table, key, "empty expression")
    if len(src) > MAX_EXPR_CHARS:
        raise where.err(table, key, f"expression of {len(src):,} characters is above the limit of "
                        f"{MAX_EXPR_CHARS:,}")
    try:
        tree = ast.parse(src, mode="eval")
    except SyntaxError as exc:
        raise where.err(table, key, f"cannot parse {text!r}: {exc.msg} (column {exc.offset})") from None
    except (RecursionError, MemoryError):
        raise where.err(table, key, "expression nested too deeply to be read") from None
    n_nodes = sum(1 for _ in ast.walk(tree))
    if n_nodes > MAX_EXPR_NODES:
        raise where.err(table, key, f"expression of {n_nodes:,} terms is above the limit of {MAX_EXPR_NODES:,}")

    def power(a, b):
        """``a**b`` with exponents bounded: a numeric exponent beyond MAX_EXPONENT, or a
        numeric power whose value would pass 1e300, is refused before sympy evaluates it."""
        if b.is_Number:
            if abs(float(b)) > MAX_EXPONENT:
                raise where.err(table, key, f"exponent {b} is above the limit of {MAX_EXPONENT} in {text!r}")
            if a.is_Number and a != 0 and abs(float(b) * math.log10(abs(float(a)) or 1.0)) > 300:
                raise where.err(table, key, f"the power {a}**{b} is beyond floating point (1e300) in {text!r}")
        return a**b

    def conv(node):
        if isinstance(node, ast.Expression):
            return conv(node.body)
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise where.err(table, key, f"unsupported constant {v!r} in {text!r}")
            return sp.Integer(v) if isinstance(v, int) else sp.Float(v)
        if isinstance(node, ast.Name):
            n = node.id
            if n in namespace:
                return namespace[n]
            if n == "pi":
                return sp.pi
            if n == "e":
                return sp.E
            if n in _RESERVED:
                raise where.err(table, key, f"{n!r} is a function; call it as {n}(...) in {text!r}")
            known = sorted(namespace)
            raise where.err(table, key, f"unknown symbol {n!r} in {text!r}{hint}; known names: {known}")
        if isinstance(node, ast.BinOp):
            a, b = conv(node.left), conv(node.right)
            op = node.op
            if isinstance(op, ast.Add):
                return a + b
            if isinstance(op, ast.Sub):
                return a - b
            if isinstance(op, ast.Mult):
                return a * b
            if isinstance(op, ast.Div):
                return a / b
            if isinstance(op, ast.Pow):
                return power(a, b)
            raise where.err(table, key, f"unsupported operator {type(op).__name__} in {text!r}")
        if isinstance(node, ast.UnaryOp):
            a = conv(node.operand)
            if isinstance(node.op, ast.USub):
                return -a
            if isinstance(node.op, ast.UAdd):
                return a
            raise where.err(table, key, f"unsupported operator {type(node.op).__name__} in {text!r}")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.keywords:
                raise where.err(table, key, f"only plain function calls like sin(x) are allowed in {text!r}")
            f = node.func.id
            args = [conv(a) for a in node.args]
            if f in _FUNCS1:
                if len(args) != 1:
                    raise where.err(table, key, f"{f}() takes 1 argument, got {len(args)} in {text!r}")
                fn = {"abs": sp.Abs, "sign": sp.sign, "log": sp.log}.get(f) or getattr(sp, f)
                return fn(args[0])
            if f in _FUNCS2:
                if len(args) != 2:
                    raise where.err(table, key, f"{f}() takes 2 arguments, got {len(args)} in {text!r}")
                return sp.atan2(args[0], args[1])
            if f in _FUNCSN:
                if len(args) < 2:
                    raise where.err(table, key, f"{f}() takes at least 2 arguments in {text!r}")
                return (sp.Min if f == "min" else sp.Max)(*args)
            valid = sorted(_FUNCS1 + _FUNCS2 + _FUNCSN)
            raise where.err(table, key, f"unknown function {f!r} in {text!r}; valid functions: {valid}")
        raise where.err(table, key, f"unsupported syntax ({type(node).__name__}) in {text!r}")

    try:
        expr = conv(tree)
        bad = [v for v in (sp.I, sp.zoo, sp.nan, sp.oo, -sp.oo) if expr.has(v)]
        if bad:
            what = "an imaginary value" if bad[0] is sp.I else f"the non-finite (infinite or undefined) value {bad[0]}"
            raise where.err(table, key, f"{text!r} contains {what} (a real model cannot use it)")
        const = _overflowing_constant(expr)
        if const is not None:
            raise where.err(table, key, f"the constant {const} in {text!r} is beyond floating point "
                            "(its value overflows a double)")
        return expr
    except ModelFileError:
        raise
    except RecursionError:
        raise where.err(table, key, "expression nested too deeply to be read") from None
    except Exception as exc:  # sympy can fail on odd input (e.g. 0**-1): never show its traceback
        raise where.err(table, key, f"cannot build {text!r}: {type(exc).__name__}: {exc}") from None


def _overflowing_constant(expr):
    """The first maximal constant sub-expression (no symbols) of ``expr`` whose value is
    not a finite double (``exp(710)``), or None."""
    import sympy as sp

    if expr.is_Atom:
        if expr.is_Number and expr.is_finite and not math.isfinite(float(expr)):
            return expr
        return None
    if not expr.free_symbols:
        try:
            v = complex(sp.N(expr, 20))
        except (TypeError, ValueError, OverflowError):
            return None
        return None if (math.isfinite(v.real) and math.isfinite(v.imag)) else expr
    for a in expr.args:
        c = _overflowing_constant(a)
        if c is not None:
            return c
    return None
