"""The discrete model: state-space, zeros-poles-gain, transfer-function and SOS views,
simulation and frequency response.

Every method in the registry returns a :class:`DiscreteModel`. Its canonical form is
the state space ``x(k+1) = A x(k) + B u(k), y(k) = C x(k) + D u(k)``; SISO models also
carry z-domain zeros, poles and gain (from the method itself where it knows them, such
as ``matched``, otherwise from the state space by eigenvalues and the Rosenbrock
pencil), from which the polynomial and second-order-section views are formed.

Runge-Kutta methods evaluate the input inside the step: their update is
``x(k+1) = A x(k) + sum_j B_j u((k + c_j) T)``, kept in :attr:`DiscreteModel.stages`.
Their ``B`` (and so ``num``/``den``) is the z-form for an input held over each frame,
which is what a real-time simulator fed at the frame rate sees; :meth:`simulate` with an
analytic signal evaluates the input where the method needs it.
"""

from __future__ import annotations

import re
import threading
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ._derived import (
    DerivedCheck,
    derive_siso_zpk,
    response_error,
    sos_eval,
    ss_poles,
)
from ._frozen import StateSpaceShape
from ._repr import notebook_repr
from ._sections import zpk_sections
from ._zeros import ss_eval, zpk_eval
from .systems import LTISystem

__all__ = ["SOS_TOL", "STABILITY_TOL", "DiscreteModel", "DiscreteResponse"]

#: long SISO simulations run as second-order sections (O(n) per sample; forming them
#: costs about a millisecond) where those were shown equal to the state space (see
#: DiscreteModel.sos_check), shorter ones and all others on the state space directly
SOS_MIN_SAMPLES = 20_000

#: the sections take over a long simulation only where their response matches the state
#: space's to SOS_TOL at every check point (stricter than the zpk's own check: a long run
#: accumulates what the frequency response differs by)
SOS_TOL = 1e-9

#: a pole with |z| <= 1 + STABILITY_TOL counts as not exponentially unstable
STABILITY_TOL = 1e-9



@dataclass(frozen=True)
class TimeGrid:
    """The sample times ``(k0 + arange(n)) * T`` of a run, made into an array when read."""

    k0: int
    n: int
    T: float

    def array(self) -> np.ndarray:
        t = np.arange(self.k0, self.k0 + self.n, dtype=float)
        t *= self.T
        return t


class _Times:
    """The ``t`` field of a response: an array, or a :class:`TimeGrid` turned into one the
    first time ``t`` is read (a long run then allocates its times only if asked for them)."""

    def __get__(self, obj, owner=None):
        if obj is None:
            raise AttributeError("t")  # no default: the dataclass field is required
        v = obj.__dict__["_t"]
        if isinstance(v, TimeGrid):
            v = v.array()
            obj.__dict__["_t"] = v
        return v

    def __set__(self, obj, value) -> None:
        if "_t" in obj.__dict__:
            raise AttributeError("cannot assign to field 't'")  # frozen like the other fields
        obj.__dict__["_t"] = value


@notebook_repr
@dataclass(frozen=True, eq=False)
class DiscreteResponse:
    """A simulated response: sample times, outputs, states and whether it diverged.

    ``diverged_at`` is the first sample index where the state left the finite range
    (``kernels.LIMIT``), or None; samples from there on are NaN. ``final_state`` (a
    :class:`sdpkit._stepping.SimState`) is where the run stopped:
    ``model.simulate(u2, state=r.final_state)`` continues it. ``t`` may be given as a
    :class:`TimeGrid`; it reads as the array of sample times either way.
    """

    t: np.ndarray
    y: np.ndarray
    x: np.ndarray | None
    u: np.ndarray
    method: str
    T: float
    diverged_at: int | None = None
    final_state: Any = None

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None


# after the dataclass is made (so the field stays required): t reads through _Times
DiscreteResponse.t = _Times()  # type: ignore[assignment]


def _user_filters() -> tuple:
    """The filters of :data:`warnings.filters` now that can decide a UserWarning from here
    later: those not tied to a module or a line whose category is UserWarning or above (all
    built-in classes, so the snapshot pickles with the model)."""
    return tuple(f for f in warnings.filters if f[3] is None and not f[4] and issubclass(UserWarning, f[2]))


