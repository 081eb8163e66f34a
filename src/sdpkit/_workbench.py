"""The ``[study]`` table of a project file: the LTI workbench study and its report sections.

Keys of ``[study]``:

- ``methods``: names, or inline tables ``{label = "tustin-1", method = "tustin", prewarp = 1.0}``;
- ``periods``: a list of seconds, or ``{start, stop, count, spacing = "log" | "linear"}``;
- ``inputs``: inline tables ``{kind = "step" | "ramp" | "sine" | "polynomial" | "csv" | "sum", ...}``;
- ``indices``: error index names (default ``["mse"]``), see :mod:`sdpkit.metrics`;
- ``t_final``: horizon in seconds (default 10);
- ``reference``: ``"exact"`` (default) or ``"rk4"`` (the report's ideal);
- ``response_period``: the period of the response, Bode, frequency-error and pole-zero plots
  (default: the largest period); ``listing_period``: the period of the coefficient listing
  (default: ``response_period``);
- ``budget``: an error budget per index, e.g. ``{ mse = 1e-4 }``: the report opens with the
  largest T meeting it per method and input (:mod:`sdpkit.budget`);
- ``frequency``: a frequency of interest in rad/s for the phase delay and the frequency-domain
  error indices (default: the first sine input's frequency, else 1 rad/s);
- ``controller``: close the loop around ``[system]`` (see :mod:`sdpkit.loops`): a system table
  (``num``/``den``, ``zeros``/``poles``/``gain`` or ``A``/``B``/``C``/``D``) for a continuous
  controller discretized with the plant; add ``discrete = "tustin"`` (any method) for a digital
  controller obtained from it at every T (a sampled-data loop), or give ``num``/``den`` in
  descending powers of z with ``T = ...`` for a digital controller valid at that period;
- ``loop``: ``{ feedback = "unity", inputs = ["reference", "disturbance"] }`` (default: unity
  feedback, reference input only);
- ``frame_delay``: every model's output used that many frames late (a real-time
  simulator's computation delay, measured with the rest; each record's note gives the phase
  error at ``frequency``; see :mod:`sdpkit.delays`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np

from ._schema import TableReader
from ._validate import as_list
from .diagnostics import SdpkitWarning
from .errors import ConfigError
from .metrics import frequency_errors, step_info
from .reference import reference
from .report import Answer, FigureItem, Section, Table, prepare_figures
from .signals import Sine, signal_from_spec, step
from .study import TOTAL, check_method_options, method_specs, sweep

_KEYS = {"methods", "periods", "inputs", "indices", "t_final", "reference", "response_period", "listing_period",
         "budget", "frequency", "controller", "loop", "frame_delay"}


#: the most periods a [study] may sweep (checked before any is made)
MAX_PERIODS = 10_000


def read_periods(r: TableReader, key: str, default: list[float]) -> list[float]:
    """``key`` of ``r``: a number or list of seconds, or ``{start, stop, count, spacing}``."""
    if isinstance(r.table.get(key), Mapping):
        g = r.sub(key)
        assert g is not None
        g.only({"start", "stop", "count", "spacing"})
        a = g.number("start", positive=True, required="the shortest period (s)")
        b = g.number("stop", positive=True, required="the longest period (s)")
        n = g.integer("count", lo=1, hi=MAX_PERIODS, required="how many periods")
        spacing = g.choice("spacing", ["log", "linear"], default="log")
        if not b > a:
            raise g.fail("stop", f"must be > start = {a:g}, got {b!r}")
        return list(np.geomspace(a, b, n) if spacing == "log" else np.linspace(a, b, n))
    if isinstance(r.table.get(key), (int, float)) and not isinstance(r.table.get(key), bool):
        return [r.number(key, positive=True)]
    return r.numbers(key, positive=True, most=MAX_PERIODS, default=default, what="periods in seconds")


def parse_periods(v: Any, where: str) -> list[float]:
    """A list of periods, or ``{start, stop, count, spacing}`` (:func:`read_periods` on a value;
    errors are ``ValueError`` worded ``[where] problem``)."""
    return read_periods(TableReader({where: v}, "", lambda key, problem: ValueError(f"[{key}] {problem}")),
                        where, [])


def parse_loop(plant, controller: TableReader, loop: TableReader | None):
    """A :class:`sdpkit.loops.ClosedLoop` from the ``[study.controller]`` and ``[study.loop]`` tables."""
    from .loops import ClosedLoop, Controller
    from .project import system_from_table

    Tc = controller.number("T", positive=True, default=None)
    if Tc is not None:  # a digital controller valid at Tc
        controller.only({"T", "num", "den"})
        num = controller.numbers("num", required="the numerator in descending powers of z", what="coefficients")
        den = controller.numbers("den", required="the denominator in descending powers of z", what="coefficients")
        try:
            ctrl = Controller((num, den), T=Tc)
        except ValueError as exc:
            raise controller.fail("", str(exc)) from None
    else:
        discrete = controller.string("discrete", default=None, what="a method name")
        opts = controller.value("options", lambda v: dict(TableReader(v, "", controller.error).table), default={})
        c = {k: v for k, v in controller.table.items() if k not in ("discrete", "options")}
        try:
            ctrl = Controller(system_from_table(c, error=controller.error, name=controller.name),
                              discrete=discrete, options=opts)
        except ConfigError:
            raise
        except ValueError as exc:
            raise controller.fail("", str(exc)) from None
    inputs: list[str] = ["reference"]
    if loop is not None:
        loop.only({"feedback", "inputs"})
        loop.choice("feedback", ["unity"], default="unity")
        inputs = loop.strings("inputs", default=inputs, single=True, most=10, what="loop inputs")
    try:
        return ClosedLoop(plant, ctrl, tuple(inputs))
    except ValueError as exc:
        raise (loop or controller).fail("inputs" if loop is not None else "", str(exc)) from None


def study_settings(table: Mapping[str, Any], ctx) -> dict[str, Any]:
    """The checked ``[study]`` table (every key of the module docstring; one error format)."""
    from .budget import parse_budget
    from .scoring import canonical_index

    r = TableReader(table, "study", ctx.error)
    r.only(_KEYS)
    specs = r.value("methods", lambda v: method_specs(as_list(v, "methods")), default=None)
    specs = method_specs(["zoh", "tustin", "matched"]) if specs is None else specs
    periods = read_periods(r, "periods", [0.1])
    r.value("methods", lambda _: check_method_options(specs, periods), default=None)
    inputs = r.value("inputs", lambda v: [signal_from_spec(x, ctx.base_dir) for x in as_list(v, "inputs")],
                     default=[step()])
    indices = r.strings("indices", default=["mse"], what="error index names")
    r.value("indices", lambda v: [canonical_index(i) for i in v], default=None)
    w0 = r.number("frequency", positive=True, default=None)
    if w0 is None:
        w0 = next((x.frequency for x in inputs if isinstance(x, Sine)), 1.0)
    if "loop" in r and "controller" not in r:
        raise r.fail("loop", "needs a [study.controller] (the loop is closed around [system] through it)")
    return {"specs": specs, "periods": periods, "inputs": inputs, "indices": indices,
            "t_final": r.number("t_final", positive=True, default=10.0),
            "reference": r.choice("reference", ["exact", "rk4"], default="exact"),
            "frequency": w0, "budget": r.value("budget", parse_budget, default=None),
            "response_period": r.number("response_period", positive=True, default=None),
            "listing_period": r.number("listing_period", positive=True, default=None),
            "frame_delay": r.integer("frame_delay", lo=0, hi=1_000_000, default=0),
            "controller": r.sub("controller"), "loop": r.sub("loop")}


def project_section(table: Mapping[str, Any], ctx) -> list[Section]:
    caught: list[str] = []
    st = study_settings(table, ctx)
    try:
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always", SdpkitWarning)
            sys = ctx.system()
            obj = sys if st["controller"] is None else parse_loop(sys, st["controller"], st["loop"])
            res = sweep(obj, st["specs"], st["periods"], st["inputs"], indices=st["indices"], t_final=st["t_final"],
                        reference_method=st["reference"], progress=ctx.progress,
                        frame_delay=st["frame_delay"], phase_at=st["frequency"], executor=ctx.executor,
                        journal=ctx.journal, stage="study.sweep", meanwhile=partial(prepare_figures, "sdpkit.plots"),
                        derive=True)
            recm = res.recommend(st["budget"]) if st["budget"] is not None else None
            T_resp = st["response_period"] or max(res.periods)
            T_list = st["listing_period"] or T_resp
            secs = workbench_sections(res, T_resp, T_list, st["reference"], recommendation=recm,
                                      frequency=st["frequency"])
        for w in rec:
            if issubclass(w.category, SdpkitWarning):
                caught.append(str(w.message))
            else:  # a foreign warning is re-issued as it came (never hidden)
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    except ConfigError:
        raise  # already names the file and its table
    except (ValueError, TypeError) as exc:
        raise ctx.error("study", str(exc)) from None
    notes = list(dict.fromkeys(list(res.notes) + caught))
    if notes:
        i = 1 if recm is not None else 0
        secs.insert(i, Section(title="Notes", text="\n\n".join(notes), data={"notes": notes}, key="notes"))
    return secs


def _models(res, T: float, channel: str | None = None):
    """(label, model) at T of every method: the plant's models, or a channel's loop/MIMO models."""
    plan = res._plan
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        for spec in res.methods:
            try:
                if channel is None:
                    m = plan.base_model(spec, T)
                else:
                    ch = next(c for c in plan.channels if c.label == channel)
                    m = plan.model(spec, T, ch, derive_zeros=True)
            except ValueError:
                continue
            out.append((spec.label, m))
    return out


def _fmt_roots(r) -> str:
    return ", ".join(f"{z.real:.5g}" if abs(z.imag) < 1e-12 else f"{z.real:.5g}{z.imag:+.5g}j" for z in r)


def _cell(v: float, flag: str, lev: str):
    if flag:
        return flag
    if lev:
        return lev
    return float(v)


def recommendation_section(rec) -> Section:
    """The answer to 'which method, which frame time?' for a budget."""
    from .budget import STEP

    inputs = list(dict.fromkeys(f"{e.input}{' [' + e.channel + ']' if e.channel else ''}" for e in rec.entries))
    per = {(e.method, f"{e.input}{' [' + e.channel + ']' if e.channel else ''}"): e for e in rec.entries}
    rows = []
    order = sorted(rec.method_T, key=lambda m: -(rec.method_T[m] or 0.0))
    for m in order:
        T = rec.method_T[m]
        rows.append((m, T if T is not None else "not met", (1.0 / T) if T else None,
                     *[(per[(m, i)].T if per[(m, i)].T is not None else "not met") for i in inputs]))
    tab = Table(("method", "largest T (s)", "frame rate (Hz)", *[f"T for {i}" for i in inputs]), rows,
                caption="largest sampling period meeting the budget on every input (bisection on the exact error)",
                export="recommendation")
    det = Table(tuple(rec.rows()[0].keys()) if rec.entries else ("method",),
                tuple(tuple(r.values()) for r in rec.rows()),
                caption=f"each T meets the budget and 'T above' ({STEP:g} T, or the largest T allowed, t_final / 5) does not, unless the status says otherwise")
    b = ", ".join(f"{k.upper()} <= {v:g}" for k, v in rec.budget.items())
    text = (f"Error budget: {b}. {rec.summary()}\n\nFor each method and input the largest T whose exact error meets "
            f"the budget was found by bisection on freshly computed errors (not read off the sweep grid), "
            f"starting from the largest grid period that meets it; a model flagged against the plant never meets it.")
    return Section(title="Recommendation: which method, which frame time?", text=text, tables=(tab, det),
                   data=rec.as_dict(), key="recommendation")


def _system_section(res) -> Section:
    sys = res.system
    num, den = sys.source_tf if getattr(sys, "source_tf", None) is not None else (None, None)
    if sys.is_siso:
        if num is None:
            num, den = sys.num, sys.den
        text = (f"{sys.name or 'System'} of order {sys.order}. Coefficients in descending powers of s. "
                f"Poles: {_fmt_roots(sys.poles)}. Zeros: {_fmt_roots(sys.zeros) or 'none'}. "
                f"DC gain {sys.dc_gain():.6g}.")
        tables = (Table(("", *[f"s^{len(den) - 1 - i}" for i in range(len(den))]),
                        (("numerator", *([None] * (len(den) - len(num))), *[float(x) for x in num]),
                         ("denominator", *[float(x) for x in den]))),)
        data = {"num": list(map(float, num)), "den": list(map(float, den)), "poles": sys.poles, "zeros": sys.zeros}
    else:
        text = (f"{sys.name or 'System'}: state space of order {sys.order} with {sys.n_inputs} inputs and "
                f"{sys.n_outputs} outputs; eigenvalues {_fmt_roots(sys.eigenvalues)}. Each channel (input i -> "
                "output j) is studied on its own, the MIMO system discretized as a whole; 'total' is every "
                "channel's error together.")
        tables = ()
        data = {"A": sys.A, "B": sys.B, "C": sys.C, "D": sys.D}
    if res.relative:
        text += ("\n\nThe plant is unstable: every error index is computed on the error divided by the exact "
                 "response's envelope E_k = max(max_{j<=k} |y(t_j)|, Y exp(-sigma (t_f - t_k))) (Y the largest "
                 "|y| over the horizon, sigma the plant's growth rate), so it stays meaningful as the response grows.")
    if res.loop is not None:
        lp = res.loop
        c = lp.controller
        kind = ("a digital controller at T (" + (c.discrete or "given z-coefficients") + "), the plant under a "
                "zero-order hold: a sampled-data loop whose exact reference is the hybrid loop itself"
                if lp.sampled else "a continuous controller, discretized with the plant by each method; the "
                "exact reference is the continuous closed loop")
        text += (f"\n\nClosed loop: unity negative feedback e = r - y, u = K(e), y = P(u + d), with {kind}. "
                 f"Channels studied: {', '.join(lp.channels)}.")
        if not lp.sampled:
            from .loops import closed_loop_system

            cl = closed_loop_system(lp, "r->y")
            text += f" Closed-loop poles: {_fmt_roots(cl.eigenvalues)}."
    return Section(title="Continuous system", text=text, tables=tables, data=data, key="system")


def workbench_sections(res, T_resp: float, T_list: float, ref_method: str = "exact", recommendation=None,
                       frequency: float = 1.0) -> list[Section]:
    """Report sections of a sweep: recommendation, system, listings, error tables, orders,
    frequency-domain and step-response comparisons, and plots."""
    from . import plots

    secs: list[Section] = []
    if recommendation is not None:
        secs.append(recommendation_section(recommendation))
    secs.append(_system_section(res))
    siso = res.system.is_siso

    if siso:
        models_list = _models(res, T_list)
        rows, data = [], {}
        for label, m in models_list:
            try:
                nm, dn = m.num, m.den
            except ValueError:
                continue
            rows.append((label, "num", *[float(x) for x in nm]))
            rows.append((label, "den", *[float(x) for x in dn]))
            data[label] = {"num": nm, "den": dn, "listing": m.listing(), "stable": m.stable}
        width = max((len(r) for r in rows), default=3)
        rows = [r + (None,) * (width - len(r)) for r in rows]
        lst_tables = [Table(("method", "", *[f"z^-{i}" if i else "z^0" for i in range(width - 2)]), rows,
                            caption=f"discrete coefficients of the plant at T = {T_list:g} s, descending powers of z (den[0] = 1)",
                            export="coefficients")]
        for _label, m in models_list:
            if m.method == "tustin":
                lst = m.listing()
                n = len(lst["den"])
                lst_tables.append(Table(("Tustin, the report's listing", *[f"z^{i}" for i in range(n)]),
                                        (("numerator", *lst["num"]), ("denominator", *lst["den"])),
                                        caption="s = (2/T)(z-1)/(z+1), multiplied through by (z+1)^n, ascending powers of z"))
                break
        secs.append(Section(title=f"Discrete models at T = {T_list:g} s", tables=tuple(lst_tables), data=data, key="models"))

    secs.append(_sweep_section(res, ref_method, plots, recommendation))
    chans = [c for c in res.channels if c != TOTAL]
    plan = res._plan
    for ch in chans:
        chs = next(c for c in plan.channels if c.label == ch)
        pairs = [(lab, m) for lab, m in _models(res, T_resp, ch if ch else None) if m.is_siso]
        suffix = f" ({ch})" if ch else ""
        if chs.system is not None:
            secs.append(_frequency_section(chs.system, pairs, T_resp, frequency, suffix, plots, len(secs),
                                           res.frequency_indices(frequency, ch), res))
            if chs.system.stable:
                secs.append(_step_section(chs.system, pairs, T_resp, res.t_final, suffix))
        secs.append(_responses_section(res, ch, chs, pairs, T_resp, ref_method, plots, suffix, full=ch == chans[0]))
    return secs


def _sweep_section(res, ref_method, plots, recommendation=None) -> Section:
    tables, figs = [], []
    rel = " (relative to the exact response's envelope)" if res.relative else ""
    for ch in res.channels:
        for inp in res.input_labels:
            for idx in res.indices:
                tab = res.table(inp, idx, ch)
                fl = res.flag_table(inp, ch)
                lv = res.level_table(inp, idx, ch)
                rws = [(m.label, *[_cell(v, f, lvl) for v, f, lvl in zip(tab[i], fl[i], lv[i])])
                       for i, m in enumerate(res.methods)]
                where = f", channel {ch}" if ch else ""
                tables.append(Table(("method", *[f"T={T:.4g}" for T in res.periods]), rws,
                                    caption=f"{idx.upper()}{rel} for input {inp}{where} (exact reference: {ref_method}; "
                                            "a flag instead of a value: the model does not behave like the plant; "
                                            "'exact' / 'at round-off': at the reference's accuracy, not fitted; values in results.csv)"))
    order_rows = [(o.method, o.input, o.channel, o.index, o.describe() if o.label else o.order, o.n_points) for o in res.orders]
    tables.append(orders_matrix(res))
    tables.append(Table(("method", "input", "channel", "index", "fitted order", "points"), order_rows,
                        caption="fitted order of accuracy: slope of log(error) against log(T), halved for squared "
                                "indices; flagged, exact and round-off points are not fitted",
                        export="orders", hidden=True))
    k = 0
    for ch in res.channels:
        for inp in res.input_labels:
            where = f", {ch}" if ch else ""
            figs.append(FigureItem(f"error_vs_T_{k}", partial(plots.plot_error_vs_period, res, inp, res.indices[0], ch),
                                   f"{res.indices[0].upper()} against sampling period, input {inp}{where}; the y-axis "
                                   "spans the decades that carry information (exact and round-off points on its bottom edge)"))
            k += 1
    return Section(title="Error against sampling period", tables=tuple(tables), figures=tuple(figs),
                   records=tuple(r.as_dict() for r in res.records), answer=sweep_answer(res, recommendation),
                   data={"orders": [o.__dict__ for o in res.orders], "relative": res.relative}, key="sweep")


def _frequency_section(system, pairs, T, w0, suffix, plots, n, rows_T=(), res=None) -> Section:
    rows, data = [], {}
    for lab, m in pairs:
        if w0 >= math.pi / m.T:
            rows.append((lab, "above Nyquist", None, None))
            continue
        fe = frequency_errors(system, m, [w0])
        rows.append((lab, float(fe["rel"][0]), float(fe["phase"][0]), float(fe["delay"][0])))
        data[lab] = {"rel": float(fe["rel"][0]), "abs": float(fe["abs"][0]), "phase_deg": float(fe["phase"][0]),
                     "delay_s": float(fe["delay"][0])}
    tab = Table(("method", "|H - Hd| / |H|", "phase error (deg)", "phase delay (s)"), rows,
                caption=f"at the frequency of interest w = {w0:g} rad/s, T = {T:g} s (phase delay = -phase error / w; "
                        "positive: the model lags)")
    fig = FigureItem(f"frequency_error_{n}", partial(plots.plot_frequency_errors, system, [m for _, m in pairs],
                                                     [lab for lab, _ in pairs],
                                                     title=f"frequency-domain error at T = {T:g} s{suffix}", w_mark=w0),
                     f"|H(jw) - Hd(e^(jwT))| / |H(jw)| and phase error up to Nyquist; dashed: w = {w0:g} rad/s")
    tables = [tab]
    if rows_T and res is not None:
        by = {(r["method"], r["T"]): r for r in rows_T}
        for what, col in (("phase delay (s)", "delay_s"), ("|H - Hd| / |H|", "rel")):
            tables.append(Table(("method", *[f"T={p:.4g}" for p in res.periods]),
                                [(m.label, *[by[(m.label, p)][col] if (m.label, p) in by else None for p in res.periods])
                                 for m in res.methods],
                                caption=f"{what} at w = {w0:g} rad/s against the sampling period (blank: w at or "
                                        "above Nyquist, or no model)"))
    return Section(title=f"Frequency-domain comparison at T = {T:g} s{suffix}", tables=tuple(tables), figures=(fig,),
                   data={"frequency": w0, "T": T, "methods": data, "against_T": list(rows_T)}, key=f"frequency{suffix}")


def _step_section(system, pairs, T, t_final, suffix) -> Section:
    fine = reference(system, step(), T=T / 20, t_final=t_final)
    yf = float(system.dc_gain())
    ci = step_info(fine.t, fine.y, final=yf)
    rows = [("continuous (exact)", ci.rise_time, ci.overshoot, ci.settling_time)]
    data = {"continuous": ci.__dict__}
    for lab, m in pairs:
        r = m.simulate(step(), t_final)
        if r.diverged:
            rows.append((lab, "diverged", None, None))
            continue
        si = step_info(r.t, r.y, final=yf)
        rows.append((lab, si.rise_time, si.overshoot, si.settling_time))
        data[lab] = si.__dict__
    tab = Table(("model", "rise time 10-90 % (s)", "overshoot (%)", "settling 2 % (s)"), rows,
                caption=f"unit-step characteristics at T = {T:g} s against the continuous system (final value {yf:.6g}; "
                        "crossings interpolated between samples; n/a: not reached within the horizon)")
    return Section(title=f"Step response characteristics at T = {T:g} s{suffix}", tables=(tab,), data=data,
                   key=f"step_info{suffix}")


def _left_out_caption(fig) -> str:
    left = getattr(fig, "sdp_left_out", ())
    return ("; left out (not plotted as numbers): " + ", ".join(f"{lab} ({why})" for lab, why in left)) if left else ""


def _caption(text: str):
    """A caption that names what the figure left out (read off the built figure)."""
    return lambda fig: text + _left_out_caption(fig)


def _responses_figure(res, chs, pairs, s, T_resp, ref_method, plots, suffix):
    from .reference import Response, time_grid

    exact = chs.system is not None
    y = res._plan.reference(chs, s, T_resp, res.t_final, ref_method if exact else "exact")
    t = time_grid(T_resp, res.t_final)
    ref = Response(t, y, s(t), s.label, ref_method if exact else "exact hybrid")
    resp = [replace(m.simulate(s, res.t_final), method=label) for label, m in pairs]
    return plots.plot_responses(ref, resp, f"responses to {s.label} at T = {T_resp:g} s{suffix}",
                                unstable=[lab for lab, m in pairs if not m.stable])


def _periods_figure(res, chs, ref_method, plots, suffix):
    plan = res._plan
    first = res.methods[0]
    s0 = res.inputs[0]
    per = list(res.periods)[-4:]
    refs = [reference(chs.system, s0, T=min(per) / 4, t_final=res.t_final, method=ref_method)]
    resp, bad_T = [], []
    for T in per:
        try:
            md = plan.model(first, T, chs)
        except ValueError:
            continue
        resp.append(md.simulate(s0, res.t_final))
        if not md.stable:
            bad_T.append(T)
    return plots.plot_periods(refs, resp, f"{first.label} at several periods, input {s0.label}{suffix}", unstable=bad_T)


def _responses_section(res, ch, chs, pairs, T_resp, ref_method, plots, suffix, full: bool = True) -> Section:
    """The response figures, built when the report renders them (in parallel, see
    :func:`sdpkit._figrender.render_figures`)."""
    figs = []
    tag = "_" + ch.replace("->", "_") if ch else ""
    for i, s in enumerate(res.inputs):
        figs.append(FigureItem(f"responses_{tag}{i}",
                               partial(_responses_figure, res, chs, pairs, s, T_resp, ref_method, plots, suffix),
                               _caption(f"responses to {s.label} at T = {T_resp:g} s against the exact response{suffix}")))
    if chs.system is not None and full:
        first = res.methods[0]
        figs.append(FigureItem(f"periods{tag}", partial(_periods_figure, res, chs, ref_method, plots, suffix),
                               _caption(f"{first.label} at several sampling periods{suffix}")))
        zp = [(lab, m) for lab, m in pairs if m.zeros is not None]
        ms, labs = [m for _, m in zp], [lab for lab, _ in zp]
        figs.append(FigureItem(f"bode{tag}", partial(plots.plot_bode, chs.system, ms, title=f"Bode plot at T = {T_resp:g} s{suffix}",
                                                     labels=labs),
                               "discrete models against the continuous system, up to Nyquist (dotted)"))
        figs.append(FigureItem(f"pzmap{tag}", partial(plots.plot_pzmap, ms, title=f"z-plane at T = {T_resp:g} s{suffix}", labels=labs),
                               "poles and zeros"))
    return Section(title=f"Responses at T = {T_resp:g} s{suffix}", figures=tuple(figs))


def orders_matrix(res) -> Table:
    """The fitted orders as a method x (input, index[, channel]) matrix (the long form is
    orders.csv)."""
    cols: list[tuple[str, str, str]] = list(dict.fromkeys((o.input, o.index, o.channel) for o in res.orders))
    by = {(o.method, o.input, o.index, o.channel): o for o in res.orders}
    multi_ch = len({c for _, _, c in cols}) > 1
    heads = [f"{i} {x.upper()}" + (f" [{c}]" if multi_ch and c else "") for i, x, c in cols]
    rows = []
    for m in res.methods:
        cells: list[Any] = [m.label]
        for i, x, c in cols:
            o = by.get((m.label, i, x, c))
            cells.append("" if o is None else (o.describe() if o.label else (o.order if math.isfinite(o.order) else "n/a")))
        rows.append(tuple(cells))
    return Table(("method", *heads), rows,
                 caption="fitted order of accuracy per input and index: slope of log(error) against log(T), halved "
                         "for squared indices; flagged, exact and round-off points are not fitted (points per fit: orders.csv)")


def _answer_channel(res) -> str:
    return TOTAL if TOTAL in res.channels else res.channels[0]


def sweep_answer(res, rec=None) -> Answer:
    """The workbench's Summary entry: the best method per input at each frame rate studied,
    the budget's answer where one was given, and what was flagged and why."""
    ch = _answer_channel(res)
    idx = res.indices[0]
    Ts = list(res.periods)
    labels = [m.label for m in res.methods]
    loop = res.loop is not None
    what = "the closed loop" if loop else (res.system.name or "the system")
    q = (f"Which method follows {what} best, for each input, at the frame rates studied "
         f"(T = {min(Ts):.4g} to {max(Ts):.4g} s, {1 / max(Ts):.3g} to {1 / min(Ts):.3g} Hz; index {idx.upper()}"
         + (", all channels together" if ch == TOTAL else (f", channel {ch}" if ch else "")) + ")?")
    best: dict[str, list[str | None]] = {}
    rows = []
    for inp in res.input_labels:
        tab = res.table(inp, idx, ch)
        ok = res.stable_table(inp, ch) & (res.flag_table(inp, ch) == "")
        col: list[str | None] = []
        for j in range(len(Ts)):
            v = np.where(ok[:, j] & np.isfinite(tab[:, j]), tab[:, j], np.inf)
            col.append(labels[int(np.argmin(v))] if np.isfinite(v).any() else None)
        best[inp] = col
    for j, T in enumerate(Ts):
        cells: list[Any] = [f"{T:.4g}", f"{1 / T:.4g}"]
        for inp in res.input_labels:
            b = best[inp][j]
            if b is None:
                cells.append("none usable")
                continue
            levs = res.level_table(inp, idx, ch)[:, j]
            ok = res.stable_table(inp, ch)[:, j] & (res.flag_table(inp, ch)[:, j] == "")
            lev = levs[labels.index(b)]
            if lev:  # every method at the reference's accuracy ties: name them all
                tied = [labels[i] for i in range(len(labels)) if levs[i] and ok[i]]
                cells.append(f"{', '.join(tied)} ({lev})")
            else:
                cells.append(f"{b} ({res.value(b, T, inp, idx, ch):.3g})")
        rows.append(tuple(cells))
    tab = Table(("T (s)", "frame rate (Hz)", *[f"best for {i}" for i in res.input_labels]), rows,
                caption=f"the method with the lowest {idx.upper()} at each period (its value in brackets); "
                        "flagged models are not considered")
    parts = []
    for inp in res.input_labels:
        col = [b for b in best[inp] if b is not None]
        if not col:
            parts.append(f"{inp}: no usable model")
            continue
        top = max(dict.fromkeys(col), key=col.count)
        last = best[inp][-1]
        s = f"{inp}: {top} at {col.count(top)} of {len(Ts)} frame rates"
        if last is not None and last != top:
            s += f" ({last} at the largest T)"
        parts.append(s)
    text = "Best " + idx.upper() + " per input: " + "; ".join(parts) + "."
    if rec is not None:
        text += "\n\n" + rec.summary()
    return Answer(question=q, answer=text, table=tab, flagged=tuple(_flagged(res, ch)),
                  kind="Closed-loop study" if loop else "LTI workbench sweep")


