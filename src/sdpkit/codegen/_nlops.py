"""A model file's right-hand side as a fixed sequence of rounded operations.

One printer walks the sympy expressions (after ``sympy.cse``) and writes every
operation as a call, in one order, for two targets:

- ``"py"``: ``ops.add(a, b)``, ``ops.mul(a, b)``, ... -- the model function
  ``f(x, u, t, ops)`` that :func:`sdpkit.precision.simulate_model` runs in emulated
  arithmetic;
- ``"c"``: ``ADD(a, b)``, ``MUL(a, b)``, ... -- macros the exported C defines for its
  arithmetic (binary32 operators, or the fixed-point helpers).

The order (the same for both): a sum ``a0 + a1 + ...`` left to right in sympy's argument
order, a term with coefficient -1 subtracted; a product left to right, every factor
with a negative integer exponent moved to one divisor (``num / den``); ``x**n`` for
integers ``n`` by squaring (``x**3 = x*(x*x)``), ``x**-n = 1 / x**n``, ``x**(1/2) =
sqrt(x)``; every constant (numbers, parameters) stored in the format once.
"""

from __future__ import annotations

from typing import Any

__all__ = ["OpPrinter", "FUNCS", "rhs_program"]

#: model-file functions -> (C macro, Python expression over ``a``/``b``)
FUNCS = {
    "sin": ("SIN", "ops.sin({a})"), "cos": ("COS", "ops.cos({a})"), "tan": ("TAN", "ops.tan({a})"),
    "exp": ("EXP", "ops.exp({a})"), "log": ("LOG", "ops.log({a})"), "tanh": ("TANH", "ops.tanh({a})"),
    "atan": ("ATAN", "ops.atan({a})"), "asin": ("ASIN", "ops.store(math.asin({a}))"),
    "acos": ("ACOS", "ops.store(math.acos({a}))"), "sinh": ("SINH", "ops.store(math.sinh({a}))"),
    "cosh": ("COSH", "ops.store(math.cosh({a}))"), "Abs": ("ABS", "ops.abs({a})"),
    "sign": ("SGN", "(1.0 if {a} > 0.0 else (-1.0 if {a} < 0.0 else {a}))"),
}
FUNCS2 = {"atan2": ("ATAN2", "ops.atan2({a}, {b})"), "Min": ("MIN", "({b} if {b} < {a} else {a})"),
          "Max": ("MAX", "({b} if {b} > {a} else {a})")}


