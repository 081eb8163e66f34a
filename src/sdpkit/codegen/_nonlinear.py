"""C99 for a nonlinear model file integrated by an operator at frame time T.

The right-hand side is printed by sympy's C99 printer from the same common-subexpression
elimination (``sympy.cse``) as the compiled Python right-hand side of
:mod:`sdpkit.nonlinear` (integer powers as numba evaluates ``x**n``: by squaring, so
``x**3`` is ``x*(x*x)``, not ``pow(x, 3)``); the integration step follows the loops of
:mod:`sdpkit.nonlinear._integrators` operation for operation:

- operator family ``x(k+1) = x(k) + T sum_j lambda_j x'(k-j)`` (forward difference,
  AB-2..AB-5, delayed Tustin, any lambdas an ARSO run found), the derivative history in
  the state struct; start-up ``rk4`` (the first N-1 frames are RK4 steps), ``steady``
  (history filled with f(x(0), u(0))) or ``euler``;
- ``rk-2`` (Heun) and ``rk-4``.

Outputs: ``y = x(k)``, the state at the start of the frame (``NAME_NY == NAME_NX``).
Parameters live in the state struct (``s->p``, set by ``NAME_init``, changeable).
``s->fault`` becomes 1 when a state leaves the model's limits or is not finite (the
simulator's abort condition). Double precision only; the code needs libm (``-lm``).
Milne (``milne-reynolds``) and Hamming predictor-correctors (PECE) keep x(0) and the
three past states in the struct as well.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import positive_number
from ._ccode import Arith, CCode, arith_spec, c_double, check_name
from ._linear import common_header
from ._nonlinear_steps import step_plan

__all__ = ["export_nonlinear"]

def _printer(prefix_of):
    from sympy.printing.c import C99CodePrinter

    class _P(C99CodePrinter):
        def _print_Symbol(self, expr):
            return prefix_of.get(expr, super()._print_Symbol(expr))

        def _print_Pow(self, expr):
            # integer powers as numba computes x**n (exponentiation by squaring), not pow()
            e = expr.exp
            if e.is_Integer and 1 <= abs(int(e)) <= 64:
                n = abs(int(e))
                a = f"({self._print(expr.base)})"
                r = None
                while True:
                    if n & 1:
                        r = a if r is None else f"({r} * {a})"
                    n >>= 1
                    if not n:
                        break
                    a = f"({a} * {a})"
                return r if int(e) > 0 else f"(1.0 / {r})"
            return super()._print_Pow(expr)

    return _P()


def _rhs_lines(impl, printer) -> list[str]:
    import sympy as sp

    repl, red = sp.cse(impl.exprs, symbols=sp.numbered_symbols("_c"))
    lines = []
    for sym, e in repl:
        lines.append(f"    const double {printer.doprint(sym)} = {printer.doprint(e)};")
    for i, e in enumerate(red):
        lines.append(f"    d[{i}] = {printer.doprint(sp.Float(e) if e.is_number else e)};")
    return lines


def export_nonlinear(model: Any, arith: Any = "double", *, name: str = "model", T: Any = None, method: Any = "ab2",
                     startup: str = "rk4") -> CCode:
    """C99 for ``model`` (a NonlinearModel from a model file) with ``method`` at ``T``."""
    import sympy as sp

    from ..nonlinear._integrators import integrator

    name = check_name(name)
    a: Arith = arith_spec(arith)
    impl = getattr(model, "_impl", None)
    if impl is None or not hasattr(impl, "exprs"):
        raise ValueError("only nonlinear models from a model file (load_model) can be exported: "
                         "a Python callable has no symbolic right-hand side")
    Tv = positive_number(T, "T")
    if a.kind != "double":  # the loop of sdpkit.precision.simulate_model, in rounded arithmetic
        from ._nlround import export_rounded

        return export_rounded(model, a, name=name, T=Tv, method=method, startup=startup)
    m = integrator(method)  # a record of sdpkit.integration (the registry is closed)
    plan = step_plan(m, startup)
    startup = plan["startup"]
    nx, nu, npar = len(model.states), len(model.inputs), len(model.parameters)
    prefix = {}
    for i, s in enumerate(impl.syms_x):
        prefix[s] = f"x[{i}]"
    for i, s in enumerate(impl.syms_u):
        prefix[s] = f"u[{i}]"
    for i, s in enumerate(impl.syms_p):
        prefix[s] = f"p[{i}]"
    for k in range(400):
        prefix[sp.Symbol(f"_c{k}")] = f"c{k}"
    printer = _printer(prefix)
    rhs = _rhs_lines(impl, printer)
    N = name.upper()
    lam = tuple(plan["lambdas"])
    npast = int(plan["npast"])
    pc = npast > 0
    nh = int(plan["nh"])
    kind = getattr(m, "kind", "")
    lo, hi = np.asarray(model.lower, float), np.asarray(model.upper, float)
    prov = [f"nonlinear model: {model.name}", f"states: {', '.join(model.states)}",
            f"inputs: {', '.join(model.inputs) or '(none)'}",
            f"method: {m.name} ({kind}{', lambdas ' + ' '.join(repr(v) for v in lam) if lam else ''}), startup {startup}",
            f"T = {Tv!r} s", "right-hand side: sympy C99 printer after sympy.cse, as the compiled Python rhs",
            "integrator: the loops of sdpkit.nonlinear._integrators over the tables of sdpkit.integration"]
    prov += [f"  {k}' = {v}" for k, v in model.equations.items()]
    order = ["binary64, operations in the order of sdpkit.nonlinear._integrators' loops; -ffp-contract=off"]
    head = common_header(name, a, "nonlinear simulation model", prov, order)
    params = "\n".join(f"    s->p[{i}] = {c_double(v)}; /* {k} */" for i, (k, v) in enumerate(model.parameters.items()))
    x0 = "\n".join(f"    s->x[{i}] = {c_double(v)}; /* {k} */" for i, (k, v) in enumerate(zip(model.states, model.initial)))
    checks = []
    for i in range(nx):
        cond = ["v - v != 0.0"]
        if np.isfinite(lo[i]):
            cond.insert(0, f"!(v >= {c_double(lo[i])})")
        if np.isfinite(hi[i]):
            cond.insert(0, f"!(v <= {c_double(hi[i])})")
        if not np.isfinite(lo[i]) and not np.isfinite(hi[i]):
            cond.insert(0, "v != v")
        checks.append(f"    {{ const double v = s->x[{i}]; if ({' || '.join(cond)}) s->fault = 1; }}")
    pc_fields = (f"    double X0[{nx}];           /* x(0), for the start-up's back extrapolation */\n"
                 f"    double Xp[{max(npast, 1)}][{nx}];        /* past states x(k-1), x(k-2), ... */\n" if pc else "")
    header = f"""{head}
