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
