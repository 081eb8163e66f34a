"""The parallel-processing study: methods x formats x P x schemes x T, and the answer.

:func:`parallel_study` runs every configuration of every case (a linear system or a model
file, open or closed loop) as a one-thread emulation of the P processors in the chosen
format, measures its error against the case's exact or tight reference, predicts its frame
time on each processor of the cost model and, for P up to ``measure_threads``, runs the same
configuration on P real worker threads (native float64) and measures the frame time.

The error of a run is the word-length study's measure (:func:`sdpkit.precision.error_measure`:
per state the mean |x(k) - x_ref(kT)| over the frames divided by the state's range in the
reference), summarized as the largest over the states.

:func:`answer` is the report's question put to the results: for each method and P, the
shortest frame the target processor (default ``am9511-1977``, 32-bit float) reaches with P
processors, the error at that frame for synchronous and pipelined coupling, against one
long-word processor (``sdp47``) at 1/32 s; and, per case, the configuration with the
fewest processors (then the smallest error) that runs in real time on the target processor,
within a frame budget (T at most the budget) and an error budget.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._cost import PROCESSORS, predict
from ._cost import processor as get_processor
from ._methods import method as get_method
from ._partition import Partition, auto_partition
from ._simulate import simulate
from ._system import PartitionedSystem

__all__ = ["MEASURE_FRAMES", "AnswerRow", "Config", "ParallelStudy", "StudyCase", "parallel_study", "run_error", "slow_rates"]

#: frames of each measured (threaded) run at least
MEASURE_FRAMES = 4000


@dataclass(frozen=True)
class StudyCase:
    """A system to study: ``name`` and the :class:`PartitionedSystem`."""

    name: str
    system: PartitionedSystem


@dataclass(frozen=True)
class Config:
    """One configuration's result. ``predicted_s`` maps processor names to predicted frame
    times (s); ``measured_s`` is the measured frame time on ``P`` threads of this machine
    (native float64), None where not measured; ``real_time`` whether the target processor's
    predicted frame fits in T."""

    case: str
    method: str
    P: int
    scheme: str
    format: str
    T: float
    error: float
    state_error: tuple[float, ...]
    predicted_s: Mapping[str, float]
    measured_s: float | None
    real_time: bool
    blocks: tuple[tuple[str, ...], ...]
    rates: tuple[int, ...]
    extrapolate: bool

    def to_dict(self) -> dict[str, Any]:
        return {
            "case": self.case, "method": self.method, "P": self.P, "scheme": self.scheme, "format": self.format,
            "T": self.T, "error": self.error, "state_error": list(self.state_error),
            "predicted_frame_s": dict(self.predicted_s), "measured_frame_s": self.measured_s,
            "real_time": self.real_time, "blocks": [list(b) for b in self.blocks], "rates": list(self.rates),
            "extrapolate": self.extrapolate,
        }


@dataclass(frozen=True)
class AnswerRow:
    case: str
    method: str
    P: int
    T: float
    rate_hz: float
    error_synchronous: float
    error_pipelined: float
    baseline_T: float
    baseline_error: float

    @property
    def gain(self) -> float:
        return self.baseline_error / self.error_synchronous if self.error_synchronous > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        return {"case": self.case, "method": self.method, "P": self.P, "T": self.T, "rate_hz": self.rate_hz,
                "error_synchronous": self.error_synchronous, "error_pipelined": self.error_pipelined,
                "baseline_T": self.baseline_T, "baseline_error": self.baseline_error, "gain": self.gain}


@dataclass(frozen=True)
class ParallelStudy:
    configs: tuple[Config, ...]
    answer: tuple[AnswerRow, ...]
    best: tuple[Config, ...]
    target: str
    frame_budget: float
    error_budget: float
    processors: Mapping[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "configurations": [c.to_dict() for c in self.configs],
            "answer": [a.to_dict() for a in self.answer],
            "best": [c.to_dict() for c in self.best],
            "target_processor": self.target, "frame_budget": self.frame_budget, "error_budget": self.error_budget,
            "processors": dict(self.processors),
        }


def slow_rates(system: PartitionedSystem, part: Partition, slow_rate: int) -> tuple[int, ...]:
    """Multirate rates: ``slow_rate`` for blocks whose own dynamics (spectral radius of
    their diagonal Jacobian block) are at most 1/slow_rate of the fastest block's, else 1."""
    J = system.jacobian
    rho = []
    for blk in part.blocks:
        sub = J[np.ix_(blk, blk)]
        rho.append(float(np.max(np.abs(np.linalg.eigvals(sub)))) if sub.size else 0.0)
    top = max(rho)
    return tuple(int(slow_rate) if r <= top / slow_rate else 1 for r in rho)


