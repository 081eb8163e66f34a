"""Fixed-point Q(m, n) arithmetic for exported model files: the C helpers and their emulation.

Values are two's-complement words ``k`` (value ``k * 2**-n``) of a signed
:class:`~sdpkit.precision.FixedFormat` of at most 32 bits. Every operation rounds as
``FixedFormat.quantize`` does (to nearest, ties to even) and then fits the word
(saturate, or wrap around, as the format says), counting what happened as
:class:`~sdpkit.precision.FixedResult` does:

- ``a + b``, ``a - b``, ``-a``, ``|a|``: exact, then fitted;
- ``a * b``: the exact 64-bit product rounded to n fraction bits;
- ``a / b``: the exact quotient ``a 2**n / b`` rounded; ``b = 0`` saturates (counted
  as saturated, the result the end of the sign of ``a``, 0 for ``0 / 0``);
- ``sqrt(a)``: the exact square root of ``a 2**n`` rounded (no ties exist); ``a < 0``
  gives 0, counted as saturated;
- ``sin, cos, exp, ...``: the word as a double (exact), the libm function in double, its
  result rounded to the word (``rint``); a NaN result gives 0 and an infinite or huge one
  the end of its sign, both counted as saturated. These agree bit for bit only where
  both sides call the same libm (the emulation calls Python's ``math``, which is the
  platform's libm, as the C is linked against);
- ``min``, ``max``, ``sign``: exact on the words.

Counts: ``n_inexact`` (results that were rounded), ``n_underflow`` (nonzero exact
results that became 0, by rounding or by wrapping around), ``n_saturated`` / ``n_wrapped``. Constants (the model's
numbers, parameters, the method's coefficients, the initial state) are quantized once
at export and not counted; a constant outside the word's range, or a nonzero one that
rounds to 0, is refused.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["FixedOps", "fixed_helpers", "fixed_literal", "fixed_round", "simulate_fixed"]


def _word(fmt: Any, v: float) -> int:
    r = fmt.quantize(float(v))
    if r.n_saturated or r.n_wrapped:
        raise ValueError(f"the constant {v!r} lies outside the range of {fmt.name} "
                         f"[{fmt.min:g}, {fmt.max:g}]; choose more integer bits")
    w = int(round(float(r.values) * 2.0 ** fmt.n))
    if w == 0 and float(v) != 0.0:
        raise ValueError(f"the constant {v!r} rounds to 0 in {fmt.name} (resolution {fmt.resolution:g}); "
                         "choose more fraction bits (or scale the model)")
    return w


def fixed_round(fmt: Any, v: Any) -> np.ndarray:
    """Constants rounded to the word (their values, as floats)."""
    a = np.asarray(v, dtype=float)
    return np.vectorize(lambda x: _word(fmt, x) * 2.0 ** -fmt.n, otypes=[float])(a) if a.size else a


def fixed_literal(fmt: Any, v: float) -> str:
    w = _word(fmt, v)
    return f"INT32_C({w})" if w > -(2 ** 31) else "(-INT32_C(2147483647) - 1)"


class FixedOps:
    """The operations of the module docstring on Python integers (the emulation)."""

    def __init__(self, fmt: Any):
        self.n = fmt.n
        self.kmax = (1 << (fmt.m + fmt.n)) - 1
        self.kmin = -self.kmax - 1
        self.wrap = fmt.overflow == "wrap"
        self.n_inexact = self.n_underflow = self.n_saturated = self.n_wrapped = 0

    def counts(self) -> dict:
        return {"n_inexact": self.n_inexact, "n_underflow": self.n_underflow, "n_saturated": self.n_saturated,
                "n_wrapped": self.n_wrapped}

    def fit(self, q: int) -> int:
        if self.kmin <= q <= self.kmax:
            return q
        if self.wrap:
            self.n_wrapped += 1
            r = ((q - self.kmin) & (2 * self.kmax + 1)) + self.kmin
            if r == 0:  # a nonzero value that became 0 (as FixedFormat.quantize counts it)
                self.n_underflow += 1
            return r
        self.n_saturated += 1
        return self.kmax if q > self.kmax else self.kmin

    def _round(self, num: int, den: int) -> int:
        """num / den (den > 0) to nearest, ties to even, with the counts."""
        q, r = divmod(num, den)
        if r:
            self.n_inexact += 1
            if 2 * r > den or (2 * r == den and q & 1):
                q += 1
            if q == 0:
                self.n_underflow += 1
        return q

    def add(self, a, b):
        return self.fit(a + b)

    def sub(self, a, b):
        return self.fit(a - b)

    def neg(self, a):
        return self.fit(-a)

    def abs(self, a):
        return self.fit(abs(a))

    def mul(self, a, b):
        return self.fit(self._round(a * b, 1 << self.n))

    def div(self, a, b):
        if b == 0:
            self.n_saturated += 1
            return self.kmax if a > 0 else (self.kmin if a < 0 else 0)
        num = a << self.n
        if b < 0:
            num, b = -num, -b
        return self.fit(self._round(num, b))

    def sqrt(self, a):
        if a < 0:
            self.n_saturated += 1
            return 0
        v = a << self.n
        r = math.isqrt(v)
        rem = v - r * r
        if rem:
            self.n_inexact += 1
            if rem > r:
                r += 1
        return self.fit(r)

    def _fn(self, y: float) -> int:
        if y != y:
            self.n_saturated += 1
            return 0
        z = math.ldexp(y, self.n)
        if not -9.0e18 < z < 9.0e18:
            self.n_saturated += 1
            return self.kmax if z > 0 else self.kmin
        q = round(z)  # to nearest, ties to even: rint
        if q != z:
            self.n_inexact += 1
            if q == 0:
                self.n_underflow += 1
        return self.fit(int(q))

    def _v(self, a) -> float:
        return math.ldexp(float(a), -self.n)

    def pow(self, a, b):
        try:
            return self._fn(math.pow(self._v(a), self._v(b)))
        except (ValueError, OverflowError):
            return self._fn(float("nan"))

    def atan2(self, a, b):
        return self._fn(math.atan2(self._v(a), self._v(b)))

    def min(self, a, b):
        return b if b < a else a

    def max(self, a, b):
        return b if b > a else a

    def sgn(self, a):
        return self.fit(1 << self.n) if a > 0 else (self.fit(-(1 << self.n)) if a < 0 else 0)


def _make_fn(name: str):
    f = getattr(math, name)

    def op(self, a):
        try:
            return self._fn(f(self._v(a)))
        except (ValueError, OverflowError):  # math's domain errors: C's libm returns NaN or inf
            return self._fn(float("nan") if name in ("log", "asin", "acos") else math.copysign(float("inf"), a))

    op.__name__ = name
    return op


for _n in ("sin", "cos", "tan", "exp", "log", "tanh", "atan", "asin", "acos", "sinh", "cosh"):
    setattr(FixedOps, _n, _make_fn(_n))


def fixed_helpers(name: str, fmt: Any, used: set) -> str:
    """C for the operations (only those used: an unused static function is an error)."""
    S = f"{name}_state"
    n = fmt.n
    kmax = (1 << (fmt.m + fmt.n)) - 1
    over = (f"        const int64_t r = (int64_t)((uint64_t)(q - QKMIN) & UINT64_C({2 * kmax + 1})) + QKMIN;\n"
            "        s->n_wrapped++;\n        if (r == 0) s->n_underflow++;\n        return (int32_t)r;\n"
            if fmt.overflow == "wrap" else "        s->n_saturated++;\n        return (int32_t)(q > QKMAX ? QKMAX : QKMIN);\n")
    out = [f"#define QKMAX INT64_C({kmax})", "#define QKMIN (-QKMAX - 1)", f"#define QN {n}", "",
           f"static int32_t q_fit({S} *s, int64_t q)\n{{\n    if (q > QKMAX || q < QKMIN) {{\n{over}    }}\n    return (int32_t)q;\n}}",
           f"""/* num / den (den > 0) to nearest, ties to even, counted */
