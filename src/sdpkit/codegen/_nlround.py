"""Nonlinear model files in float (binary32) and fixed point: C and its emulation.

The step is :func:`sdpkit.precision.simulate_model`'s loop (the method program of
``sdpkit.precision._simulate``: explicit multistep formulas and operators with the
coefficients premultiplied by T, PECE pairs, Runge-Kutta tableaus, the start-ups),
operation for operation, each operation one of the macros ``ADD SUB MUL DIV NEG SQRT
...`` (see :mod:`sdpkit.codegen._nlops` for the right-hand side's order):

- ``float``: IEEE binary32 operators; libm functions as ``(float)f((double)a)``, the
  double result rounded once, which is what the emulation's ``ops.sin`` etc. do. The C
  is bit-identical to ``simulate_model(f, ..., format="binary32")`` where ``f`` is
  :func:`ops_function` of the model (tested over 1e5 steps).
- fixed point ``Qm.n`` (see :mod:`sdpkit.codegen._nlfixed`).

The input is held over each frame (the C sees u(k) only): Runge-Kutta stages and the
PECE corrector, which simulate_model samples at (k + c) T, agree with it for inputs
constant over the frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["export_rounded", "method_program", "method_record", "ops_function", "step_source"]


def method_record(method: Any) -> Any:
    """The integration record of ``method``: a registry name, a record, or lambdas (an
    operator; as for the nonlinear simulator, lambdas need not sum to 1 -- an ARSO result)."""
    from .. import integration as integ

    if isinstance(method, (list, tuple, np.ndarray)):
        return integ.operator([float(v) for v in method])
    return integ.get(method)


def method_program(meth: Any, T: float, rnd) -> dict:
    """The arrays of the simulator's method program (:func:`sdpkit.precision._program.method_arrays`),
    coefficients rounded by ``rnd``."""
    from ..precision._program import method_arrays

    a = method_arrays(meth, T)
    if a.kind == 2:
        raise ValueError(f"{meth.name} is implicit (an iteration per frame) and is not exported in rounded "
                         "arithmetic; use an explicit formula, a predictor-corrector or a Runge-Kutta method")
    r = {k: rnd(np.asarray(v, dtype=float)) for k, v in
         (("pa", a.pa), ("pc", a.pc), ("ca", a.ca), ("cc", a.cc), ("vT", a.vT), ("aT", a.aT))}
    return dict(kind=a.kind, R=a.R, w=a.w, gT=float(rnd(np.array([a.gT]))[0]),
                T=float(rnd(np.array([T]))[0]), **r)


def _fold(terms: list[str], zero: str) -> str:
    if not terms:
        return zero
    acc = terms[0]
    for t in terms[1:]:
        acc = f"ADD({acc}, {t})"
    return acc


def _rk(aT, w, gT_lit, lit, fresh_rhs: str) -> list[str]:
    s = aT.shape[0]
    out = ["        {", f"            real_t K[{s}][NX], xs[NX];", "            for (i = 0; i < NX; i++) K[0][i] = fb[i];"]
    for st in range(1, s):
        terms = [f"MUL({lit(aT[st, j])}, K[{j}][i])" for j in range(st) if aT[st, j] != 0.0]
        rhs = f"ADD(s->x[i], {_fold(terms, '')})" if terms else "s->x[i]"
        out.append(f"            for (i = 0; i < NX; i++) xs[i] = {rhs};")
        out.append(f"            {fresh_rhs.format(x='xs', d=f'K[{st}]')}")
    terms = []
    for st in range(s):
        if w[st] == 0.0:
            continue
        kv = f"K[{st}][i]"
        terms.append(kv if w[st] == 1.0 else (f"ADD({kv}, {kv})" if w[st] == 2.0 else f"MUL({lit(w[st])}, {kv})"))
    out.append(f"            for (i = 0; i < NX; i++) xn[i] = ADD(s->x[i], MUL({gT_lit}, {_fold(terms, lit(0.0))}));")
    out.append("        }")
    return out


def _comb(al, lit, zero: str) -> str:
    """``sum_q al[q] x(k - q)`` for state i (x(-j) from the virtual past V)."""
    terms = []
    for q, a in enumerate(al):
        if a == 0.0:
            continue
        v = "s->x[i]" if q == 0 else f"(s->k >= {q} ? s->Xp[{q - 1}][i] : s->V[{q - 1} - s->k][i])"
        terms.append(v if a == 1.0 else f"MUL({lit(a)}, {v})")
    return _fold(terms, zero)


def _dsum(c, lit, rows: str = "s->F[{q}][i]") -> str:
    d = f"MUL({lit(c[0])}, {rows.format(q=0)})"
    for q in range(1, c.size):
        d = f"ADD({d}, MUL({lit(c[q])}, {rows.format(q=q)}))"
    return d


def step_source(prog: dict, start: int, n_start: int, lit) -> tuple[str, int]:
    """The body of ``NAME_step`` after ``fb = f(x(k), u(k))``; returns (text, past rows)."""
    kind, R = prog["kind"], prog["R"]
    zero = lit(0.0)
    fresh = "rhs(s, {x}, u, {d});"
    L = ["    if (s->k == 0) {", "        for (q = 0; q < R_; q++) for (i = 0; i < NX; i++) {",
         f"            s->F[q][i] = {'fb[i]' if start != 3 else zero};", "            s->V[q][i] = s->x[i];", "        }"]
    if start == 1:
        for q in range(R):
            L.append(f"        for (i = 0; i < NX; i++) s->V[{q}][i] = ADD(s->x[i], MUL({lit(prog['vT'][q])}, fb[i]));")
    L += ["    } else {", "        for (q = R_ - 1; q > 0; q--) for (i = 0; i < NX; i++) s->F[q][i] = s->F[q - 1][i];",
          "    }", "    for (i = 0; i < NX; i++) s->F[0][i] = fb[i];"]
    if kind == 3:
        L += _rk(prog["aT"], prog["w"], lit(prog["gT"]), lit, fresh)
    else:
        if n_start > 0:
            L.append(f"    if (s->k < {n_start}) {{")
            if start == 0:  # the program's tableau is RK4's for every non-RK method
                L += _rk(prog["aT"], prog["w"], lit(prog["gT"]), lit, fresh)
            else:
                L.append(f"        for (i = 0; i < NX; i++) xn[i] = ADD(s->x[i], MUL({lit(prog['T'])}, fb[i]));")
            L.append("    } else {")
        ind = "    " if n_start > 0 else ""
        if kind == 0:
            L.append(f"{ind}    for (i = 0; i < NX; i++) xn[i] = ADD({_comb(prog['pa'], lit, zero)}, {_dsum(prog['pc'], lit)});")
        else:
            cc = prog["cc"]
            d = f"MUL({lit(cc[0])}, xs[i])"
            for q in range(1, cc.size):
                d = f"ADD({d}, MUL({lit(cc[q])}, s->F[{q - 1}][i]))"
            L += [f"{ind}    {{", f"{ind}        real_t xp[NX], xs[NX];",
                  f"{ind}        for (i = 0; i < NX; i++) xp[i] = ADD({_comb(prog['pa'], lit, zero)}, {_dsum(prog['pc'], lit)});",
                  f"{ind}        rhs(s, xp, u, xs);",
                  f"{ind}        for (i = 0; i < NX; i++) xn[i] = ADD({_comb(prog['ca'], lit, zero)}, {d});",
                  f"{ind}    }}"]
        if n_start > 0:
            L.append("    }")
    npast = max(prog["pa"].size, prog["ca"].size) - 1
    return "\n".join(L), npast


def ops_function(impl: Any, pvals, nx: int, name: str = "f", const=None):
    """The model as ``f(x, u, t, ops)`` for :func:`sdpkit.precision.simulate_model`, every
    operation through ``ops`` in the order of the exported C (a Python function; the
    precision package compiles it with numba)."""
    import math

    from ._nlops import rhs_program

    fixed = const is not None  # fixed point: constants are words, every function an ops method
    temps, ders, _ = rhs_program(impl, pvals, "py", const or (lambda v: f"ops.store({float(v)!r})"), plain_funcs=fixed)
    lines = [f"def {name}(x, u, t, ops):"]
    lines += [f"    {t} = {e}" for t, e in temps]
    lines.append(f"    d = [0] * {nx}" if fixed else f"    d = np.empty({nx})")
    lines += [f"    d[{i}] = {e}" for i, e in enumerate(ders)]
    lines.append("    return d")
    src = "\n".join(lines) + "\n"
    ns: dict = {"np": np, "math": math}
    exec(compile(src, f"<sdpkit.codegen ops function of {name}>", "exec"), ns)  # noqa: S102 - our own generated code
    fn = ns[name]
    fn.__sdpkit_source__ = src
    return fn


_FLOAT_OPS = """#define ADD(a, b) ((a) + (b))
#define SUB(a, b) ((a) - (b))
#define MUL(a, b) ((a) * (b))
#define DIV(a, b) ((a) / (b))
#define NEG(a) (-(a))
#define SQRT(a) sqrtf(a)
#define ABS(a) fabsf(a)
#define POW(a, b) ((float)pow((double)(a), (double)(b)))
#define ATAN2(a, b) ((float)atan2((double)(a), (double)(b)))
"""
_LIBM1 = ("SIN", "COS", "TAN", "EXP", "LOG", "TANH", "ATAN", "ASIN", "ACOS", "SINH", "COSH")


def _float_helpers(used: set) -> str:
    out = [_FLOAT_OPS] + [f"#define {f}(a) ((float){f.lower()}((double)(a)))" for f in _LIBM1]
    if "SGN" in used:
        out.append("static float SGN(float a) { return a > 0.0f ? 1.0f : (a < 0.0f ? -1.0f : a); }")
    if "MIN" in used:
        out.append("static float MIN(float a, float b) { return b < a ? b : a; }")
    if "MAX" in used:
        out.append("static float MAX(float a, float b) { return b > a ? b : a; }")
    return "\n".join(out) + "\n"


def export_rounded(model: Any, a: Any, *, name: str, T: float, method: Any, startup: Any):
    """C99 for a model file in binary32 (``a.kind == "float"``) or fixed point."""
    from .. import integration as integ
    from ._ccode import CCode, c_double, c_float
    from ._linear import common_header
    from ._nlops import rhs_program

    meth = method_record(method)
    su = integ.resolve_startup(startup)
    start = integ.STARTUPS[su]
    n_start = int(meth.startup_steps) if su in ("rk4", "euler") and not isinstance(meth, integ.RungeKutta) else 0
    impl = model._impl
    nx, nu, npar = len(model.states), len(model.inputs), len(model.parameters)
    pvals = [float(v) for v in model.parameters.values()]
    if a.kind == "float":
        def rnd(v):
            return np.asarray(v, dtype=float).astype(np.float32).astype(float)

        lit = c_float
        ctype, helpers_of = "float", _float_helpers
        order = ["IEEE binary32: every operation of simulate_model(format='binary32') in its order,",
                 "libm functions as (float)f((double)a); -ffp-contract=off, FLT_EVAL_METHOD == 0."]
    else:
        from ._nlfixed import fixed_helpers, fixed_literal, fixed_round

        def rnd(v):
            return fixed_round(a.fixed, v)

        def lit(v):
            return fixed_literal(a.fixed, v)

        ctype = "int32_t"

        def helpers_of(used):
            return fixed_helpers(name, a.fixed, used)

        order = [f"fixed point {a.fixed.name} in int32_t words (value = word * 2^-{a.fixed.n}), every operation",
                 "rounded to nearest (ties to even) and saturated as sdpkit.codegen._nlfixed documents."]
    prog = method_program(meth, float(T), rnd)
    temps, ders, used = rhs_program(impl, pvals, "c", lit)
    body, npast = step_source(prog, start, n_start, lit)
    R = prog["R"]
    N = name.upper()
    lo, hi = np.asarray(model.lower, float), np.asarray(model.upper, float)
    checks = []
    for i in range(nx):
        cond = ["v != v"] if a.kind == "float" else []
        for bound, op in ((hi[i], "<="), (lo[i], ">=")):
            if np.isfinite(bound) and (a.kind == "float" or abs(bound) < a.fixed.max):
                cond.append(f"!(v {op} {lit(bound)})")
        if cond:
            checks.append(f"    {{ const real_t v = s->x[{i}]; if ({' || '.join(cond)}) s->fault = 1; }}")
    prov = [f"nonlinear model: {model.name}", f"states: {', '.join(model.states)}",
            f"inputs: {', '.join(model.inputs) or '(none)'}",
            f"method: {meth.name}, startup {su} ({n_start} start-up frames)", f"T = {float(T)!r} s",
            "right-hand side: sympy.cse, each operation in the order of sdpkit.codegen._nlops",
            "integrator: the loop of sdpkit.precision.simulate_model (input held over each frame)"]
    prov += [f"  {k}' = {v}" for k, v in model.equations.items()]
    head = common_header(name, a, "nonlinear simulation model", prov, order)
    counters = "    uint64_t n_inexact, n_underflow, n_saturated, n_wrapped; /* event counts */\n" if a.kind == "fixed" else ""
    header = f"""{head}
