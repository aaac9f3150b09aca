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


@pytest.mark.xfail(strict=True, reason="measured (results/bench/smooth.json, code 89bf8df: the smoother's OpenBLAS "
                   "limit, 1 thread; smooth slot, load 6.9-5.6): the command on the 4 s run to 120 Hz was stopped "
                   "unfinished after 780.3 s wall (412.1 s CPU: under the load it got about half a core); 30 Hz stage "
                   "92 iterations, 142.7 s; 60 Hz stage 49, 132.8 s; the 120 Hz stage (481 frames) unfinished after "
                   "the remaining ~490 s. At 4fdcb95 (OpenBLAS's own threads, load 4.2-2.1) it finished in 647.3 s "
                   "(487.1 s CPU), exit 1 (the 120 Hz stage not certified)")
def test_whole_command_on_4_s_at_120_hz_within_60_s(bench):
    whole = bench["whole_4s_120hz"]
    assert whole["exit_code"] == 0 and whole["seconds"] <= 60.0


def test_ipopt_at_least_10x_faster_than_lbfgsb_to_the_same_energy(bench):
    """The time of each to the lower final energy (+1e-4 relative); where L-BFGS-B never gets
    there before it is stopped at ``--lbfgs-factor`` times IPOPT's time, that factor is a lower
    bound of the ratio (measured, code a01c0d8, 30 Hz stage of 1 s of the walk: IPOPT 11.8 s to
    463.31, L-BFGS-B at 522.05 after 118.0 s = 10.0x, 5424 evaluations)."""
    solvers = bench["solvers"]
    ratio = solvers["ratio_lbfgsb_over_ipopt"]
    if ratio is None:
        assert solvers["lbfgsb_to_target_s"] is None and solvers["ipopt_to_target_s"] is not None
        ratio = solvers["ratio_lower_bound"]
    assert ratio is not None and ratio >= 10.0
