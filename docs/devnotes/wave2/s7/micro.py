"""CPU of the word-length study's compiled runs per configuration (session 7's measure).

``configuration_errors`` of each of the example's 16 configurations over the study's grid
(22 steps, 356,486 simulation steps a configuration), single thread, min of ``REP`` runs
(default 3); ``SAVE=file.npz`` keeps the errors for a bit-for-bit comparison between trees
(``PYTHONPATH=<tree>/src``). Run from anywhere: ``python docs/devnotes/wave2/s7/micro.py
[method/format/rounding ...]``."""
import os
import sys
import time
import tomllib
from pathlib import Path
import numpy as np
from sdpkit.precision import _study as S
from sdpkit.precision._studyrun import configuration_errors, stacked_references
from sdpkit.precision._formats import get_format
from sdpkit.precision._program import get_integrator, method_arrays
from sdpkit.reference import uniform_states as step_states
doc = tomllib.load(open(Path(__file__).resolve().parents[4] / 'examples' / 'short_period.toml', 'rb'))
A = np.array(doc['system']['A']); B = np.array(doc['system']['B'])
hs = S._steps_grid(None, 1e-4, 0.1, 22, 10.0)
Ns = [max(1, int(round(10.0 / float(T)))) for T in hs]
refs = [step_states(A, B, 1.0, float(T), N) for T, N in zip(hs, Ns)]
REF, OFF = stacked_references(refs)
fine = step_states(A, B, 1.0, 10/4000, 4000); ranges = fine.max(0) - fine.min(0)
rep = int(os.environ.get("REP", "3"))
only = sys.argv[1:] 
tot = 0.0; out = {}
for mname in ("euler", "ab2"):
    m = get_integrator(mname); arr = [method_arrays(m, float(T)) for T in hs]
    for fn in ("binary32", "sdp23", "sdp47", "binary64"):
        for r in ("nearest", "zero"):
            if only and f"{mname}/{fn}/{r}" not in only: continue
            f = get_format(fn); best = 1e9
            for _ in range(rep):
                c = time.thread_time(); E = configuration_errors(A, B, 1.0, m, f, r, "rk4", hs, Ns, REF, OFF, ranges, arr); best = min(best, time.thread_time() - c)
            out[(mname, fn, r)] = E
            tot += best; print(f"{best:.4f}  {mname}/{fn}/{r}  ns/step {best/sum(Ns)*1e9:.0f}", flush=True)
print(f"total {tot:.3f}")
if os.environ.get("SAVE"):
    np.savez(os.environ["SAVE"], **{"/".join(k): v for k, v in out.items()})
