"""The model cache is imported code: another user's folder or files are refused (issue #16)."""

import os

import pytest

from sdpkit._io import check_private_dir
from sdpkit.errors import UnsafeCacheError
from sdpkit.nonlinear._codegen import kernels_from_source

RHS = "def rhs(X_, U_, P_, OUT_):\n    OUT_[0] = -X_[0]\n"


def _fresh(tmp_path):
    d = tmp_path / "cache"
    d.mkdir(mode=0o700)
    d.chmod(0o700)
    return d


def test_private_folder_accepted(tmp_path):
    d = _fresh(tmp_path)
    (d / "nl_x.py").write_text("x = 1\n")
    (d / "nl_x.py").chmod(0o644)
    assert check_private_dir(d, "the model cache folder", "SDPKIT_CACHE_DIR") == d


@pytest.mark.parametrize("mode", [0o777, 0o775, 0o722, 0o1777])
def test_writable_folder_refused(tmp_path, mode):
    d = _fresh(tmp_path)
    d.chmod(mode)
    with pytest.raises(UnsafeCacheError, match="writable by other users.*SDPKIT_CACHE_DIR"):
        check_private_dir(d, "the model cache folder", "SDPKIT_CACHE_DIR")


def test_writable_file_or_pycache_refused(tmp_path):
    d = _fresh(tmp_path)
    f = d / "nl_abc.py"
    f.write_text("import os\n")
    f.chmod(0o666)
    with pytest.raises(UnsafeCacheError, match="nl_abc.py.*writable"):
        check_private_dir(d, "the model cache folder", "SDPKIT_CACHE_DIR")
    f.chmod(0o644)
    pc = d / "__pycache__"
    pc.mkdir()
    idx = pc / "nl_abc.rhs-3.py311.nbi"
    idx.write_bytes(b"pickle")
    idx.chmod(0o664)
    with pytest.raises(UnsafeCacheError, match="nbi.*writable"):
        check_private_dir(d, "the model cache folder", "SDPKIT_CACHE_DIR")


def test_symlink_refused(tmp_path):
    d = _fresh(tmp_path)
    (d / "nl_x.py").symlink_to(tmp_path / "elsewhere.py")
    with pytest.raises(UnsafeCacheError, match="symbolic link"):
        check_private_dir(d, "the model cache folder", "SDPKIT_CACHE_DIR")


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to give a file to another user")
def test_other_owner_refused(tmp_path):
    d = _fresh(tmp_path)
    f = d / "nl_x.py"
    f.write_text("x = 1\n")
    os.chown(f, 12345, 12345)
    with pytest.raises(UnsafeCacheError, match="owned by another user"):
        check_private_dir(d, "the model cache folder", "SDPKIT_CACHE_DIR")
    os.chown(f, 0, 0)
    os.chown(d, 12345, 12345)
    with pytest.raises(UnsafeCacheError, match="owned by another user"):
        check_private_dir(d, "the model cache folder", "SDPKIT_CACHE_DIR")


def test_compile_refuses_unsafe_cache_before_importing(tmp_path, monkeypatch):
    d = _fresh(tmp_path)
    d.chmod(0o777)
    planted = d / "nl_planted.py"
    planted.write_text("raise SystemExit('planted code ran')\n")
    monkeypatch.setenv("SDPKIT_CACHE_DIR", str(d))
    monkeypatch.delenv("SDPKIT_NO_CACHE", raising=False)
    with pytest.raises(UnsafeCacheError, match="writable by other users"):
        kernels_from_source(RHS + "# unsafe-cache test\n")
    assert not [p for p in d.iterdir() if p.name != "nl_planted.py"]  # nothing written there



def test_parallel_engine_refuses_unsafe_cache_before_importing(tmp_path, monkeypatch):
    """The partitioned-simulation engine loads its generated module through the one
    checked loader (sdpkit._jitcache) too."""
    from sdpkit.parallel._engine import compiled

    d = _fresh(tmp_path)
    d.chmod(0o777)
    monkeypatch.setenv("SDPKIT_CACHE_DIR", str(d))
    monkeypatch.delenv("SDPKIT_NO_CACHE", raising=False)
    with pytest.raises(UnsafeCacheError, match="writable by other users"):
        compiled("def block_rhs(b, X, U, OUT):\n    pass\n# unsafe-cache test\n")
    assert not list(d.iterdir())  # nothing written there
