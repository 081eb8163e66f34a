"""The integration step in C for the records of :mod:`sdpkit.integration`.

Mirrors the loops of :mod:`sdpkit.nonlinear._loops` over the shared tables
operation for operation: the explicit Runge-Kutta tableau loop (``_k_rk``), the Adams
operator loop (``_k_operator``), the general multistep loop (``_k_lmm``: explicit
formulas and PECE pairs) and the start-up (``_k_start``: rk4, repeat, euler, zero).
Implicit formulas (trapezoid, AM-3, AM-4: a Newton solve per frame) are refused.
"""

from __future__ import annotations

from typing import Any

from ._ccode import c_double

__all__ = ["step_plan"]

RK4_NEW = """static void rk4({name}_state *s, const double *u, double *d)
{
    double k1[NX], k2[NX], k3[NX], k4[NX], xt[NX];
    int i;
    (void)d;
    rhs(s->x, u, s->p, k1);
    for (i = 0; i < NX; i++) xt[i] = s->x[i] + T_ * (0.5 * k1[i]);
    rhs(xt, u, s->p, k2);
    for (i = 0; i < NX; i++) xt[i] = s->x[i] + T_ * (0.5 * k2[i]);
    rhs(xt, u, s->p, k3);
    for (i = 0; i < NX; i++) xt[i] = s->x[i] + T_ * (1.0 * k3[i]);
    rhs(xt, u, s->p, k4);
    for (i = 0; i < NX; i++) s->x[i] = s->x[i] + T_ * 1.0 / 6.0 * (1.0 * k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + 1.0 * k4[i]);
}

"""


def _arr(v) -> list:
    return list(v)


def _weights(v) -> tuple[list[float], tuple[float, float]]:
    """A table as integer weights and a scale (num, den), v = num / den * w: the loops' own
    :func:`sdpkit.nonlinear._loops.weights`, as Python floats."""
    from ..nonlinear._loops import weights

    w, sc = weights(v)
    return [float(x) for x in w], (float(sc[0]), float(sc[1]))


def _lit(vs) -> str:
    return "{" + ", ".join(c_double(v) for v in vs) + "}"


def _tableau(m) -> dict:
    s = m.stages
    a = [[0.0] * s for _ in range(s)]
    for i, row in enumerate(m.a):
        for j, v in enumerate(row):
            a[i][j] = float(v)
    g, w = m.weights
    lines = ["    {", f"        double K[{s}][NX], xt[NX], kk[NX];",
             f"        const double gT = T_ * {c_double(float(g.numerator))} / {c_double(float(g.denominator))};", "        (void)d;"]
    for st in range(s):
        if st == 0:
            lines.append("        for (i = 0; i < NX; i++) xt[i] = s->x[i];")
        else:
            terms = "".join(f" acc += {c_double(a[st][j])} * K[{j}][i];" for j in range(st) if a[st][j] != 0.0)
            lines.append(f"        for (i = 0; i < NX; i++) {{ double acc = 0.0;{terms} xt[i] = s->x[i] + T_ * acc; }}")
        lines.append("        rhs(xt, u, s->p, kk);")
        lines.append(f"        for (i = 0; i < NX; i++) K[{st}][i] = kk[i];")
    wt = "".join(f" acc += {c_double(float(v))} * K[{st}][i];" for st, v in enumerate(w))
    lines.append(f"        for (i = 0; i < NX; i++) {{ double acc = 0.0;{wt} s->x[i] = s->x[i] + gT * acc; }}")
    lines.append("    }")
    return {"nh": 1, "nhist": 0, "npast": 0, "advance": "\n".join(lines), "uses_rk4": False}


def _startup_parts(start: int, nhist: int, rows: int) -> list[str]:
    """_k_start: the repeat/zero fill at k = 0 and the self-starting frames k < nhist."""
    parts = []
    if start in (1, 3):
        fill = "d[i]" if start == 1 else "0.0"
        parts.append(f"""    if (s->k == 0) {{
        rhs(s->x, u, s->p, d);
        for (j = 0; j < {rows}; j++) for (i = 0; i < NX; i++) s->F[j][i] = {fill};
    }}""")
    return parts


def _self_start(start: int, nhist: int) -> str:
    step = "rk4(s, u, d);" if start == 0 else "for (i = 0; i < NX; i++) s->x[i] = s->x[i] + T_ * d[i];"
    return f"""    if (s->k < {nhist}) {{
        rhs(s->x, u, s->p, d);
        for (i = 0; i < NX; i++) s->F[{nhist} - s->k][i] = d[i];
        {step}
    }} else """


