"""The start-up of a linear multistep model in the exported C (double only).

A multistep model (AB-k, AM-k, trapezoid, Milne, Hamming, delayed Tustin) needs a
history before its formula can run. ``DiscreteModel.simulate`` builds it as the
registry's ``startup=`` option says (:mod:`sdpkit.integration._startup`; the engine is
:mod:`sdpkit._stepping`), and the exported code does the same, frame for frame:

- ``"rk4"`` / ``"euler"``: the first ``H = model.history.startup_steps`` frames are
  classical RK4 (the held-input map ``x+ = Phi x + G u`` of
  :func:`sdpkit.integration._linear.rk_linear_maps`) or forward-Euler steps on the
  continuous plant ``x' = A x + B u``, with outputs ``y = C x + D u``; at frame ``H`` the
  model state is built from the states and derivatives so computed
  (``HistoryLayout.state``: ``xd = h - B1 u(H)``), and the z-form takes over;
- ``"zero"`` / ``"repeat"``: the model state is built at frame 0 from ``f = 0`` /
  ``f = A x(0) + B u(0)`` (``x(-j) = x(0) - j T f``).

The plant's matrices and the maps are literals; the sums run left to right over the
nonzero terms. ``simulate``'s compiled start-up (:mod:`sdpkit._startup_kernels`) does the
same operations in the same order, and the z-form frames after them run the operations of
``simulate``'s state-space kernel, so with ``-ffp-contract=off`` the exported code and
``simulate`` agree to the last bit (tests/codegen/test_codegen_startup.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ._ccode import c_double

__all__ = ["StartupCode", "startup_code"]


@dataclass(frozen=True)
class StartupCode:
    """The C pieces of a start-up: struct ``fields``, ``reset`` body, the ``step``
    prologue, the header's ``defines``, the source's ``macros``; ``nx0`` plant states."""

    fields: str
    reset: str
    step: str
    defines: dict[str, str]
    macros: str
    nx0: int


def _sum(dst: str, rows: list[tuple[np.ndarray, list[str]]], i: int, first: str | None = None) -> str:
    """``dst = [first +] sum of M[i, j] * v_j`` over the nonzero terms, left to right."""
    terms = [] if first is None else [first]
    for M, vs in rows:
        for j, v in enumerate(vs):
            c = float(M[i, j])
            if c == 0.0:
                continue
            terms.append(v if c == 1.0 else f"{'(' + c_double(c) + ')' if c < 0 else c_double(c)} * {v}")
    return f"{dst} = {' + '.join(terms) if terms else '0.0'};"


def startup_code(model: Any, startup: str) -> StartupCode:
    """C for the start-up ``startup`` (a canonical registry name) of multistep ``model``."""
    from ..integration import REGISTRY
    from ..integration._linear import rk_linear_maps

    lay = model.history
    sysm = model.system
    A, B, C, D = (np.asarray(getattr(sysm, k), dtype=float) for k in ("A", "B", "C", "D"))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    H = int(lay.startup_steps) if startup in ("rk4", "euler") else 0
    P, Q = int(lay.past_states), int(lay.past_derivatives)
    T = float(model.T)
    B1 = np.asarray(lay.B1, dtype=float).reshape(model.order, m)
    u = [f"u[{j}]" for j in range(m)]
    pre: list[str] = []
    if H > 0:
        xk = [f"x[{j}]" for j in range(n)]
        pre += ["    if (s->k < SU_H) { /* a start-up frame on the continuous plant */",
                "        const double *x = s->xs[s->k];",
                "        double *xn = s->xs[s->k + 1];"]
        pre += [f"        {_sum(f'y[{i}]', [(C, xk), (D, u)], i)}" for i in range(p)]
        pre += [f"        {_sum(f's->fs[s->k][{i}]', [(A, xk), (B, u)], i)}" for i in range(n)]
        if startup == "rk4":
            rk4 = REGISTRY["rk4"]
            Phi, gammas = rk_linear_maps(A, B, T, rk4)
            for i in range(n):
                pre.append(f"        {_sum(f'xn[{i}]', [(Phi, xk)], i)}")
                for _c, G in gammas:  # the input held over the frame: every stage sees u(k)
                    pre.append(f"        {_sum(f'xn[{i}]', [(np.asarray(G, float), u)], i, first=f'xn[{i}]')}")
        else:
            pre += [f"        xn[{i}] = x[{i}] + {c_double(T)} * s->fs[s->k][{i}];" for i in range(n)]
        pre += ["        s->k++;", "        return;", "    }"]
    # building the model state: h = [x(H), x(H-1).. x(H-P), f(H-1).. f(H-Q)], xd = h - B1 u(H)
    build = ["    if (s->k == SU_H && !s->built) { /* the model state from the history */",
             "        double h[SU_NXD];"]
    if H == 0:
        build.append("        double f0[SU_N];")
        if P == 0 and Q == 0:
            build.append("        (void)f0;")
        if startup == "repeat":
            build += [f"        {_sum(f'f0[{i}]', [(A, [f's->xs[0][{j}]' for j in range(n)]), (B, u)], i)}"
                      for i in range(n)]
        else:
            build += [f"        f0[{i}] = 0.0;" for i in range(n)]
        for j in range(P + 1):
            for i in range(n):
                build.append(f"        h[{j * n + i}] = s->xs[0][{i}]" +
                             (f" - {c_double(j * T)} * f0[{i}];" if j else ";"))
        for q in range(Q):
            for i in range(n):
                build.append(f"        h[{(P + 1 + q) * n + i}] = f0[{i}];")
    else:
        for j in range(P + 1):
            src = max(H - j, 0)
            for i in range(n):
                build.append(f"        h[{j * n + i}] = s->xs[{src}][{i}];")
        for q in range(1, Q + 1):
            for i in range(n):
                build.append(f"        h[{(P + q) * n + i}] = " + (f"s->fs[{H - q}][{i}];" if H - q >= 0 else "0.0;"))
    nxd = n * (1 + P + Q)
    for i in range(model.order):
        terms = [f"h[{i}]"] if i < nxd else []
        for j in range(m):
            c = -float(B1[i, j])
            if c != 0.0:
                terms.append(f"{'(' + c_double(c) + ')' if c < 0 else c_double(c)} * u[{j}]")
        build.append(f"        s->x[{i}] = {' + '.join(terms) if terms else '0.0'};")
    build += ["        s->built = 1;", "    }"]
    fields = (f"    double xs[{H + 1}][{n}]; /* start-up: plant states x(0..H) */\n"
              f"    double fs[{max(H, 1)}][{n}]; /* start-up: plant derivatives f(0..H-1) */\n"
              "    long k; /* frames done (counts up to the start-up's end) */\n"
              "    int built; /* 1 once the model state was built from the history */\n")
    reset = (f"    for (i = 0; i < {n}; i++) {{\n"
             "        s->xs[0][i] = (x0 != 0) ? x0[i] : 0.0;\n    }\n"
             "    s->k = 0;\n    s->built = 0;\n")
    defines = {"STARTUP": f'"{startup}" /* history from {"RK4" if startup == "rk4" else startup} frames on the plant */',
               "STARTUP_FRAMES": f"{H} /* frames before the multistep formula runs */",
               "NX0": f"{n} /* NAME_reset takes the continuous plant state x(0) (NX0 values) */"}
    prologue = "\n".join([f"#define SU_H {H}", f"#define SU_N {n}", f"#define SU_NXD {max(nxd, 1)}"])
    body = "\n".join(pre + build) + "\n    if (s->k < SU_H + 1) s->k++;\n"
    return StartupCode(fields, reset, body, defines, prologue, n)
