"""The compiled-prior cache is private: a directory another user could write to is never used.

The cache holds shared libraries that are loaded into the process (``casadi.external``), so a
world- or group-writable directory (anyone could plant a library under the expected name) must
be refused, and the Functions must still evaluate (in CasADi's VM) with the same numbers.
"""

from __future__ import annotations

import os
import stat

import casadi as ca
import numpy as np
import pytest

from problems.track.priors import compiled


def _square() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("square_for_cache_test", [x], [x * x])


def test_cache_directory_is_private(tmp_path, monkeypatch):
    monkeypatch.setattr(compiled.tempfile, "gettempdir", lambda: str(tmp_path))
    cache = compiled._private_cache()
    mode = stat.S_IMODE(os.stat(cache).st_mode)
    assert mode & 0o077 == 0, oct(mode)
    assert os.stat(cache).st_uid == os.getuid()


def test_world_writable_cache_is_refused_and_vm_still_exact(tmp_path, monkeypatch):
    monkeypatch.setattr(compiled.tempfile, "gettempdir", lambda: str(tmp_path))
    cache = tmp_path / f"physmotion_priors_cache-{os.getuid()}"
    cache.mkdir()
    os.chmod(cache, 0o777)
    with pytest.raises(OSError, match="not a private directory"):
        compiled._private_cache()
    functions = compiled.compile_functions([_square()], "cache_test")
    out = functions["square_for_cache_test"](ca.DM([3.0, -2.0]))
    np.testing.assert_array_equal(np.asarray(out).ravel(), [9.0, 4.0])
    assert list(cache.iterdir()) == []


needs_compiler = pytest.mark.skipif(compiled.shutil.which("gcc") is None and compiled.shutil.which("cc") is None,
                                    reason="no C compiler on the PATH")


@needs_compiler
def test_corrupt_cached_library_is_rebuilt(tmp_path, monkeypatch):
    """A cached library that does not load (here replaced by garbage right after it was
    built) is rebuilt once and loaded: compiled, not the VM, and the same numbers."""
    monkeypatch.setattr(compiled.tempfile, "gettempdir", lambda: str(tmp_path))
    real, calls = compiled._library, []

    def corrupting(compiler, source, name, rebuild=False):
        path = real(compiler, source, name, rebuild)
        calls.append(rebuild)
        if not rebuild:
            with open(path + ".garbage", "wb") as f:
                f.write(b"not a shared library")
            os.replace(path + ".garbage", path)
        return path

    monkeypatch.setattr(compiled, "_library", corrupting)
    f = compiled.compile_functions([_square()], "corrupt_test")["square_for_cache_test"]
    assert calls == [False, True]
    assert f.class_name() != "SXFunction"  # the rebuilt library, not the VM's Function
    np.testing.assert_array_equal(np.asarray(f(ca.DM([3.0, -2.0]))).ravel(), [9.0, 4.0])


@needs_compiler
def test_cache_key_follows_the_compiler_version(tmp_path, monkeypatch):
    """The same source and compiler path under another ``--version`` text gets another
    library (a compiler upgraded in place never reuses the old one's)."""
    monkeypatch.setattr(compiled.tempfile, "gettempdir", lambda: str(tmp_path))
    source = tmp_path / "k.c"
    source.write_text("double k(double x) { return 2.0 * x; }\n")
    compiler = compiled.shutil.which("gcc") or compiled.shutil.which("cc")
    paths = []
    for version in ("cc 1.0", "cc 2.0"):
        monkeypatch.setattr(compiled, "_compiler_version", lambda c, v=version: v)
        paths.append(compiled._library(compiler, str(source), "k"))
    assert paths[0] != paths[1] and all(os.path.exists(p) for p in paths)
