"""sdpkit._forkmap.fork_map: what the caller sees does not depend on where an item ran
(results in order, warnings in item order, the lowest failing item's exception)."""

from __future__ import annotations

import json
import os
import warnings

import pytest

from sdpkit._forkmap import can_fork, fork_map

needs_fork = pytest.mark.skipif(not can_fork(), reason="fork_map forks on Linux only")


class _Odd(Exception):
    def __init__(self, a, b):  # does not pickle back (two required arguments)
        super().__init__(f"{a}/{b}")


@pytest.mark.parametrize("jobs", [1, 3])
def test_results_in_order_and_done_for_every_item(jobs):
    import time

    seen = []

    def fn(k):
        time.sleep(0.01)  # long enough for a worker to start before this process takes every item
        return k * k, os.getpid()

    out = fork_map(fn, 17, jobs, warm=True, done=lambda k, v: seen.append((k, v[0])))
    assert [v for v, _ in out] == [k * k for k in range(17)]
    assert sorted(seen) == [(k, k * k) for k in range(17)]
    if jobs > 1 and can_fork():
        assert out[0][1] == os.getpid()  # warm: item 0 ran here, before the fork
        assert len({p for _, p in out}) > 1  # ... and the workers did some of the rest


@needs_fork
def test_warnings_raised_here_in_item_order():
    def fn(k):
        warnings.warn(f"item {k}", UserWarning, stacklevel=1)
        return k

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert fork_map(fn, 9, 3) == list(range(9))
    assert [str(w.message) for w in caught] == [f"item {k}" for k in range(9)]
    assert all(w.filename == __file__ for w in caught)


@needs_fork
def test_the_lowest_failing_item_raises_its_own_exception():
    def fn(k):
        if k in (5, 11):
            raise ValueError(f"bad item {k}")
        return k

    with pytest.raises(ValueError, match="bad item 5"):
        fork_map(fn, 16, 3)

    def odd(k):
        if k == 7:
            raise _Odd("x", k)
        return k

    with pytest.raises((RuntimeError, _Odd), match="x/7"):
        fork_map(odd, 12, 2)


@needs_fork
def test_a_result_that_does_not_pickle_is_an_error_naming_it():
    import time

    def fn(k):
        time.sleep(0.05)  # long enough for the worker to take items too
        return lambda: k  # a closure does not pickle

    with pytest.raises(RuntimeError, match="could not be sent back"):
        fork_map(fn, 8, 2)


def test_map_tasks_fork_equals_serial_with_seeds(tmp_path):
    import numpy as np

    from sdpkit.executor import Journal, map_tasks

    def draw(x, seed):
        return [x, float(np.random.default_rng(seed).standard_normal())]

    tasks = list(range(11))
    serial = map_tasks(draw, tasks, executor="serial", seed=3)
    jr = Journal(tmp_path / "j.jsonl", "fp")
    ticks = []
    forked = map_tasks(draw, tasks, executor="fork", seed=3, workers=2, journal=jr, stage="d",
                       progress=lambda: ticks.append(1))
    assert forked == serial and len(ticks) == len(tasks)
    assert sorted(Journal(tmp_path / "j.jsonl", "fp", resume=True).done("d")) == tasks


@needs_fork
def test_sweep_over_forked_periods_equals_the_sweep_here():
    """What `sdp run` does by default (executor "fork"): the same records, orders and notes
    as the sweep in this process, on a lightly damped plant with an unstable AB-2."""
    import numpy as np

    import sdpkit
    from sdpkit.study import sweep

    sys_ = sdpkit.tf([1.0, 0.5], [1.0, 0.2, 4.0, 0.4, 0.1])
    Ts = np.geomspace(0.02, 0.6, 7)
    kw = dict(indices=["mse", "max"], t_final=12.0)
    with warnings.catch_warnings(record=True) as w_here:
        warnings.simplefilter("always")
        here = sweep(sys_, ["tustin", "zoh", "ab2", "rk4"], Ts, [{"kind": "step"}, {"kind": "ramp"}], **kw)
    with warnings.catch_warnings(record=True) as w_fork:
        warnings.simplefilter("always")
        forked = sweep(sys_, ["tustin", "zoh", "ab2", "rk4"], Ts, [{"kind": "step"}, {"kind": "ramp"}],
                       executor="fork", **kw)
    assert repr(forked.records) == repr(here.records) and repr(forked.orders) == repr(here.orders)  # nan-aware
    assert forked.notes == here.notes
    assert [str(w.message) for w in w_fork] == [str(w.message) for w in w_here]
    assert any(r.flag for r in here.records)  # the unstable AB-2 was flagged (a path with notes)


