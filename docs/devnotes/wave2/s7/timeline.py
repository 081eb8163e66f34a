"""Where a warm ``sdp wordlength`` spends its time: marks (seconds from the start) on stderr
for numba's import, sdpkit.cli's, the references, numba's first dispatch (``refresh``), every
compiled function loaded from the disk cache, every configuration's runs (thread, seconds)
and the end. Run from the repository root: ``python docs/devnotes/wave2/s7/timeline.py``
(session 7)."""
import time, sys
T0 = time.perf_counter()
def mark(w): print(f"{time.perf_counter()-T0:6.3f}  {w}", file=sys.stderr)
import importlib
mark("python up")
import numba.core.base as nb
orig_refresh = nb.BaseContext.refresh
def refresh(self):
    t = time.perf_counter(); orig_refresh(self); d = time.perf_counter() - t
    if d > 0.01: mark(f"numba refresh {d:.3f}")
nb.BaseContext.refresh = refresh
mark("numba imported")
import numba.core.dispatcher as nd, threading
orig_comp = nd.Dispatcher.compile
def comp(self, sig):
    t = time.perf_counter(); r = orig_comp(self, sig); d = time.perf_counter() - t
    mark(f"  [{threading.current_thread().name[-8:]}] load {self.py_func.__name__} {d:.3f}")
    return r
nd.Dispatcher.compile = comp
import sdpkit.precision._studyrun as SR
orig_ce = SR.configuration_errors
def ce(A, B, amp, m, f, r, *a, **k):
    t = time.perf_counter(); E = orig_ce(A, B, amp, m, f, r, *a, **k)
    mark(f"  [{threading.current_thread().name[-8:]}] config {m.name}/{f.name}/{r} {time.perf_counter()-t:.3f}"); return E

import sdpkit.cli as cli
mark("sdpkit.cli imported")
import sdpkit.precision._study as S
orig_rt = S.run_tasks
def rt(*a, **k):
    mark("run_tasks start"); r = orig_rt(*a, **k); mark("run_tasks end"); return r
S.run_tasks = rt
S.configuration_errors = ce
orig_sb = S.single_threaded_blas
import contextlib
@contextlib.contextmanager
def sb():
    mark("refs start (scipy imported)")
    with orig_sb(): yield
    mark("refs end")
S.single_threaded_blas = sb
orig_ws = S.wordlength_study
try:
    cli.main(['wordlength', 'examples/short_period.toml', '--quiet', '--json'])
except SystemExit:
    pass
mark("main returned")