static int64_t q_round({S} *s, int64_t num, int64_t den)
{{
    int64_t q = num / den, r = num % den;
    if (r < 0) {{
        q -= 1;
        r += den;
    }}
    if (r != 0) {{
        s->n_inexact++;
        if (2 * r > den || (2 * r == den && (q & 1) != 0)) q++;
        if (q == 0) s->n_underflow++;
    }}
    return q;
}}""",
           f"static int32_t q_add({S} *s, int32_t a, int32_t b) {{ return q_fit(s, (int64_t)a + b); }}",
           f"static int32_t q_mul({S} *s, int32_t a, int32_t b) {{ return q_fit(s, q_round(s, (int64_t)a * b, INT64_C(1) << QN)); }}",
           "#define ADD(a, b) q_add(s, (a), (b))", "#define MUL(a, b) q_mul(s, (a), (b))"]
    if "SUB" in used:
        out += [f"static int32_t q_sub({S} *s, int32_t a, int32_t b) {{ return q_fit(s, (int64_t)a - b); }}",
                "#define SUB(a, b) q_sub(s, (a), (b))"]
    if "NEG" in used:
        out += [f"static int32_t q_neg({S} *s, int32_t a) {{ return q_fit(s, -(int64_t)a); }}", "#define NEG(a) q_neg(s, (a))"]
    if "ABS" in used:
        out += [f"static int32_t q_abs({S} *s, int32_t a) {{ return q_fit(s, a < 0 ? -(int64_t)a : (int64_t)a); }}",
                "#define ABS(a) q_abs(s, (a))"]
    if "DIV" in used:
        out += [f"""static int32_t q_div({S} *s, int32_t a, int32_t b)
{{
    int64_t num = (int64_t)a * (INT64_C(1) << QN), den = b;
    if (b == 0) {{
        s->n_saturated++;
        return (int32_t)(a > 0 ? QKMAX : (a < 0 ? QKMIN : 0));
    }}
    if (den < 0) {{
        num = -num;
        den = -den;
    }}
    return q_fit(s, q_round(s, num, den));
}}""", "#define DIV(a, b) q_div(s, (a), (b))"]
    if "SQRT" in used:
        out += [f"""static int32_t q_sqrt({S} *s, int32_t a)
{{
    int64_t v, r, rem;
    if (a < 0) {{
        s->n_saturated++;
        return 0;
    }}
    v = (int64_t)a * (INT64_C(1) << QN);
    r = (int64_t)sqrt((double)v);
    while (r * r > v) r--;
    while ((r + 1) * (r + 1) <= v) r++;
    rem = v - r * r;
    if (rem != 0) {{
        s->n_inexact++;
        if (rem > r) r++;
    }}
    return q_fit(s, r);
}}""", "#define SQRT(a) q_sqrt(s, (a))"]
    libm = [f for f in ("SIN", "COS", "TAN", "EXP", "LOG", "TANH", "ATAN", "ASIN", "ACOS", "SINH", "COSH", "POW", "ATAN2")
            if f in used]
    if libm:
        out += [f"""/* a double result rounded to the word (rint: nearest, ties to even), counted */