class OpPrinter:
    """Print sympy expressions as operation calls for ``target`` ``"py"`` or ``"c"``.

    ``names``: sympy Symbol -> the variable's text; ``const(v)``: the text of a
    constant (C: the format's literal; Python: ``ops.store(v)``).
    """

    def __init__(self, target: str, names: dict, const, plain_funcs: bool = False):
        self.target, self.names, self.const = target, names, const
        self.plain = plain_funcs  # Python: every function as ops.<name>(...) (the fixed-point ops)
        self.used: set[str] = set()

    def _op(self, name: str, *args: str) -> str:
        self.used.add(name)
        if self.target == "c":
            return f"{name}({', '.join(args)})"
        return f"ops.{name.lower()}({', '.join(args)})"

    def _fn(self, table: dict, key: str, *args: str) -> str:
        cname, py = table[key]
        self.used.add(cname)
        if self.target == "c":
            return f"{cname}({', '.join(args)})"
        if self.plain:
            return f"ops.{cname.lower()}({', '.join(args)})"
        return py.format(a=args[0], b=args[1] if len(args) > 1 else "")

    def doprint(self, e: Any) -> str:
        import sympy as sp

        if e in self.names:
            return self.names[e]
        if e.is_Number:
            return self.const(float(e))
        if isinstance(e, sp.Symbol):
            raise ValueError(f"unknown symbol {e} in a model expression")
        if e.is_Add:
            args = list(e.args)
            acc = self.doprint(args[0])
            for a in args[1:]:
                c, rest = a.as_coeff_Mul()
                if c == -1 and rest != 1:
                    acc = self._op("SUB", acc, self.doprint(rest))
                else:
                    acc = self._op("ADD", acc, self.doprint(a))
            return acc
        if e.is_Mul:
            c, rest = e.as_coeff_Mul()
            if c == -1:
                return self._op("NEG", self.doprint(rest))
            num, den = [], []
            for a in e.args:
                if a.is_Pow and a.exp.is_Integer and int(a.exp) < 0:
                    den.append(a.base if int(a.exp) == -1 else sp.Pow(a.base, -a.exp, evaluate=False))
                elif a.is_Rational and not a.is_Integer and a.p in (1, -1):
                    den.append(sp.Integer(a.q))
                    if a.p == -1:
                        num.insert(0, sp.Integer(-1))
                else:
                    num.append(a)
            top = self._product(num) if num else self.const(1.0)
            return self._op("DIV", top, self._product(den)) if den else top
        if e.is_Pow:
            b, x = e.base, e.exp
            if x.is_Integer and 1 <= abs(int(x)) <= 64:
                n = abs(int(x))
                a = self.doprint(b)
                r = None
                while True:
                    if n & 1:
                        r = a if r is None else self._op("MUL", r, a)
                    n >>= 1
                    if not n:
                        break
                    a = self._op("MUL", a, a)
                assert r is not None
                return r if int(x) > 0 else self._op("DIV", self.const(1.0), r)
            if x == sp.Rational(1, 2):
                return self._op("SQRT", self.doprint(b))
            if x == sp.Rational(-1, 2):
                return self._op("DIV", self.const(1.0), self._op("SQRT", self.doprint(b)))
            return self._op("POW", self.doprint(b), self.doprint(x))
        name = type(e).__name__
        if name in FUNCS and len(e.args) == 1:
            return self._fn(FUNCS, name, self.doprint(e.args[0]))
        if name in FUNCS2 and len(e.args) >= 2:
            if name == "atan2":
                return self._fn(FUNCS2, name, self.doprint(e.args[0]), self.doprint(e.args[1]))
            acc = self.doprint(e.args[0])
            for a in e.args[1:]:
                acc = self._fn(FUNCS2, name, acc, self.doprint(a))
            return acc
        raise ValueError(f"{name} in a model expression cannot be exported in rounded arithmetic "
                         f"(supported: + - * / powers, {', '.join(sorted(set(FUNCS) | set(FUNCS2)))})")

    def _product(self, fs) -> str:
        import sympy as sp

        fs = sorted(fs, key=lambda a: 0 if a.is_Number else 1)  # the coefficient first
        if len(fs) > 1 and fs[0] == sp.Integer(-1):
            return self._op("NEG", self._product(fs[1:]))
        acc = self.doprint(fs[0])
        for a in fs[1:]:
            acc = self._op("MUL", acc, self.doprint(a))
        return acc


def rhs_program(impl: Any, pvals, target: str, const, x="x", u="u", temp="c",
                plain_funcs: bool = False) -> tuple[list[tuple[str, str]], list[str], set]:
    """``(temps, derivatives, used)``: the cse temporaries ``(name, text)`` in order, the
    text of each derivative, the operation names used. Parameters (values ``pvals`` in
    the order of ``impl.syms_p``) are constants of the format."""
    import sympy as sp

    repl, red = sp.cse(impl.exprs, symbols=sp.numbered_symbols("_c"))
    names: dict = {}
    for i, s in enumerate(impl.syms_x):
        names[s] = f"{x}[{i}]"
    for i, s in enumerate(impl.syms_u):
        names[s] = f"{u}[{i}]"
    pr = OpPrinter(target, names, const, plain_funcs)
    for s, v in zip(impl.syms_p, pvals):
        names[s] = const(float(v))
    temps = []
    for k, (sym, e) in enumerate(repl):
        t = f"{temp}{k}"
        temps.append((t, pr.doprint(e)))
        names[sym] = t
    ders = [pr.doprint(e) if not e.is_number else const(float(e)) for e in red]
    return temps, ders, pr.used