#ifndef {N}_H
#define {N}_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {{
#define {N}_RESTRICT
#else
#define {N}_RESTRICT restrict
#endif

#define {N}_T {c_double(float(T))} /* frame time, s */
#define {N}_METHOD "{meth.name}"
#define {N}_STARTUP "{su}"
#define {N}_NU {nu} /* inputs: {', '.join(model.inputs)} */
#define {N}_NY {nx} /* outputs: the state at the frame's start */
#define {N}_NX {nx} /* states: {', '.join(model.states)} */
#define {N}_NP {npar} /* parameters (constants of the code) */
#define {N}_ARITH "{a.label}"

typedef {ctype} {name}_real;

typedef struct {{
    {name}_real x[{nx}];          /* state x(k) */
    {name}_real F[{R}][{nx}];     /* derivative history, row q = x'(k - q) */
    {name}_real V[{R}][{nx}];     /* the start-up's virtual past x(-1 - q) */
    {name}_real Xp[{max(npast, 1)}][{nx}]; /* past states x(k - 1 - j) */
{counters}    long k;                    /* frames done */
    int fault;                 /* 1 once a state left its limits (or was not finite) */
}} {name}_state;

/* initial (trimmed) state, empty history{", counters zero" if a.kind == "fixed" else ""} */
void {name}_init({name}_state *s);
/* state from x0 (NX values), or the initial state when x0 is NULL; start-up again */
void {name}_reset({name}_state *s, const {name}_real *x0);
/* one frame: y = x(k), then the state advanced to k+1 with the input u(k) held */
void {name}_step({name}_state *{N}_RESTRICT s, const {name}_real *{N}_RESTRICT u, {name}_real *{N}_RESTRICT y);

