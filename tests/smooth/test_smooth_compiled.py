"""Compiled CasADi Functions (problems.common.compiled): the same numbers bit for bit as
CasADi's VM, the disk cache (one library per hash of the C, renamed into place), the switch
off, and the fallback to the VM without a compiler or when it fails (issue 12 item 6)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from problems.common import compiled
from problems.common.compiled import Compilation, compile_functions
from problems.smooth.mapped import Mapped

needs_compiler = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler on the PATH")


def _function(name: str = "tiny_block") -> ca.Function:
    """A small block with the operations the smoother's have (log1p, tanh, exp, products)."""
    q, t = ca.SX.sym("q", 4), ca.SX.sym("t", 2)
    e = ca.log1p(ca.sumsqr(q - t[0]) / 0.03) + ca.tanh(-50 * q[1]) * ca.exp(t[1] * q[2]) + q[0] * q[3] ** 3
    h, g = ca.hessian(e, q)
    return ca.Function(name, [q, t], [ca.densify(h), g, e])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(compiled.ENV_CACHE, str(tmp_path / "cache"))
    monkeypatch.delenv(compiled.ENV_SWITCH, raising=False)
    return tmp_path / "cache"


@needs_compiler
def test_compiled_function_gives_the_vms_numbers_bit_for_bit_and_is_cached(cache):
    f = _function()
    first = Compilation([f], "tiny")
    loaded = first.wait()
    assert loaded is not None and first.error is None
    libraries = sorted(p.name for p in cache.iterdir())
    assert libraries == [first.library.name] and first.library.suffix == ".so"   # no temporary left behind
    rng = np.random.default_rng(0)
    X, P = rng.normal(size=(50, 4)), rng.normal(size=2)
    vm = [r.copy() for r in Mapped(f, 50, shared=(1,))(X, P)]
    native = Mapped(loaded["tiny_block"], 50, shared=(1,))(X, P)
    assert all(np.array_equal(a, b) for a, b in zip(vm, native))
    again = Compilation([f], "tiny")                    # the same C: taken from the cache, no compiler run
    assert again._child is None and again.library == first.library and again.functions() is not None
    other = Compilation([_function("other_block")], "tiny")
    assert other.library != first.library               # other C, other hash
    other.close()


def test_switched_off_or_without_compiler_the_plain_functions_are_used(cache, monkeypatch):
    f = _function()
    monkeypatch.setenv(compiled.ENV_SWITCH, "0")
    assert compile_functions([f], "tiny")["tiny_block"] is f
    off = Compilation([f], "tiny")
    assert off.functions() is None and off.library is None and "off" in off.error
    monkeypatch.delenv(compiled.ENV_SWITCH)
    monkeypatch.setattr(compiled.shutil, "which", lambda name: None)
    assert compile_functions([f], "tiny")["tiny_block"] is f
    assert not cache.exists()


@needs_compiler
def test_a_failing_compiler_falls_back_to_the_vm(cache, monkeypatch, tmp_path):
    fake = tmp_path / "bin" / "gcc"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho broken >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setattr(compiled, "compiler", lambda: str(fake))
    f = _function()
    failed = Compilation([f], "tiny")
    assert failed.wait() is None and "compiler failed (3)" in failed.error
    assert [p for p in cache.iterdir()] == []           # nothing half-written stays in the cache
    assert compile_functions([f], "tiny")["tiny_block"] is f