def _ignored(filters: tuple, text: str) -> bool:
    """Whether ``filters`` (from :func:`_user_filters`) ignore a UserWarning saying ``text``:
    the first whose message matches decides."""
    for action, msg, _cat, _mod, _lineno in filters:
        if msg is None or (re.match(msg, text, re.I) if isinstance(msg, str) else msg.match(text)):
            return action == "ignore"
    return False


def _frozen_complex(v: Any) -> np.ndarray | None:
    """A read-only complex copy of ``v`` (None stays None)."""
    if v is None:
        return None
    a = np.array(v, dtype=complex)
    a.setflags(write=False)
    return a


def zpk_to_sos(zeros: np.ndarray, poles: np.ndarray, gain: float) -> np.ndarray:
    """Second-order sections of ``gain prod(z - zeros) / prod(z - poles)`` (no time advance).

    See :func:`sdpkit._sections.zpk_sections` (nearest pairing, numerators right-aligned,
    so that a model with fewer zeros than poles keeps its delays).
    """
    return zpk_sections(zeros, poles, gain)


class _ZpkField:
    """A zeros/poles/gain field of :class:`DiscreteModel`. The value given to the constructor
    is a method's own form (tried first); reading the field gives the checked form, which
    is derived from the state space the first time any derived form is asked for
    (:meth:`DiscreteModel._derive`), not when the model is built."""

    def __init__(self, index: int, name: str) -> None:
        self.index, self.name = index, name

    def __get__(self, obj, owner=None):
        if obj is None:
            raise AttributeError(self.name)  # no class-level default (the dataclass's is None)
        got = obj.__dict__.get("_zpk")
        if got is None:
            got = obj._derive()
        return got[self.index]

    def __set__(self, obj, value) -> None:
        d = obj.__dict__
        if "_given" in d:
            raise AttributeError(f"cannot assign to field {self.name!r}")  # frozen like the others
        d["_given_" + self.name] = value


#: guards the creation of a model's own lock (the derivation itself runs under that lock)
_LOCKS = threading.Lock()


