"""Issue 12 item 1 on pelvis-relative tracks: the corrupted OpenSim walk without global
position should end in a certified local minimum (the exact Newton decrement,
:mod:`problems.smooth.stage`), as the committed corpus run records it
(``results/smooth/*/summary.json``, ``smoother_stages``: the last stage's status). Not met:
a strict xfail with what was measured (one thread, ``problems.smooth.smoother`` defaults)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from problems.smooth.stage_monitor import CONVERGED

RESULTS = Path(__file__).resolve().parents[2] / "results" / "smooth"
CASE = "opensim_gait2354_walk-relative"


@pytest.mark.xfail(strict=True, reason=(
    "measured: corpus run 8f90df8 (2 s, one 60 Hz stage): Gauss_Newton_Decrement_Not_Certified after 84 "
    "iterations; its first second (8f90df8): the exact Hessian has 12 negative eigenvalues, from E_root's "
    "second derivative (-9931 / -2804 / -986 along the 3 lowest eigenvectors: the unilateral allocation is "
    "concave there); first 0.6 s at 3062b3c (one 60 Hz stage, 37 frames): the Gauss-Newton run "
    "itself stalls (153 iterations, Solved_To_Acceptable_Level, Gauss-Newton decrement 33.5 against the "
    "tolerance 0.56) where the exact Hessian has only 2 small negative eigenvalues (-0.048, -0.026), so "
    "negative-curvature steps along them lower E by < 1e-3 and two Gauss-Newton restarts from there (11 + 17 "
    "iterations) lower it 5602.64 -> 5601.08 with the decrement at 35-39; polish='exact' (30 iterations, "
    "8f90df8) did not certify either"))
def test_the_pelvis_relative_opensim_walk_ends_certified():
    summaries = sorted(RESULTS.glob("*/summary.json"))
    assert summaries, f"no corpus run under {RESULTS}"
    for path in summaries:
        stages = json.loads(path.read_text())["smoother_stages"][CASE]
        assert stages[-1]["status"] == CONVERGED, (path, stages[-1]["status"])
