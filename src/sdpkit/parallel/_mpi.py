"""The partitioned run over MPI (mpi4py): one rank per processor, an allgather per exchange.

Each rank builds the same system and arrays (:func:`sdpkit.parallel._simulate.prepare`),
advances its own blocks (blocks dealt round-robin over the ranks) with the compiled stage
of :mod:`sdpkit.parallel._engine`, and after every stage all ranks exchange the states they
wrote (the next stage's states, or the next frames' rows). The arithmetic is the same as in
one thread, so the trajectory equals :func:`sdpkit.parallel.simulate`'s bit for bit. The loop
over frames runs in Python (one compiled call per block and stage), so it shows the method,
not the speed of MPI.

Run it as ``mpirun -n 2 python -m sdpkit.parallel._mpi SPEC.json OUT.npz`` with a JSON spec::

    {"linear": {"A": [[...]], "B": [...], "t_final": 1.0}     # or
     "model": "path/model.toml", "maneuver": "step", "t_final": 1.0,
     "partition": 2, "method": "ab2", "T": 0.01, "scheme": "synchronous",
     "format": "binary32", "extrapolate": false, "rates": null}

Rank 0 writes ``X`` (the trajectory), ``wall_s`` and ``ranks`` to ``OUT.npz``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["mpi_simulate", "system_from_spec"]


def system_from_spec(spec: Mapping[str, Any]):
    from ._system import linear_system, model_system

    if "linear" in spec:
        lin = spec["linear"]
        return linear_system(lin["A"], lin["B"], u=lin.get("u", 1.0), t_final=float(lin.get("t_final", 1.0)))
    if "model" in spec:
        from ..nonlinear import load_model

        return model_system(load_model(spec["model"]), spec.get("maneuver"), t_final=spec.get("t_final"))
    raise ValueError("the spec needs 'linear' or 'model'")


def mpi_simulate(comm, system, partition=None, method="ab2", T=None, **kw) -> tuple[np.ndarray, float]:
    """Run on the ranks of ``comm``; returns ``(X, wall_s)`` on every rank."""
    from ._simulate import prepare

    pr = prepare(system, partition, method, T, **kw)
    size, rank = comm.Get_size(), comm.Get_rank()
    P = pr.part.P
    mine = [b for b in range(P) if b % size == rank]
    owner = np.array(pr.part.owner)
    cols = [np.flatnonzero(owner % size == r) for r in range(size)]
    stage = pr.mod._t_stage
    X, S, Ks, Fh, nst, tail = pr.X, pr.S, pr.Ks, pr.Fh, pr.nst, pr.tail
    rmax = int(np.max(tail[3]))
    v = np.empty(system.n)
    C = np.empty(max(pr.n_cse, 1))
    N = X.shape[0] - 1
    st = pr.st0.copy()
    comm.Barrier()
    t0 = time.perf_counter()
    for k in range(N):
        hi = min(k + rmax, N)
        for s in range(int(nst[k])):
            for b in mine:
                stage(b, k, s, X, S, Ks, Fh, *tail, pr.fp, st, v, C)
            own = cols[rank]
            sn = min(s + 1, S.shape[0] - 1)
            sent = (S[sn, own].copy(), X[k + 1:hi + 1, own].copy())
            for r, (srow, xrows) in enumerate(comm.allgather(sent)):
                if r == rank:
                    continue
                S[sn, cols[r]] = srow
                X[k + 1:hi + 1, cols[r]] = xrows
    wall = time.perf_counter() - t0
    return X, wall


def main(argv: list[str]) -> int:  # pragma: no cover - run under mpirun by the tests
    from mpi4py import MPI

    spec = json.loads(Path(argv[0]).read_text())
    system = system_from_spec(spec)
    X, wall = mpi_simulate(
        MPI.COMM_WORLD, system, spec.get("partition"), spec.get("method", "ab2"), float(spec.get("T", 0.01)),
        scheme=spec.get("scheme", "synchronous"), format=spec.get("format", "binary64"),
        extrapolate=bool(spec.get("extrapolate", False)), rates=spec.get("rates"),
    )
    if MPI.COMM_WORLD.Get_rank() == 0:
        np.savez(argv[1], X=X, wall_s=wall, ranks=MPI.COMM_WORLD.Get_size())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