def run_error(run_X: np.ndarray, ref: np.ndarray) -> np.ndarray:
    from ..precision import error_measure

    ranges = ref.max(axis=0) - ref.min(axis=0)
    return error_measure(run_X, ref, ranges)


def parallel_study(
    cases: Sequence[StudyCase],
    *,
    methods: Sequence[str] = ("euler", "ab2", "ab3", "rk2", "rk4"),
    formats: Sequence[str] = ("binary32",),
    P: Sequence[int] = (1, 2),
    schemes: Sequence[str] = ("synchronous", "pipelined", "multirate"),
    T: Sequence[float],
    processors: Sequence[str] = ("am9511-1977", "modern-core"),
    target: str = "am9511-1977",
    extrapolate: bool = False,
    slow_rate: int = 2,
    measure_threads: int = 2,
    frame_budget: float = 1 / 32,
    error_budget: float = 1e-3,
    baseline_format: str = "sdp47",
    baseline_T: float,
    answer_P: Sequence[int] | None = None,
    progress: Callable[[str, int], Callable[[], None]] | None = None,
) -> ParallelStudy:
    """Run the study (see the module docs). P values above a case's state count are skipped.

    ``T`` (the frame times to try) and ``baseline_T`` (the long-word single processor's
    frame time) have no default: the study answers a question about given rates.
    """
    if not cases:
        raise ValueError("the study needs at least one case")
    for mname in methods:
        get_method(mname)
    procs = {p: get_processor(p) for p in dict.fromkeys([*processors, target])}
    if isinstance(T, (int, float)):
        T = (T,)
    if not T:
        raise ValueError("give at least one frame time T (seconds)")
    for t in (*T, baseline_T):
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (float(t) > 0 and math.isfinite(float(t))):
            raise ValueError(f"every T and baseline_T must be a positive number of seconds, got {t!r}")
    for p in P:
        if isinstance(p, bool) or int(p) != p or not 1 <= int(p) <= 64:
            raise ValueError(f"every P must be an integer from 1 to 64, got {p!r}")
    if int(slow_rate) < 2:
        raise ValueError(f"slow_rate must be an integer >= 2, got {slow_rate!r}")
    total = len(cases) * len(methods) * len(formats) * len(P) * len(schemes) * len(T)
    tick = progress("parallel configurations", total) if progress else (lambda: None)
    refs: dict[tuple[str, float], np.ndarray] = {}
    configs: list[Config] = []
    for case in cases:
        sysm = case.system
        for Tv in T:
            Tv = float(Tv)
            N = math.floor(sysm.t_final / Tv + 1e-9)
            if N < 2:
                raise ValueError(f"case {case.name!r}: t_final = {sysm.t_final:g} s is shorter than two frames of T = {Tv:g}")
            refs[(case.name, Tv)] = sysm.reference(Tv, N)
        for Pv in P:
            Pv = int(Pv)
            if Pv > sysm.n:
                for _ in range(len(methods) * len(formats) * len(schemes) * len(T)):
                    tick()
                continue
            part = auto_partition(sysm, Pv)
            names = tuple(tuple(b) for b in part.named(sysm.states))
            for scheme in schemes:
                if scheme == "multirate":
                    rates = slow_rates(sysm, part, slow_rate) if Pv > 1 else (1,)
                else:
                    rates = (1,) * Pv
                for mname in methods:
                    for Tv in T:
                        Tv = float(Tv)
                        ref = refs[(case.name, Tv)]
                        N = ref.shape[0] - 1
                        # multirate needs N to be a multiple of the rates: trim the run
                        Nr = N - N % max(rates)
                        meas = None
                        if Pv <= measure_threads:
                            # at least MEASURE_FRAMES frames, so that starting the threads is negligible
                            Nm = max(Nr, MEASURE_FRAMES - MEASURE_FRAMES % max(rates))
                            r = simulate(sysm, part, mname, Tv, t_final=Nm * Tv, scheme=scheme,
                                         format="native-float64", extrapolate=extrapolate,
                                         rates=rates if scheme == "multirate" else None, threads=Pv)
                            meas = r.frame_s
                        for fm in formats:
                            pred_f = {pn: predict(sysm, part, mname, scheme, pr, format=fm, extrapolate=extrapolate,
                                                  rates=rates).frame_s for pn, pr in procs.items()}
                            run = simulate(sysm, part, mname, Tv, t_final=Nr * Tv, scheme=scheme, format=fm,
                                           extrapolate=extrapolate, rates=rates if scheme == "multirate" else None)
                            e = run_error(run.X, ref[: Nr + 1])
                            configs.append(Config(case.name, get_method(mname).name, Pv, scheme, run.format, Tv,
                                                  float(np.max(e)), tuple(float(v) for v in e), pred_f, meas,
                                                  bool(pred_f[target] <= Tv), names, tuple(rates), bool(extrapolate)))
                            tick()
    answer_rows = _answer(cases, methods, answer_P or P, procs[target], formats[0] if "binary32" not in formats
                          else "binary32", baseline_format, baseline_T, extrapolate)
    best = _best(configs, frame_budget, error_budget)
    return ParallelStudy(tuple(configs), tuple(answer_rows), best, target, float(frame_budget), float(error_budget),
                         {k: v.source for k, v in procs.items()})


