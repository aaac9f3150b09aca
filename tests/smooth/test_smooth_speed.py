"""Issue 12 item 6's targets against the committed benchmark (``python -m bench.smooth``,
``results/bench/smooth.json``): the numbers are measured there (minutes in the heavy slot),
these tests only hold the record to the targets. The targets not met are strict xfails
with the measured numbers: rerunning the bench after a fix turns them into failures to
remove."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "results" / "bench" / "smooth.json"


@pytest.fixture(scope="module")
def bench() -> dict:
    return json.loads(BENCH.read_text())


def test_one_iteration_costs_at_most_2_3x_per_doubling_of_the_length(bench):
    """2 -> 4 -> 8 s of walk at 120 Hz: Hessian and gradient, wall and CPU."""
    for step, ratios in bench["scaling"]["per_doubling"].items():
        for key in ("hessian_s", "hessian_cpu_s", "gradient_s", "gradient_cpu_s"):
            assert ratios[key] <= 2.3, (step, key, ratios[key])
    assert set(bench["scaling"]["per_doubling"]) == {"2->4", "4->8"}


@pytest.mark.xfail(strict=True, reason="measured (results/bench/smooth.json, code 8346153, load 33-99): the command "
                   "on the 4 s run to 120 Hz was unfinished after 400 s (378 s CPU; the 30 Hz stage alone: 150 "
                   "iterations, 197 s, not converged, 57.8 left by the Gauss-Newton model)")
def test_whole_command_on_4_s_at_120_hz_within_60_s(bench):
    whole = bench["whole_4s_120hz"]
    assert whole["exit_code"] == 0 and whole["seconds"] <= 60.0


@pytest.mark.xfail(strict=True, reason="measured (code 8346153, load 65-99): IPOPT 40.3 s to energy 1194.6 (68 "
                   "iterations, not converged, 3.23 promised); L-BFGS-B at 1540.5 after 150 s (> 3.7x, a lower bound)")
def test_ipopt_at_least_10x_faster_than_lbfgsb_to_the_same_energy(bench):
    ratio = bench["solvers"]["ratio_lbfgsb_over_ipopt"]
    assert ratio is not None and ratio >= 10.0