@pytest.mark.parametrize("executor", [None, "fork"])
def test_sweep_here_or_forked_journals_its_periods_and_resumes(tmp_path, executor):
    """`sdp run --resume` on the default executor: a sweep run here or over forked
    processes records each finished period in the journal; an interrupted sweep, resumed,
    computes only the missing periods and gives the records of an uninterrupted one."""
    if executor == "fork" and not can_fork():
        pytest.skip("fork is Linux only")
    import numpy as np

    import sdpkit
    from sdpkit.executor import Journal
    from sdpkit.study import sweep

    sys_ = sdpkit.tf([1.0, 0.5], [1.0, 0.2, 4.0, 0.4, 0.1])
    Ts = np.geomspace(0.02, 0.6, 5)
    args = (sys_, ["tustin", "ab2"], Ts, [{"kind": "step"}])
    kw = dict(indices=["mse", "max"], t_final=12.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        whole = sweep(*args, **kw)
        path = tmp_path / "j.jsonl"
        jr = Journal(path, "fp")
        sweep(*args, executor=executor, journal=jr, stage="s", **kw)
        assert sorted(Journal(path, "fp", resume=True).done("s")) == list(range(len(Ts)))
        # keep the first two periods only: an interrupted run
        lines = path.read_text().splitlines()
        kept = [ln for ln in lines[1:] if json.loads(ln)["index"] in (0, 1)]
        path.write_text("\n".join([lines[0], *kept]) + "\n")
        again = Journal(path, "fp", resume=True)
        resumed = sweep(*args, executor=executor, journal=again, stage="s", **kw)
    assert again.resumed == 2
    assert repr(resumed.records) == repr(whole.records) and repr(resumed.orders) == repr(whole.orders)
    assert resumed.notes == whole.notes


@needs_fork
def test_meanwhile_runs_here_once_while_the_workers_take_the_items():
    """``meanwhile()`` runs in this process after the fork: the forked worker takes the
    items meanwhile (here it takes every item but the warm one before ``meanwhile`` returns)."""
    import time
    from multiprocessing import Value

    finished = Value("l", 0)
    calls = []

    def fn(k):
        with finished.get_lock():
            finished.value += 1
        return k, os.getpid()

    def meanwhile():
        calls.append(os.getpid())
        t0 = time.monotonic()
        while finished.value < 8 and time.monotonic() - t0 < 30:  # items 1..7 by the worker, item 0 here
            time.sleep(0.005)
        calls.append(finished.value)

    out = fork_map(fn, 8, 2, warm=True, meanwhile=meanwhile)
    assert [k for k, _ in out] == list(range(8))
    assert calls == [os.getpid(), 8]  # once, here, and the worker finished the items meanwhile
    assert out[0][1] == os.getpid() and {p for _, p in out[1:]} == {out[1][1]} != {os.getpid()}


@pytest.mark.parametrize("jobs", [1, 2])
def test_meanwhile_runs_once_without_a_fork_and_its_error_stops_the_workers(jobs, tmp_path):
    import time

    calls = []
    assert fork_map(lambda k: k, 0, jobs, meanwhile=lambda: calls.append("empty")) == []
    assert fork_map(lambda k: k, 5, 1, meanwhile=lambda: calls.append("serial")) == list(range(5))
    assert calls == ["empty", "serial"]
    pids = tmp_path / "pids"

    def slow(k):
        with open(pids, "a") as f:
            f.write(f"{os.getpid()}\n")
        time.sleep(0.5)
        return k

    def bad():
        t0 = time.monotonic()
        while jobs > 1 and can_fork() and not pids.exists() and time.monotonic() - t0 < 30:
            time.sleep(0.01)  # a worker has started
        raise KeyError("meanwhile failed")

    with pytest.raises(KeyError, match="meanwhile failed"):
        fork_map(slow, 6, jobs, meanwhile=bad)
    workers = {int(p) for p in pids.read_text().split()} - {os.getpid()} if pids.exists() else set()
    assert len(workers) == (1 if jobs > 1 and can_fork() else 0)
    for pid in workers:  # stopped and reaped, not left running
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


@pytest.mark.parametrize("executor", [None, "fork"])
def test_sweep_meanwhile_runs_once_and_changes_nothing(executor):
    if executor == "fork" and not can_fork():
        pytest.skip("fork is Linux only")
    import sdpkit
    from sdpkit.study import sweep

    sys_ = sdpkit.tf([1.0, 0.5], [1.0, 0.2, 4.0, 0.4, 0.1])
    args = (sys_, ["tustin", "zoh"], [0.05, 0.1, 0.2], [{"kind": "step"}])
    calls = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = sweep(*args, t_final=6.0)
        hooked = sweep(*args, t_final=6.0, executor=executor, meanwhile=lambda: calls.append(os.getpid()))
    assert calls == [os.getpid()]
    assert repr(hooked.records) == repr(plain.records)


def test_sweep_meanwhile_not_callable_is_a_one_line_error():
    import sdpkit
    from sdpkit.study import sweep

    with pytest.raises(TypeError, match=r"^meanwhile must be a function of no arguments or None, got str$"):
        sweep(sdpkit.tf([1.0], [1.0, 1.0]), ["tustin"], [0.1], [{"kind": "step"}], t_final=2.0, meanwhile="now")


@needs_fork
def test_sweep_derive_derives_every_model_in_its_worker_bit_for_bit():
    """``derive=True`` (what the report asks for): the models come back from the forked
    workers derived, with the zeros, poles, gain and check a model derived here has, and no
    warning (the sweep builds its models where warnings are silenced)."""
    import numpy as np

    import sdpkit
    from sdpkit.study import sweep

    sys_ = sdpkit.tf([1.0, 0.5], [1.0, 0.2, 4.0, 0.4, 0.1])
    args = (sys_, ["tustin", "zoh", "ab2", "rk4", "sage-ls"], np.geomspace(0.02, 0.6, 6), [{"kind": "step"}])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lazy = sweep(*args, t_final=12.0, executor="fork")
        eager = sweep(*args, t_final=12.0, executor="fork", derive=True)
    assert repr(eager.records) == repr(lazy.records)
    assert [str(w.message) for w in caught[len(caught) // 2:]] == [str(w.message) for w in caught[:len(caught) // 2]]
    assert set(eager._plan._models) == set(lazy._plan._models) and len(lazy._plan._models) == 30
    for key, m in eager._plan._models.items():
        here = lazy._plan._models[key]
        assert "_zpk" in m.__dict__ and "_zpk" not in here.__dict__  # derived there / not yet here
        for name in ("zeros", "poles"):
            assert np.array_equal(getattr(m, name), getattr(here, name)), (key, name)
        assert m.gain == here.gain and repr(m.derived) == repr(here.derived)