static int32_t q_fn({S} *s, double y)
{{
    double z, r;
    if (y != y) {{
        s->n_saturated++;
        return 0;
    }}
    z = ldexp(y, QN);
    if (!(z > -9.0e18 && z < 9.0e18)) {{
        s->n_saturated++;
        return (int32_t)(z > 0 ? QKMAX : QKMIN);
    }}
    r = rint(z);
    if (r != z) {{
        s->n_inexact++;
        if (r == 0.0) s->n_underflow++;
    }}
    return q_fit(s, (int64_t)r);
}}""", "#define QV(a) ldexp((double)(a), -QN)"]
        for f in libm:
            if f == "POW":
                out.append("#define POW(a, b) q_fn(s, pow(QV(a), QV(b)))")
            elif f == "ATAN2":
                out.append("#define ATAN2(a, b) q_fn(s, atan2(QV(a), QV(b)))")
            else:
                out.append(f"#define {f}(a) q_fn(s, {f.lower()}(QV(a)))")
    if "MIN" in used:
        out.append("static int32_t MIN(int32_t a, int32_t b) { return b < a ? b : a; }")
    if "MAX" in used:
        out.append("static int32_t MAX(int32_t a, int32_t b) { return b > a ? b : a; }")
    if "SGN" in used:
        out += [f"static int32_t q_sgn({S} *s, int32_t a) {{ return a > 0 ? q_fit(s, INT64_C(1) << QN) : "
                "(a < 0 ? q_fit(s, -(INT64_C(1) << QN)) : 0); }", "#define SGN(a) q_sgn(s, (a))"]
    return "\n".join(out) + "\n"


def simulate_fixed(model: Any, fmt: Any, u_words: Any, T: float, n_steps: int, *, method: Any = "ab2",
                   startup: Any = "rk4") -> tuple[np.ndarray, dict]:
    """The fixed-point emulation: states x(0..n_steps) as words (n_steps + 1, nx) and the
    counts, for inputs ``u_words`` (n_steps, nu) held over each frame -- the loop of
    :func:`sdpkit.precision.simulate_model` with every operation of :class:`FixedOps`."""
    from .. import integration as integ
    from ._nlround import method_program, method_record, ops_function

    meth = method_record(method)
    su = integ.resolve_startup(startup)
    start = integ.STARTUPS[su]
    n_start = int(meth.startup_steps) if su in ("rk4", "euler") and not isinstance(meth, integ.RungeKutta) else 0
    pv = [float(v) for v in model.parameters.values()]
    f = ops_function(model._impl, pv, len(model.states), const=lambda v: str(_word(fmt, v)))
    P = method_program(meth, float(T), lambda v: fixed_round(fmt, v))

    def W(v):
        return [_word(fmt, x) for x in np.ravel(v)]

    kind, R = P["kind"], P["R"]
    pa, pc, ca, cc, vT = W(P["pa"]), W(P["pc"]), W(P["ca"]), W(P["cc"]), W(P["vT"])
    aT = [W(row) for row in P["aT"]]
    w = [float(v) for v in P["w"]]
    gT, Tq = _word(fmt, P["gT"]), _word(fmt, P["T"])
    one = 1 << fmt.n
    ops = FixedOps(fmt)
    nx = len(model.states)
    U = np.asarray(u_words, dtype=np.int64).reshape(n_steps, -1).tolist()
    X = [W(model.initial)]
    F = [[0] * nx for _ in range(R)]
    V = [[0] * nx for _ in range(R)]
    add, mul = ops.add, ops.mul

    def comb(al, k, i):
        acc, first = 0, True
        for q, a in enumerate(al):
            if a:
                v = X[k - q][i] if k - q >= 0 else V[q - k - 1][i]
                term = v if a == one else mul(a, v)
                acc = term if first else add(acc, term)
                first = False
        return acc

    def rk(tab_aT, k, u, fb):
        s_ = len(tab_aT)
        x = X[k]
        K = [fb]
        for st in range(1, s_):
            xs = []
            for i in range(nx):
                acc, first = 0, True
                for j in range(st):
                    if tab_aT[st][j]:
                        term = mul(tab_aT[st][j], K[j][i])
                        acc = term if first else add(acc, term)
                        first = False
                xs.append(add(x[i], acc) if not first else x[i])
            K.append(f(xs, u, 0.0, ops))
        out = []
        for i in range(nx):
            acc, first = 0, True
            for st in range(s_):
                if w[st] != 0.0:
                    kv = K[st][i]
                    term = kv if w[st] == 1.0 else (add(kv, kv) if w[st] == 2.0 else mul(_word(fmt, w[st]), kv))
                    acc = term if first else add(acc, term)
                    first = False
            out.append(add(x[i], mul(gT, acc)))
        return out

    def predict(k: int) -> list:
        """The explicit (predictor) formula: past states by ``pa``, derivatives by ``pc``."""
        xp = []
        for i in range(nx):
            d = mul(pc[0], F[0][i])
            for q in range(1, len(pc)):
                d = add(d, mul(pc[q], F[q][i]))
            xp.append(add(comb(pa, k, i), d))
        return xp

    for k in range(n_steps):
        x, u = X[k], U[k]
        fb = list(f(x, u, 0.0, ops))
        if k == 0:
            for q in range(R):
                F[q] = [v if start != 3 else 0 for v in fb]
                V[q] = [add(x[i], mul(vT[q], fb[i])) if start == 1 else x[i] for i in range(nx)]
        else:
            F = [None] + F[:-1]  # type: ignore[list-item]
        F[0] = fb
        if kind == 3 or (k < n_start and start == 0):
            xn = rk(aT, k, u, fb)
        elif k < n_start:
            xn = [add(x[i], mul(Tq, fb[i])) for i in range(nx)]
        elif kind == 0:
            xn = predict(k)
        else:
            xp = predict(k)
            xs = f(xp, u, 0.0, ops)
            xn = []
            for i in range(nx):
                d = mul(cc[0], xs[i])
                for q in range(1, len(cc)):
                    d = add(d, mul(cc[q], F[q - 1][i]))
                xn.append(add(comb(ca, k, i), d))
        X.append(xn)
    return np.array(X, dtype=np.int64), ops.counts()
