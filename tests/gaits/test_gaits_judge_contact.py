"""The judge of an iterate whose first state is already at a heel strike (issue 16 item 2:
the KW table's 5 km/h 0.6 m +4.3 deg search crashed with ZeroDivisionError in session 9).

The simulator takes the heel strike of a pre-impact first state (swing foot on the ground,
ahead, moving down) at t = 0, so the stride's period is 0 and the speed step length /
period divided by zero. Reproduced on the committed level KW gait: its own pre-impact state
x_minus, given as a transcription's first state. The judge must fail it with a one-line
reason, not raise."""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest

from ocp.solve import Solution
from ocp.stride import stride
from problems.gaits.gait_file import read_gait
from problems.gaits import judge as judge_module
from problems.gaits.judge import judge
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem

GAIT = Path(__file__).resolve().parents[2] / "results/gaits/kneed/gait_slope_+0.0.h5"


@pytest.fixture(scope="module")
def at_contact():
    stored = read_gait(GAIT)
    attrs = stored["attrs"]
    request = GaitRequest(model="kneed", speed_kmh=float(attrs["speed_kmh"]), step_length=float(attrs["step_length_m"]),
                          slope_deg=float(attrs["slope_deg"]), knee_sequence=str(attrs["knee_sequence"]))
    model = request.build_model()
    p = np.array([stored["control"][c] for c in model.control_names])
    x_minus = stride(model, stored["x0"], p, t_max=3.0).x_minus
    return request, model, p, x_minus


def _solution(x0: np.ndarray, p: np.ndarray, duration: float, step_length: float, success: bool) -> Solution:
    values = {"X0": np.atleast_2d(x0), "P": np.atleast_2d(p), "duration": np.array([[duration]]),
              "step_length": np.array([[step_length]])}
    return Solution(success, "Solve_Succeeded" if success else "Maximum_WallTime_Exceeded", 0.1, 0, 0.0, 0.0,
                    MappingProxyType(values), np.zeros(0), np.zeros(0), np.zeros(0))


def test_stride_from_a_pre_impact_state_has_zero_period(at_contact):
    """The premise: the stride of x_minus ends at once (the cause of the division by zero)."""
    _, model, p, x_minus = at_contact
    assert stride(model, x_minus, p, t_max=3.0).period == 0.0


@pytest.mark.parametrize("success", [True, False])
def test_judge_fails_a_first_state_at_contact_instead_of_raising(at_contact, success):
    request, model, p, x_minus = at_contact
    problem = step_problem(request, model, request.intervals)
    gait = judge(request, model, problem, _solution(x_minus, p, 0.504, 0.7, success))
    assert gait.status == "failed"
    assert "heel strike at t = 0 s" in gait.reason and "\n" not in gait.reason
    assert gait.resim is None and gait.floquet.size == 0
    assert not np.isfinite(gait.resim_speed)


def test_judge_zero_duration_iterate_has_no_speed(at_contact):
    """A (bound-violating) iterate of zero duration: speed NaN, failed, no exception."""
    request, model, p, x_minus = at_contact
    problem = step_problem(request, model, request.intervals)
    gait = judge(request, model, problem, _solution(x_minus, p, 0.0, 0.7, False))
    assert gait.status == "failed" and np.isnan(gait.speed)


def test_judge_fails_a_polish_that_ends_at_contact(at_contact, monkeypatch):
    """The polish of a converged transcription that ends on a state at contact (the same
    crash, from the polished stride, in the frozen-code KW table run of session 10)."""
    request, model, p, x_minus = at_contact
    stored = read_gait(GAIT)
    at_once = stride(model, x_minus, p, t_max=3.0)
    monkeypatch.setattr(judge_module, "polish_fixed_point", lambda *a, **k: (x_minus, at_once, np.eye(len(x_minus)), 0))
    problem = step_problem(request, model, request.intervals)
    gait = judge(request, model, problem, _solution(stored["x0"], p, 0.504, 0.7, True))
    assert gait.status == "failed" and "polished to a first state already at contact" in gait.reason
    assert gait.resim is None and gait.floquet.size == 0
