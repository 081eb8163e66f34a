"""6-DOF model file, automatic partition, cost model, closed loop, project/CLI and MPI."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sdpkit.parallel import auto_partition, linear_system, model_system, simulate, with_feedback
from sdpkit.parallel._cost import PROCESSORS, Processor, format_bits, predict

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "examples"
A_SP = [[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]]
B_SP = [0.01785196, 0.0, -1.379406]


@pytest.fixture(scope="module")
def navion():
    from sdpkit.nonlinear import load_model

    return load_model(EX / "aircraft6dof_model.toml")


def test_6dof_model_trims_and_partitions_longitudinal_from_lateral(navion):
    assert navion.n_states == 12
    assert navion.trim is not None and navion.trim.residual < 1e-10
    s = model_system(navion, "step", t_final=0.5)
    lon, lat = auto_partition(s, 2).named(s.states)
    assert {"u", "w", "q", "theta"} <= set(lon) and {"v", "p", "r", "phi"} <= set(lat)
    # the eigenvalues of the trimmed Navion: short period about -2.50 +- 2.56j (Nelson's
    # Navion short period: wn about 3.6 rad/s, zeta about 0.69)
    ev = np.linalg.eigvals(s.jacobian)
    sp = ev[np.argmin(np.abs(ev - (-2.5 + 2.56j)))]
    assert abs(sp - (-2.496 + 2.556j)) < 0.01


def test_6dof_partitioned_runs_equal_serial_and_agree_with_the_model_loops(navion):
    from sdpkit.nonlinear import simulate as nl_simulate

    s = model_system(navion, "step", t_final=0.4)
    for method, nl in (("ab2", "ab-2"), ("rk4", "rk-4")):
        one = simulate(s, None, method, 0.01, format="native-float64")
        for P in (2, 5, 12):
            run = simulate(s, P, method, 0.01, format="native-float64")
            assert run.X.tobytes() == one.X.tobytes(), (method, P)
        thr = simulate(s, 3, method, 0.01, format="native-float64", threads=2)
        assert thr.X.tobytes() == one.X.tobytes()
        # an independent loop (held inputs are constant after the step at t = 0)
        ref = nl_simulate(navion, nl, 0.01, "step")
        np.testing.assert_allclose(one.X, ref.X[:41], rtol=1e-12, atol=1e-9)
    e32 = simulate(s, None, "ab2", 0.01, format="binary32")
    p32 = simulate(s, 4, "ab2", 0.01, format="binary32")
    assert e32.X.tobytes() == p32.X.tobytes()
    tight = s.reference(0.01, 40)
    assert np.abs(e32.X - tight).max() < 5e-3


def test_cost_model_counts_by_hand_on_the_short_period():
    s = linear_system(A_SP, B_SP, t_final=1.0)
    # rows: alpha 2 A-terms + 1 B-term, theta 1 term, q 2 + 1: 7 mul, 4 add; AB-2: 2 mul, 2 add per state
    p = predict(s, auto_partition(s, 1), "ab2", "synchronous", "am9511-1977", format="binary32")
    assert p.exchanges == 0 and p.comm_s == 0
    assert p.frame_s == pytest.approx(13 * 84e-6 + 10 * 180e-6, rel=1e-12)
    part = auto_partition(s, 3)
    q = predict(s, part, "rk4", "synchronous", "am9511-1977", format="binary32")
    assert q.exchanges == 4
    comm = 4 * (50e-6 + 3 * 32e-6)
    assert q.comm_s == pytest.approx(comm)
    # the costliest single-state block: alpha or q, 4 stages of (3 mul, 2 add) + RK4's sums
    # (3 stage updates: 3 mul 3 add; final: 3 adds, 2 doublings, 1 add, 1 mul)
    work = 4 * (3 * 84e-6 + 2 * 180e-6) + 4 * 84e-6 + 9 * 180e-6
    assert q.frame_s == pytest.approx(work + comm)
    pp = predict(s, part, "rk4", "pipelined", "am9511-1977", format="binary32")
    assert pp.frame_s == pytest.approx(max(work, 50e-6 + 3 * 32e-6))
    # a longer word than the processor's: adds x2, the rest x4
    w = predict(s, auto_partition(s, 1), "ab2", "synchronous", "am9511-1977", format="sdp47")
    assert w.frame_s == pytest.approx(13 * 84e-6 * 4 + 10 * 180e-6 * 2)
    assert format_bits("binary32") == 32 and format_bits("binary64") == 64
    for proc in PROCESSORS.values():
        assert proc.source
    with pytest.raises(ValueError, match="op_time"):
        Processor("x", {"add": 1e-9}, 32, 0.0, 0.0)


def test_closed_loop_pitch_hold_is_the_feedback_matrix_and_its_reference_is_exact():
    s = linear_system(A_SP, B_SP, u=0.0, t_final=2.0, states=["alpha", "theta", "q"])
    c = with_feedback(s, "u1", {"theta": 1.0, "q": 0.5}, {"theta": 0.05})
    Acl = np.array(A_SP) + np.outer(B_SP, [0.0, 1.0, 0.5])
    np.testing.assert_array_equal(c.jacobian, Acl)
    from scipy.linalg import expm

    ref = c.reference(0.1, 20)
    M = np.zeros((4, 4))
    M[:3, :3] = Acl
    M[:3, 3] = np.array(B_SP) * (-0.05)
    x = expm(M * 2.0) @ np.array([0, 0, 0, 1.0])
    np.testing.assert_allclose(ref[-1], x[:3], rtol=1e-10, atol=1e-13)
    run = simulate(c, 2, "rk4", 0.01)
    assert abs(run.X[-1, 1] - x[1]) < 1e-8  # theta approaches its command
    with pytest.raises(ValueError, match="unstable"):
        with_feedback(s, "u1", {"theta": -1.0}, {"theta": 0.05})
    with pytest.raises(ValueError, match="unknown input"):
        with_feedback(s, "de", {"theta": 1.0})


def test_closed_loop_6dof(navion):
    s = model_system(navion, "pitch", t_final=2.0)
    c = with_feedback(s, "de", {"theta": 1.0, "q": 0.5}, {"theta": 0.02})
    r1 = simulate(c, None, "ab2", 0.01, format="native-float64")
    r2 = simulate(c, 2, "ab2", 0.01, format="native-float64")
    assert r1.X.tobytes() == r2.X.tobytes()
    ref = c.reference(0.01, 200)
    assert np.abs(r1.X - ref)[:, 7].max() < 1e-4
    th0 = s.x0[7]
    assert ref[-1, 7] - th0 > 0.005  # the pitch attitude moves toward its command


def _project(tmp_path: Path, extra: str = "") -> Path:
    p = tmp_path / "par.toml"
    p.write_text(f"""
