"""sdpkit.executor: task order, per-task seeds, journals and resuming, executor errors."""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from sdpkit.errors import InputError
from sdpkit.executor import Journal, check_executor, executor_session, map_tasks

CALLS: list[int] = []


def _square(x):
    CALLS.append(x)
    return x * x


def _draw(x, seed):
    return [x, float(np.random.default_rng(seed).standard_normal())]


class _Stop(Exception):
    pass


def test_order_and_seeds_do_not_depend_on_what_runs_the_tasks(dask_client):
    tasks = list(range(23))
    serial = map_tasks(_draw, tasks, executor="serial", seed=7)
    with ThreadPoolExecutor(4) as pool:
        threads = map_tasks(_draw, tasks, executor=pool, seed=7)
    dask = map_tasks(_draw, tasks, executor=dask_client, seed=7)
    assert serial == threads == dask
    assert [r[0] for r in serial] == tasks
    # the seeds are SeedSequence(7).spawn(n), by position
    kids = np.random.SeedSequence(7).spawn(len(tasks))
    assert [r[1] for r in serial] == [float(np.random.default_rng(k).standard_normal()) for k in kids]
    assert len({r[1] for r in serial}) == len(tasks)


def test_journal_resumes_only_the_missing_tasks(tmp_path):
    path = tmp_path / "run.jsonl"
    jr = Journal(path, "fp-1")
    ticks = []

    def stop_after_four():
        ticks.append(1)
        if len(ticks) == 4:
            raise _Stop

    CALLS.clear()
    with pytest.raises(_Stop):
        map_tasks(_square, list(range(6)), executor="serial", journal=jr, stage="sq", progress=stop_after_four)
    assert CALLS == [0, 1, 2, 3]
    # a torn last line (a crash mid-write) is ignored
    with open(path, "a", encoding="utf-8") as fh:
        fh.write('{"stage": "sq", "index": 4, "resu')
    CALLS.clear()
    again = Journal(path, "fp-1", resume=True)
    assert sorted(again.done("sq")) == [0, 1, 2, 3]
    out = map_tasks(_square, list(range(6)), executor="serial", journal=again, stage="sq")
    assert out == [0, 1, 4, 9, 16, 25]
    assert CALLS == [4, 5] and again.resumed == 4
    with pytest.raises(InputError, match="another run"):
        Journal(path, "fp-2", resume=True)
    again.remove()
    assert not path.exists()


def test_journal_floats_round_trip_exactly(tmp_path):
    vals = [0.1, 1 / 3, 1e-310, 1.7976931348623157e308, float("inf"), -0.0]
    jr = Journal(tmp_path / "j.jsonl", "x")
    for i, v in enumerate(vals):
        jr.record("s", i, [v, {"nan": float("nan")}])
    back = Journal(tmp_path / "j.jsonl", "x", resume=True).done("s")
    assert [back[i][0] for i in range(len(vals))] == vals
    assert np.isnan(back[0][1]["nan"])
    head = json.loads((tmp_path / "j.jsonl").read_text().split("\n")[0])
    assert head["fingerprint"] == "x"


def test_bad_executors_are_refused():
    with pytest.raises(InputError, match="unknown executor"):
        check_executor("cluster")
    with pytest.raises(InputError):
        check_executor(3)
    with pytest.raises(InputError, match="positive integer"):
        map_tasks(_square, [1], executor="serial", workers=0)


def test_unreachable_scheduler_is_one_error_fast(monkeypatch):
    pytest.importorskip("distributed")
    import time

    import sdpkit.executor as ex

    monkeypatch.setattr(ex, "CONNECT_TIMEOUT", 1.0)
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="cannot reach the Dask scheduler"):
        with executor_session("tcp://127.0.0.1:9"):
            pass
    assert time.perf_counter() - t0 < 20


def test_import_sdpkit_does_not_import_dask():
    code = "import sys, sdpkit, sdpkit.executor; print(any(m.split('.')[0] in ('dask', 'distributed') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