def _operator(lam: list[float], start: int) -> dict:
    m = len(lam)
    nhist = 0 if start in (1, 3) else m - 1
    parts = _startup_parts(start, nhist, m)
    shift = ""
    if m > 1:
        cond = "1" if start in (1, 3) else f"s->k > {nhist}"
        shift = (f"\n        if ({cond}) {{\n            for (j = {m} - 1; j > 0; j--) for (i = 0; i < NX; i++) "
                 "s->F[j][i] = s->F[j - 1][i];\n        }")
    terms = "\n".join(f"            acc += {c_double(v)} * s->F[{j}][i];" for j, v in enumerate(lam))
    main = f"""{{
        rhs(s->x, u, s->p, d);{shift}
        for (i = 0; i < NX; i++) s->F[0][i] = d[i];
        for (i = 0; i < NX; i++) {{
            double acc = 0.0;
{terms}
            s->x[i] = s->x[i] + T_ * acc;
        }}
    }}"""
    body = (_self_start(start, nhist) if nhist > 0 else "    ") + main
    return {"nh": m, "nhist": nhist, "npast": 0, "advance": "\n".join(parts + [body]),
            "uses_rk4": start == 0 and nhist > 0}


def _lmm(pa, pb, ca, cb, mode: int, nhist: int, start: int) -> dict:
    R = max(len(pb), len(cb), len(pa) + 1, len(ca) + 1)
    if start in (1, 3):
        nhist = 0
    npast = max(len(pa), len(ca)) - 1
    parts = _startup_parts(start, nhist, R)
    cond = "1" if start in (1, 3) else f"s->k > {nhist}"

    def formula(al, be, target, fnew=None):
        """_k_formula: integer weights and a scale per table, (sum w x) * num / den, then
        acc + (T * num' / den') * ([w'_0 fnew] + sum w'_q f)."""
        (aw, (an, ad)), (bw, (bn, bd)) = _weights(al), _weights(be)
        acc = "".join(f" acc += {c_double(v)} * past(s, {q}, i);" for q, v in enumerate(aw) if v != 0.0)
        scale = "" if (an == 1.0 and ad == 1.0) else f" acc = acc * {c_double(an)} / {c_double(ad)};"
        sm = f" sm += {c_double(bw[0])} * {fnew};" if fnew is not None else ""
        sm += "".join(f" sm += {c_double(bw[q])} * s->F[{q - 1}][i];" for q in range(1, len(bw)))
        g = f"T_ * {c_double(bn)} / {c_double(bd)}"
        return (f"            double acc = 0.0, sm = 0.0;{acc}{scale}{sm}\n"
                f"            {target} = acc + ({g}) * sm;")

    if mode == 0:
        upd = f"""        for (i = 0; i < NX; i++) {{
{formula(pa, pb, "s->x[i]")}
        }}"""
    else:
        upd = f"""        {{
            double xp[NX], fp[NX];
            for (i = 0; i < NX; i++) {{
    {formula(pa, pb, "xp[i]")}
            }}
            rhs(xp, u, s->p, fp);
            for (i = 0; i < NX; i++) {{
    {formula(ca, cb, "s->x[i]", "fp[i]")}
            }}
        }}"""
    main = f"""{{
        rhs(s->x, u, s->p, d);
        if ({cond}) {{
            for (j = {R} - 1; j > 0; j--) for (i = 0; i < NX; i++) s->F[j][i] = s->F[j - 1][i];
        }}
        for (i = 0; i < NX; i++) s->F[0][i] = d[i];
{upd}
    }}"""
    body = (_self_start(start, nhist) if nhist > 0 else "    ") + main
    return {"nh": R, "nhist": nhist, "npast": max(npast, 1), "advance": "\n".join(parts + [body]),
            "uses_rk4": start == 0 and nhist > 0, "past_fn": True}


def step_plan(m: Any, startup: Any) -> dict:
    """What the C step needs for a record of sdpkit.integration (see the module docstring)."""
    from .. import integration as integ
    from ..integration import Multistep, PredictorCorrector, RungeKutta

    su = integ.resolve_startup(startup)
    start = integ.startup_code(su)
    if isinstance(m, RungeKutta):
        plan = _tableau(m)
    elif isinstance(m, Multistep) and not m.implicit and tuple(float(a) for a in m.alpha) == (1.0,):
        plan = _operator([float(b) for b in m.beta[1:]], start)
    elif isinstance(m, PredictorCorrector):
        p, c = m.predictor, m.corrector
        plan = _lmm(_arr(p.alpha), _arr(p.beta), _arr(c.alpha), _arr(c.beta), 1, int(m.startup_steps), start)
    elif isinstance(m, Multistep) and not m.implicit:
        plan = _lmm(_arr(m.alpha), _arr(m.beta), [0.0], [0.0, 0.0], 0, int(m.startup_steps), start)
    else:
        raise ValueError(f"{m.name} is implicit (a Newton solve per frame) and is not exported to C; "
                         "use an explicit formula, a predictor-corrector (milne, hamming) or a Runge-Kutta method")
    plan["startup"] = su
    plan["rk4_fn"] = RK4_NEW if plan["uses_rk4"] else ""
    plan["lambdas"] = [float(b) for b in m.beta[1:]] if isinstance(m, Multistep) and not m.implicit and \
        tuple(float(a) for a in m.alpha) == (1.0,) else []
    return plan
