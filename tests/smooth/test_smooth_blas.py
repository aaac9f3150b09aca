"""The smoother's OpenBLAS thread limit (:mod:`problems.smooth.blas`, ``SmoothOptions.blas_threads``):
it reaches every OpenBLAS copy of the process, casadi's (IPOPT's MUMPS) included, holds their
worker threads idle, and restores the counts. That the smoother's results do not depend on it
is measured side by side (``python -m bench.smooth_levers --variants default,blas-none``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (scipy's OpenBLAS loaded, as in a smoothing run)

from problems.smooth.blas import blas_threads, loaded_blas
from problems.smooth.smoother import BLAS_THREADS, SmoothOptions

ROOT = Path(__file__).resolve().parents[2]


def test_every_openblas_incl_casadis_is_limited_then_restored():
    x = ca.SX.sym("x")
    ca.nlpsol("plugin", "ipopt", {"x": x, "f": x * x})      # casadi's OpenBLAS loaded before counting
    before = {b.path: b.get() for b in loaded_blas()}
    with blas_threads(1) as libraries:
        names = [Path(b.path).name for b in libraries]
        assert any("casadi" in n for n in names)                 # IPOPT's, loaded with its plugin
        assert any(n.startswith("libscipy_openblas64_") for n in names)   # numpy's
        assert all(b.get() == 1 for b in libraries)
        assert np.allclose(np.eye(3) @ np.ones((3, 3)), 1.0)
    assert {b.path: b.get() for b in loaded_blas()} == before


def test_none_leaves_the_threads_and_bad_counts_are_refused():
    before = {b.path: b.get() for b in loaded_blas()}
    with blas_threads(None) as libraries:
        assert libraries == [] and {b.path: b.get() for b in loaded_blas()} == before
    with pytest.raises(ValueError):
        with blas_threads(0):
            pass
    with pytest.raises(ValueError):
        SmoothOptions(blas_threads=0)
    assert SmoothOptions().blas_threads == BLAS_THREADS == 1


def test_the_limit_holds_the_worker_threads_idle():
    """In a fresh process (``python -m bench.smooth_blas_reach --json``): numpy's and casadi's
    OpenBLAS workers spend CPU on 600 x 600 products without the limit (where a worker exists:
    more than one core) and none with it; casadi's ``dgemm_`` (the one MUMPS calls) is right."""
    out = subprocess.run([sys.executable, "-m", "bench.smooth_blas_reach", "--json"], cwd=ROOT, check=True,
                         capture_output=True, text=True, timeout=300)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert all(count == 1 for count in report["threads under the limit"].values())
    limited = report["limit 1"]
    assert limited["numpy matmul"]["numpy worker ticks"] == 0
    assert limited["casadi dgemm_"]["casadi worker ticks"] == 0 and limited["casadi dgemm_"]["matches numpy"]
    assert limited["IPOPT solve"]["casadi worker ticks"] == 0 and limited["IPOPT solve"]["status"] == "Solve_Succeeded"
    default = report["default"]
    if report["numpy workers"]:
        assert default["numpy matmul"]["numpy worker ticks"] > 0
    if report["casadi workers"]:
        assert default["casadi dgemm_"]["casadi worker ticks"] > 0