def _flagged(res, ch) -> list[str]:
    """One line per flagged method: its periods and the reasons, a reason whose detail
    differs between periods written once with each period's detail."""
    out = []
    why: dict[tuple[str, float], tuple[str, str]] = {}
    for r in res.records:
        if r.channel == ch and r.flag and (r.method, r.T) not in why:
            why[(r.method, r.T)] = (r.flag, r.note or "")
    for m in res.methods:
        bad = [(T, *why[(m.label, T)]) for T in res.periods if (m.label, T) in why]
        if not bad:
            continue
        by_flag: dict[str, list[tuple[float, str]]] = {}
        for T, flag, note in bad:
            by_flag.setdefault(flag, []).append((T, note))
        reasons = []
        for flag, items in by_flag.items():
            notes = [n for _, n in items if n]
            if not notes:
                reasons.append(flag)
            elif len(set(notes)) == 1:
                reasons.append(f"{flag} ({notes[0]})")
            else:
                reasons.append(f"{flag} (" + "; ".join(f"{n} at T = {T:.4g} s" for T, n in items if n) + ")")
        out.append(f"{m.label} at T = {', '.join(f'{T:.4g}' for T, _, _ in bad)} s: {'; '.join(reasons[:2])}"
                   + (f" (and {len(reasons) - 2} more)" if len(reasons) > 2 else ""))
    return out