#ifndef {N}_H
#define {N}_H

#ifdef __cplusplus
extern "C" {{
#define {N}_RESTRICT
#else
#define {N}_RESTRICT restrict
#endif

#define {N}_T {c_double(Tv)} /* frame time, s */
#define {N}_METHOD "{m.name}"
#define {N}_STARTUP "{startup}"
#define {N}_NU {nu} /* inputs: {', '.join(model.inputs)} */
#define {N}_NY {nx} /* outputs: the state at the frame's start */
#define {N}_NX {nx} /* states: {', '.join(model.states)} */
#define {N}_NP {npar} /* parameters */
#define {N}_NHIST {nh} /* derivative history rows */
#define {N}_ARITH "double"

typedef double {name}_real;

typedef struct {{
    double x[{nx}];            /* state */
    double F[{nh}][{nx}];      /* derivative history, row j = x'(k - j) */
{pc_fields}    double p[{max(npar, 1)}];  /* parameters */
    long k;                    /* frames done */
    int fault;                 /* 1 once a state left its limits or was not finite */
}} {name}_state;

/* initial (trimmed) state, parameters, empty history */
void {name}_init({name}_state *s);
/* state from x0 (NX values), or the initial state when x0 is NULL; start-up again */
void {name}_reset({name}_state *s, const double *x0);
/* one frame: y = x(k), then the state advanced to k+1 with the input u(k) held */
void {name}_step({name}_state *{N}_RESTRICT s, const double *{N}_RESTRICT u, double *{N}_RESTRICT y);

#ifdef __cplusplus
}}
#endif

#endif /* {N}_H */
"""
    advance = plan["advance"]
    rhs_body = "\n".join(rhs)
    pc_shift = ("    for (i = 0; i < NX; i++) {\n"
                + "".join(f"        s->Xp[{j}][i] = s->Xp[{j - 1}][i];\n" for j in range(npast - 1, 0, -1))
                + "        s->Xp[0][i] = y[i];\n    }" if pc else "")
    pc_reset = ("    for (i = 0; i < NX; i++) {\n        s->X0[i] = s->x[i];\n"
                + "".join(f"        s->Xp[{j}][i] = 0.0;\n" for j in range(npast)) + "    }\n" if pc else "")
    rk4_fn = plan["rk4_fn"].replace("{name}", name)
    if plan.get("past_fn"):
        rk4_fn += (f"/* x_i(k - j); before t = 0 the start-up's past (x(0) moved back along the oldest row) */\n"
                   f"static double past(const {name}_state *s, int j, int i)\n{{\n"
                   f"    if (s->k - j >= 0) return j == 0 ? s->x[i] : s->Xp[j - 1][i];\n"
                   f"    return s->X0[i] - (double)(j - s->k) * T_ * s->F[{nh} - 1][i];\n}}\n\n")
    source = f"""{common_header(name, a, "nonlinear simulation model", prov[:5], [])}
#include <math.h>
#include <float.h>
#include "{name}.h"
#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
#error "the operation order needs FLT_EVAL_METHOD == 0 (e.g. SSE2 on x86, any 64-bit ARM)"
#endif

#define NX {nx}
#define NH {nh}
#define T_ {N}_T

/* x' = f(x, u; p), generated by sympy (C99 printer, common subexpressions eliminated) */
static void rhs(const double *x, const double *u, const double *p, double *d)
{{
    (void)x; (void)u; (void)p;
{rhs_body}
}}

{rk4_fn}void {name}_reset({name}_state *s, const double *x0)
{{
    int i, j;
{x0}
    if (x0 != 0) for (i = 0; i < NX; i++) s->x[i] = x0[i];
    for (j = 0; j < NH; j++) for (i = 0; i < NX; i++) s->F[j][i] = 0.0;
{pc_reset}    s->k = 0;
    s->fault = 0;
}}

void {name}_init({name}_state *s)
{{
{params}
    {name}_reset(s, 0);
}}

void {name}_step({name}_state *{N}_RESTRICT s, const double *{N}_RESTRICT u, double *{N}_RESTRICT y)
{{
    double d[NX];
    int i, j;
    (void)j;
    for (i = 0; i < NX; i++) y[i] = s->x[i];
{advance}
{pc_shift}
{chr(10).join(checks)}
    s->k++;
}}
"""
    info = {"nu": nu, "ny": nx, "nx": nx, "form": "nonlinear", "method": m.name, "T": Tv, "order": nx,
            "arith": "double", "startup": startup, "states": list(model.states), "inputs": list(model.inputs),
            "lambdas": list(lam)}
    return CCode(name, header, source, a, info=info, needs_libm=True)