#ifdef __cplusplus
}}
#endif

#endif /* {N}_H */
"""
    x0 = "\n".join(f"    s->x[{i}] = {lit(v)}; /* {k} */" for i, (k, v) in enumerate(zip(model.states, model.initial)))
    rhs_body = "\n".join([f"    const real_t {t} = {e};" for t, e in temps] + [f"    d[{i}] = {e};" for i, e in enumerate(ders)])
    past = ("    for (i = 0; i < NX; i++) {\n" + "".join(f"        s->Xp[{j}][i] = s->Xp[{j - 1}][i];\n" for j in range(npast - 1, 0, -1))
            + "        s->Xp[0][i] = s->x[i];\n    }\n") if npast > 0 else ""
    zero_counts = ("    s->n_inexact = 0;\n    s->n_underflow = 0;\n    s->n_saturated = 0;\n    s->n_wrapped = 0;\n"
                   if a.kind == "fixed" else "")
    fe = ("#include <float.h>\n#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0\n"
          "#error \"the operation order needs FLT_EVAL_METHOD == 0 (e.g. SSE2 on x86, any 64-bit ARM)\"\n#endif\n"
          if a.kind == "float" else "")
    source = f"""{common_header(name, a, "nonlinear simulation model", prov[:5], [])}
#include <math.h>
{fe}#include "{name}.h"