def _answer(cases, methods, Ps, proc, fmt, baseline_format, baseline_T, extrapolate) -> list[AnswerRow]:
    rows = []
    for case in cases:
        sysm = case.system
        tf = sysm.t_final
        Nb = math.floor(tf / baseline_T + 1e-9)
        if Nb < 2:
            continue
        ref_b = sysm.reference(baseline_T, Nb)
        for mname in methods:
            base = simulate(sysm, None, mname, baseline_T, t_final=Nb * baseline_T, format=baseline_format)
            be = float(np.max(run_error(base.X, ref_b)))
            for Pv in Ps:
                Pv = int(Pv)
                if Pv > sysm.n:
                    continue
                part = auto_partition(sysm, Pv)
                frame = predict(sysm, part, mname, "synchronous", proc, format=fmt).frame_s
                # the shortest frame that divides t_final and fits the predicted frame time
                N = max(2, math.floor(tf / frame + 1e-9))
                N = min(N, 200_000)
                Tv = tf / N
                ref = sysm.reference(Tv, N)
                es = simulate(sysm, part, mname, Tv, t_final=tf, format=fmt)
                ep = simulate(sysm, part, mname, Tv, t_final=tf, format=fmt, scheme="pipelined",
                              extrapolate=extrapolate)
                rows.append(AnswerRow(case.name, get_method(mname).name, Pv, Tv, 1.0 / Tv,
                                      float(np.max(run_error(es.X, ref))), float(np.max(run_error(ep.X, ref))),
                                      baseline_T, be))
    return rows


def _best(configs: Sequence[Config], frame_budget: float, error_budget: float) -> tuple[Config, ...]:
    """Per case: the feasible configuration with the fewest processors, then least error."""
    out = []
    for case in dict.fromkeys(c.case for c in configs):
        ok = [c for c in configs if c.case == case and c.real_time and c.T <= frame_budget * (1 + 1e-12)
              and c.error <= error_budget]
        if ok:
            out.append(min(ok, key=lambda c: (c.P, c.error, -c.T)))
    return tuple(out)


def processor_sources() -> dict[str, str]:
    return {k: v.source for k, v in PROCESSORS.items()}