[system]
A = {A_SP}
B = [[0.01785196], [0.0], [-1.379406]]
C = [[1.0, 0.0, 0.0]]

[parallel]
methods = ["euler", "ab2"]
formats = ["binary32"]
P = [1, 2, 9]
schemes = ["synchronous", "pipelined"]
T = [0.05, 0.025]
baseline_T = 0.03125
measure_threads = 2
answer_P = [1, 2]
error_budget = 1.0
{extra}

[[parallel.case]]
name = "sp"
system = true
t_final = 1.0
""")
    return p


def _sdp(*args):
    from typer.testing import CliRunner

    from sdpkit.cli import app

    return CliRunner().invoke(app, list(args))


def test_cli_parallel_json_and_report(tmp_path):
    out = tmp_path / "rep"
    r = _sdp("parallel", str(_project(tmp_path)), "--json", "--out", str(out))
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert (out / "report.html").is_file() and (out / "parallel_answer_0.png").is_file()
    assert (out / "parallel_configurations.csv").is_file()
    cfgs = d["configurations"]
    assert len(cfgs) == 2 * 2 * 2 * 2  # P = 9 skipped (3 states)
    for c in cfgs:
        for k in ("method", "P", "scheme", "format", "T", "error", "predicted_frame_s", "measured_frame_s"):
            assert k in c
        assert c["measured_frame_s"] is not None and c["measured_frame_s"] > 0
        assert set(c["predicted_frame_s"]) >= {"am9511-1977", "modern-core"}
    sync = {(c["method"], c["T"], c["P"]): c["error"] for c in cfgs if c["scheme"] == "synchronous"}
    for (m, T, _P), e in sync.items():
        assert e == sync[(m, T, 1)]  # synchronous errors do not depend on P
    assert d["answer"] and d["best"]


def test_cli_parallel_bad_input_exits_2(tmp_path):
    r = _sdp("parallel", str(_project(tmp_path, 'bogus = 1')))
    assert r.exit_code == 2 and "error:" in r.output and "bogus" in r.output
    p = _project(tmp_path)
    p.write_text(p.read_text().replace('schemes = ["synchronous", "pipelined"]', 'schemes = ["async"]'))
    r = _sdp("parallel", str(p))
    assert r.exit_code == 2 and "unknown scheme" in r.output
    p = _project(tmp_path)
    p.write_text(p.read_text().replace("T = [0.05, 0.025]", "T = [0.0]"))
    r = _sdp("parallel", str(p))
    assert r.exit_code == 2 and "[parallel.T] must be a non-empty list of frame times in seconds > 0" in r.output
    assert "Traceback" not in r.output
    # no default frame times: T and baseline_T must be given
    for line, key in (("T = [0.05, 0.025]\n", "[parallel.T]"), ("baseline_T = 0.03125\n", "[parallel.baseline_T]")):
        p = _project(tmp_path)
        p.write_text(p.read_text().replace(line, ""))
        r = _sdp("parallel", str(p))
        assert r.exit_code == 2 and key in r.output and "Traceback" not in r.output, r.output


def _mpi_ok() -> bool:
    if shutil.which("mpirun") is None:
        return False
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _mpi_ok(), reason="no MPI runtime (mpirun) or mpi4py")
def test_mpi_two_ranks_equal_one_thread(tmp_path):
    spec = {"linear": {"A": A_SP, "B": B_SP, "t_final": 0.1}, "partition": [[0, 2], [1]], "method": "rk4",
            "T": 0.01, "format": "binary32"}
    sp = tmp_path / "spec.json"
    sp.write_text(json.dumps(spec))
    out = tmp_path / "out.npz"
    env = dict(os.environ, OMPI_MCA_mpi_yield_when_idle="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    r = subprocess.run(["mpirun", "--allow-run-as-root", "--oversubscribe", "-n", "2", sys.executable, "-m",
                        "sdpkit.parallel._mpi", str(sp), str(out)], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    d = np.load(out)
    one = simulate(linear_system(A_SP, B_SP, t_final=0.1), [[0, 2], [1]], "rk4", 0.01, format="binary32")
    assert int(d["ranks"]) == 2
    assert d["X"].tobytes() == one.X.tobytes()