#define NX {nx}
#define R_ {R}
typedef {name}_real real_t;

{helpers_of(used)}
/* x' = f(x, u): sympy.cse, every operation in the order of sdpkit.codegen._nlops */
static void rhs({name}_state *s, const real_t *x, const real_t *u, real_t *d)
{{
    (void)s; (void)x; (void)u;
{rhs_body}
}}

void {name}_reset({name}_state *s, const {name}_real *x0)
{{
    int i, q;
{x0}
    if (x0 != 0) for (i = 0; i < NX; i++) s->x[i] = x0[i];
    for (q = 0; q < R_; q++) for (i = 0; i < NX; i++) {{ s->F[q][i] = 0; s->V[q][i] = 0; }}
    for (q = 0; q < {max(npast, 1)}; q++) for (i = 0; i < NX; i++) s->Xp[q][i] = 0;
    s->k = 0;
    s->fault = 0;
}}

void {name}_init({name}_state *s)
{{
{zero_counts}    {name}_reset(s, 0);
}}

void {name}_step({name}_state *{N}_RESTRICT s, const {name}_real *{N}_RESTRICT u, {name}_real *{N}_RESTRICT y)
{{
    real_t fb[NX], xn[NX];
    int i, q;
    (void)q;
    for (i = 0; i < NX; i++) y[i] = s->x[i];
    rhs(s, s->x, u, fb);
{body}
{past}    for (i = 0; i < NX; i++) s->x[i] = xn[i];
{chr(10).join(checks)}
    s->k++;
}}
"""
    info = {"nu": nu, "ny": nx, "nx": nx, "form": "nonlinear", "method": meth.name, "T": float(T), "order": nx,
            "arith": a.label, "startup": su, "states": list(model.states), "inputs": list(model.inputs),
            "libm": sorted(f for f in used if f in _LIBM1 or f in ("POW", "ATAN2"))}
    return CCode(name, header, source, a, info=info, needs_libm=True)