@notebook_repr
@dataclass(frozen=True, eq=False)
class DiscreteModel(StateSpaceShape):
    """A discrete-time simulation model of a continuous system at sampling period ``T``.

    Attributes
    ----------
    A, B, C, D : ndarray
        The state-space form (``B`` is the held-input form for Runge-Kutta methods).
    T : float
        Sampling period in seconds.
    method : str
        Registry name of the method that made it.
    options : mapping
        The method's options as used (e.g. ``{"prewarp": 1.0}``).
    stages : tuple of (c, B_c)
        For methods that evaluate the input inside the step (RK), the offsets
        ``c in [0, 1]`` and their input matrices; empty for z-form methods.
    zeros, poles, gain : z-domain zeros, poles and gain (SISO), else None.
        Given to the constructor, the method's own form; read, the form checked against
        the state space (derived on first use, see :attr:`derived`).
    info : mapping
        Method-specific extras (e.g. the report's unnormalized Tustin listing).
    history : HistoryLayout or None
        For multistep methods, how the state holds the formula's history (used by the
        start-up, see ``simulate(startup=)``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    T: float
    method: str = ""
    options: Mapping[str, Any] = field(default_factory=dict)
    stages: tuple = ()
    zeros: np.ndarray | None = None
    poles: np.ndarray | None = None
    gain: float | None = None
    system: LTISystem | None = None
    info: Mapping[str, Any] = field(default_factory=dict)
    history: Any = None

    def __post_init__(self) -> None:
        for k in ("A", "B", "C", "D"):
            a = np.array(getattr(self, k), dtype=float)
            if a.ndim != 2:
                raise ValueError(f"{k} must be a matrix")
            a.setflags(write=False)
            object.__setattr__(self, k, a)
        d = self.__dict__
        z, p, k = (d.pop("_given_" + n, None) for n in ("zeros", "poles", "gain"))
        if self.is_siso:
            given = (z, p, k) if z is not None and p is not None and k is not None else None
            # the state space's poles now (cheap; a non-finite A is refused here as before),
            # the zeros-poles-gain and their check on first use (_derive)
            eig = _frozen_complex(ss_poles(self.A))
            d["_eig"] = eig
            d["_given"] = given
            d["_poles0"] = eig if given is None else _frozen_complex(p)
            d["_filters"] = _user_filters()  # a warning silenced here stays silent at first use
        else:  # MIMO: no zpk to derive; the poles are the eigenvalues of A unless given
            d["_given"] = (z, p, k)
            d["_poles0"] = None
            d["_zpk"] = (_frozen_complex(z), _frozen_complex(np.linalg.eigvals(self.A) if p is None else p), k)
        object.__setattr__(self, "options", dict(self.options))
        object.__setattr__(self, "info", dict(self.info))

    def _derive(self) -> tuple:
        """Derive and check the zeros-poles-gain (SISO: :func:`sdpkit._derived.derive_siso_zpk`,
        then the registry's retry where it disagrees), once, on first use; where no route
        agrees a warning says so, here. Returns ``(zeros, poles, gain)``."""
        d = self.__dict__
        lock = d.get("_lock")
        if lock is None:
            with _LOCKS:
                lock = d.setdefault("_lock", threading.RLock())
        with lock:
            if "_zpk" in d:
                return d["_zpk"]
            z, p, k, chk, probe = derive_siso_zpk(self.A, self.B, self.C, self.D, poles=d["_eig"], given=d["_given"])
            if not chk.reliable:
                retry = d.get("_retry")
                got = retry(self, probe) if retry is not None else None
                if got is not None:
                    z, p, k, chk = got
                else:
                    msg = (f"{self.method or 'model'} at T = {self.T:g}: the zeros-poles-gain {chk.describe()}; "
                           "DC gain, frequency response and simulation use the state space")
                    if not _ignored(d.get("_filters", ()), msg):
                        warnings.warn(msg, UserWarning, stacklevel=3)
            d["_probe_data"] = probe
            d["_check"] = chk
            d["_zpk"] = (_frozen_complex(z), _frozen_complex(p), k)  # last: the mark that all is set
            return d["_zpk"]

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_lock", None)  # a fresh one where needed (locks do not pickle)
        return state

    @property
    def _probe(self) -> tuple:
        """The state space at the check points ``(points, h, scale)`` (set with the check)."""
        self._derive()
        return self.__dict__["_probe_data"]

    # ---- shape (order, n_inputs, n_outputs, is_siso: StateSpaceShape) and stability --

    @property
    def state_poles(self) -> np.ndarray:
        """The poles without the zpk check: the method's own where it gives them, else the
        eigenvalues of ``A`` (the poles the checked form starts from, and equal to
        :attr:`poles` unless a route of the check replaced them). Cheap: what
        :attr:`spectral_radius`, :attr:`stable` and a sweep use."""
        p = self.__dict__["_poles0"]
        return np.asarray(self.poles) if p is None else p

    @cached_property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(np.asarray(self.state_poles)), initial=0.0))

    @property
    def stable(self) -> bool:
        """False if a pole lies outside the unit circle (beyond STABILITY_TOL)."""
        return self.spectral_radius <= 1.0 + STABILITY_TOL

    # ---- derived forms, checked ---------------------------------------------------
    @property
    def derived(self) -> DerivedCheck | None:
        """How well the zeros-poles-gain reproduce the state space (SISO), else None.

        Checked when a derived form is first used (zeros, poles, gain, the polynomial and
        section views, the frequency response, a long simulation or this attribute; see
        :mod:`sdpkit._derived`); when ``derived.reliable`` is False a warning said so
        then, and the DC gain, the frequency response and every simulation use the state
        space only.
        """
        if not self.is_siso:
            return None
        self._derive()
        return self.__dict__["_check"]

    @cached_property
    def sos_check(self) -> DerivedCheck | None:
        """The second-order sections checked against the state space (SISO z-forms).

        ``simulate`` runs long simulations on the sections only when this is reliable.
        """
        chk = self.derived
        if chk is None or self.zeros is None or self.gain is None:
            return None
        pts, h, s = self._probe
        e, tol = response_error(sos_eval(self.sos, pts), h, s)
        tol = min(tol, SOS_TOL)
        return DerivedCheck(e, tol, bool(chk.reliable and e <= tol), "sos", len(pts), chk.deflated)

    # ---- coefficient views -------------------------------------------------------
    def _need_zpk(self, what: str) -> tuple[np.ndarray, np.ndarray, float]:
        """Zeros, poles and gain of a SISO model (``ValueError`` naming ``what`` otherwise)."""
        if not self.is_siso:
            raise ValueError(f"{what} is defined for SISO models; this one has {self.B.shape[1]} inputs and {self.C.shape[0]} outputs")
        if self.zeros is None or self.gain is None:
            raise ValueError(f"{what}: the zeros of this model could not be computed")
        return np.asarray(self.zeros), np.asarray(self.poles), float(self.gain)

    @property
    def den(self) -> np.ndarray:
        """Denominator in descending powers of z, ``den[0] == 1``."""
        _, p, _ = self._need_zpk("den")
        return np.real(np.poly(p)) if len(p) else np.array([1.0])

    @property
    def num(self) -> np.ndarray:
        """Numerator in descending powers of z, padded to the length of ``den``."""
        z, p, k = self._need_zpk("num")
        nm = k * np.real(np.poly(z)) if len(z) else np.array([k])
        return np.concatenate([np.zeros(len(p) + 1 - len(nm)), nm])

    @cached_property
    def sos(self) -> np.ndarray:
        """Second-order sections ``[b0, b1, b2, 1, a1, a2]`` (scipy.signal's layout)."""
        z, p, k = self._need_zpk("sos")
        if len(p) == 0:
            return np.array([[k, 0, 0, 1, 0, 0]], dtype=float)
        return zpk_to_sos(np.array(z), np.array(p), k)

    def dc_gain(self) -> float | np.ndarray:
        """H(z = 1) from the state space: inf where a pole sits at z = 1 (an array for MIMO)."""
        if self.is_siso:
            h = self.freqresp(np.array([0.0])) if self.stages else ss_eval(self.A, self.B, self.C, self.D, np.ones(1))[0]
            v = h[0]
            return float(v.real) if np.isfinite(v) else float("inf")
        try:
            return np.real(self.C @ np.linalg.solve(np.eye(self.order) - self.A, self.B) + self.D)
        except np.linalg.LinAlgError:
            return np.full((self.C.shape[0], self.B.shape[1]), np.inf)

    def listing(self) -> dict[str, list[float]]:
        """Coefficients the report's way: ascending powers of z.

        For ``tustin`` these are the unnormalized polynomials obtained by substituting
        s = (2/T)(z-1)/(z+1) and multiplying through by (z+1)^n, exactly as the report
        printed them; for other methods, the normalized ``num``/``den`` reversed.
        """
        if "listing" in self.info:
            return {k: list(map(float, v)) for k, v in self.info["listing"].items()}
        return {"num": self.num[::-1].tolist(), "den": self.den[::-1].tolist()}

    # ---- interop ---------------------------------------------------------------------
    def to_scipy(self):
        """A ``scipy.signal.dlti`` (ZerosPolesGain for SISO, StateSpace otherwise)."""
        import scipy.signal as sig

        if self.is_siso and self.zeros is not None:
            return sig.ZerosPolesGain(np.array(self.zeros), np.array(self.poles), self.gain, dt=self.T)
        return sig.StateSpace(self.A, self.B, self.C, self.D, dt=self.T)

    def to_control(self):
        """A python-control discrete system (StateSpace, with ``dt = T``)."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.T)

    # ---- frequency response ----------------------------------------------------------
    def freqresp(self, w: Any) -> np.ndarray:
        """``H(e^{j w T})`` at frequencies ``w`` in rad/s (complex vector for SISO)."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        zz = np.exp(1j * w * self.T)
        if self.is_siso and not self.stages:
            chk = self.derived
            if chk is not None and chk.reliable:
                return zpk_eval(self.zeros, self.poles, self.gain, zz)
            return ss_eval(self.A, self.B, self.C, self.D, zz)[0]
        n = self.order
        out = np.empty((len(w), self.C.shape[0], self.B.shape[1]), dtype=complex)
        for i, z in enumerate(zz):
            if self.stages:
                Bz = sum(Bc * z**c for c, Bc in self.stages)
            else:
                Bz = self.B
            try:
                out[i] = self.C @ np.linalg.solve(z * np.eye(n) - self.A, Bz) + self.D
            except np.linalg.LinAlgError:
                out[i] = np.inf
        return out[:, 0, 0] if self.is_siso else out

    # ---- simulation ----------------------------------------------------------------------
    def simulate(self, u: Any, t_final: float | None = None, *, x0: Any = None, states: bool = False,
                 startup: str | None = None, state: Any = None) -> DiscreteResponse:
        """Simulate the model from rest, from ``x0``, or on from ``state``.

        ``u`` is either an sdpkit signal (sampled at ``0, T, ..., t_final``, and inside
        the step for Runge-Kutta methods) or an array of input samples, shape (N,) for
        one input or (N, m), held over each frame. ``x0``: the model's state, or for
        multistep methods also the continuous plant's state x(0). ``startup`` (methods
        with a history; default the model's option, ``"rk4"``): ``"rk4"``, ``"zero"``,
        ``"repeat"`` or ``"euler"`` (docs/integration.md). ``state``: a response's
        ``final_state``; the run continues at its time (for a signal, ``t_final`` stays
        absolute), so ``simulate(u[:k])`` then ``simulate(u[k:], state=...)`` equals
        ``simulate(u)``. Set ``states=True`` to keep the state trajectory.
        """
        from ._stepping import simulate_model

        return simulate_model(self, u, t_final, x0=x0, states=states, startup=startup, state=state)

    def stepper(self, *, startup: str | None = None, x0: Any = None):
        """A frame-by-frame :class:`sdpkit._stepping.Stepper` (``reset``, ``step(u) -> y``, ``state``)."""
        from ._stepping import Stepper

        return Stepper(self, startup=startup, x0=x0)

    def _fast_path_ok(self) -> bool:
        """Whether the sections' response was shown equal to the state space's (sos_check)."""
        if self.stages or not self.is_siso:
            return False
        chk = self.sos_check
        return chk is not None and chk.reliable

    def _fast_run(self, U: np.ndarray):
        """A long run on the sections, where shown equal to the state-space run, else None.

        Two conditions: the sections' frequency response matches the state space's
        (:attr:`sos_check`), and on this input a state-space run over a probe of
        ``max(4096, 10 / (1 - spectral radius))`` samples (ten time constants of the
        slowest pole, after which the sections' rounding is stationary) agrees with the
        sections to ``SOS_TOL`` of its peak. Where the probe would be most of the run,
        the state space runs it all. Returns ``(y, bad, z)`` with ``z`` the sections'
        delay lines after the run (a continuation goes on from them).
        """
        N = U.shape[0]
        if N < SOS_MIN_SAMPLES or not self._fast_path_ok():
            return None
        rho = self.spectral_radius
        L = N if rho >= 1.0 else int(min(N, max(4096, 10.0 / max(1.0 - rho, 1e-300))))
        if L > N // 2:
            return None
        from . import kernels  # numba: compiled on first use

        u = np.ascontiguousarray(U.reshape(-1))
        z = np.zeros((self.sos.shape[0], 2))  # the sections' delay lines, left as the run ends
        y, bad = kernels.sos_filter_state(np.ascontiguousarray(self.sos), u, z)
        Yp, _, bad_p = kernels.ss_filter(self.A, self.B, self.C, self.D, np.ascontiguousarray(U[:L]), np.zeros(self.order))
        yp = Yp[:, 0]
        if bad_p >= 0 or (0 <= bad < L):
            return None
        peak = float(np.max(np.abs(yp)))
        if float(np.max(np.abs(y[:L] - yp))) > SOS_TOL * peak:
            return None
        return y, bad, z

    def __repr__(self) -> str:
        return f"<DiscreteModel {self.method} T={self.T:g} order={self.order} stable={self.stable}>"


# after the dataclass is made (the fields keep their defaults): the zpk fields read lazily
DiscreteModel.zeros = _ZpkField(0, "zeros")  # type: ignore[assignment]
DiscreteModel.poles = _ZpkField(1, "poles")  # type: ignore[assignment]
DiscreteModel.gain = _ZpkField(2, "gain")  # type: ignore[assignment]
