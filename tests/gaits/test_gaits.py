"""Cyclic gaits by direct transcription, checked by independent re-simulation."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ocp.transcription import METHODS, HermiteSimpson, Trapezoidal
from problems.gaits.candidates import candidate_requests, find_candidates, find_gait
from problems.gaits.judge import RESIM_TOL, best_gait
from problems.gaits.request import GaitRequest
from problems.gaits.walkers import AUTO_CANDIDATES

AW = dict(model="anthropomorphic", speed_kmh=4.0, step_length=0.6)


@pytest.mark.slow
@pytest.mark.parametrize("method,order", [("trapezoidal", 2), ("hermite-simpson", 4)])
def test_every_method_converges_at_its_order_under_resimulation(method, order):
    """Re-simulating the transcription's own initial state, the periodicity error falls as
    h^order: the transcription is consistent with the adaptive integrator. The refined
    orbit re-simulates within 1e-4 and meets the targets; the gait is solved exactly when
    the transcription's own x0 re-simulates within 1e-4."""
    from problems.gaits.judge import judge
    from problems.gaits.strategy import search

    errors = []
    for nodes in (10, 20, 40):  # the method's own convergence: no mesh refinement
        gait = judge(*search(GaitRequest(**AW, method=method, nodes=nodes), refinements=0))
        assert gait.solution.success
        errors.append(gait.transcription_error)
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > order - 0.4), (errors, rates)
    # the refined orbit re-simulates; the gait counts as solved only if the transcription
    # itself re-simulates and the refinement moved x0 by at most 1e-4 (issue 16 item 1:
    # trapezoidal on 40 intervals, 2.8e-5 but moved 3.5e-4, is not; HS is)
    assert gait.resim_error < RESIM_TOL
    assert gait.status != "solved" or gait.transcription_error <= RESIM_TOL
    if method == "hermite-simpson":
        assert gait.status == "solved", gait.reason
    assert abs(gait.resim_speed * 3.6 - 4.0) < 1e-3 * 4.0
    assert abs(gait.resim_step_length - 0.6) < 1e-3 * 0.6


@pytest.mark.slow
def test_methods_agree_on_the_controls():
    kappa = [find_gait(GaitRequest(**AW, method=m, nodes=40)).controls["kappa"] for m in METHODS]
    assert np.ptp(kappa) < 2e-3


@pytest.mark.slow
def test_aw_limit_cycle_of_fixed_controls_recovers_the_gait():
    """Fixing (kappa, iota) of a solved gait and leaving speed and step length free must
    find the same gait again: two formulations, one answer."""
    gait = find_gait(GaitRequest(**AW, nodes=30))
    cycle = find_gait(GaitRequest(model="anthropomorphic", speed_kmh=None, step_length=None,
                                  fixed_controls=gait.controls, nodes=30))
    assert cycle.status == "solved", cycle.reason
    assert cycle.step_length == pytest.approx(0.6, abs=1e-5)
    assert cycle.speed * 3.6 == pytest.approx(4.0, abs=1e-4)
    assert np.allclose(cycle.x0, gait.x0, atol=1e-5)


@pytest.mark.slow
def test_kneed_gait_respects_the_knee_limits_and_resimulates():
    """The efficient KW gait (level, 5 km/h, 0.7 m; Radau-5): knee strike and release happen
    in the re-simulation where the transcription put its phase boundaries, the limits only
    push, and the transcription's own first state returns to itself within 1e-4."""
    gait = find_gait(GaitRequest(model="kneed", slope_deg=0.0, speed_kmh=5.0, step_length=0.7,
                                 knee_sequence="strike-release", method="radau5", nodes=36))
    assert gait.status == "solved", gait.reason
    assert gait.transcription_error <= RESIM_TOL
    W = [np.asarray(gait.solution.values[f"W{i}"]) for i in range(len(gait.problem.phases))]
    assert min(w.min() for w in W) >= -1e-9
    knees = gait.states[:, 1:3] @ np.array([1.0, -1.0]), gait.states[:, 3] - gait.states[:, 4]
    assert min(k.min() for k in knees) >= -1e-8
    boundaries = np.cumsum([float(np.asarray(gait.solution.values[f"T{i}"]).squeeze())
                            for i in range(len(gait.problem.phases))])[:-1]
    events = [e for e in gait.resim.trajectory.events if e.kind != "heel_strike"]
    assert [e.kind for e in events] == ["limit:swing_knee", "release:stance_knee"]
    assert np.allclose([e.time for e in events], boundaries, atol=5e-3)


def test_interpolation_is_exact_for_the_method_polynomials():
    t = np.linspace(0.0, 1.0, 5)
    fine = np.linspace(0.0, 1.0, 33)
    X, F = (t**2)[:, None], (2 * t)[:, None]
    assert np.allclose(Trapezoidal().interpolate(t, X, F, fine).ravel(), fine**2)
    X, F = (t**3)[:, None], (3 * t**2)[:, None]
    assert np.allclose(HermiteSimpson().interpolate(t, X, F, fine).ravel(), fine**3)


@pytest.mark.slow
def test_uphill_kneed_gait_with_free_knees_contacts_on_a_bent_knee():
    """4.3 deg uphill, 5 km/h, 0.7 m with the knee limits never reached: the gait
    re-simulates (events: heel strike only), the knees stay off their limits, and the
    swing knee is bent at contact, as the thesis reports for uphill gaits.

    Also issue 16 item 1 on the unstable free family, whose flow amplifies a node error
    several hundred times over a step (Hermite-Simpson on 90 intervals re-simulated its
    own x0 with error 6e-3 in an old table's level gait): with Radau-5 the transcription's
    own first state re-simulates within 1e-4. (A level twin of this test, the same cold
    free search on flat ground, was removed as a duplicate of this check: 132 s.)"""
    gait = find_gait(GaitRequest(model="kneed", slope_deg=4.3, speed_kmh=5.0, step_length=0.7, knee_sequence="free",
                                 method="radau5", nodes=36))
    assert gait.status == "solved", gait.reason
    assert gait.resim_error <= 1e-4 and gait.transcription_error <= 1e-4
    assert [e.kind for e in gait.resim.trajectory.events] == ["heel_strike"]
    stance_knee = gait.states[:, 1] - gait.states[:, 2]
    swing_knee = gait.states[:, 3] - gait.states[:, 4]
    assert min(stance_knee.min(), swing_knee.min()) > 0.0
    assert np.degrees(swing_knee[-1]) > 5.0


def test_auto_keeps_the_cheapest_gait_that_resimulates():
    def fake(status, cost, resim):
        return SimpleNamespace(status=status, solution=SimpleNamespace(cost=cost), resim_error=resim)

    cheap_failed, solved, cheaper_solved = fake("failed", 0.01, 2e-3), fake("solved", 0.3, 1e-9), fake("solved", 0.2, 1e-6)
    assert best_gait([cheap_failed, solved, cheaper_solved]) is cheaper_solved
    assert best_gait([fake("failed", 0.1, float("nan")), cheap_failed]) is cheap_failed
    requests = candidate_requests(GaitRequest(model="kneed", knee_sequence="auto"))
    assert [r.knee_sequence for r in requests] == list(AUTO_CANDIDATES)
    assert candidate_requests(GaitRequest(model="anthropomorphic")) == (GaitRequest(model="anthropomorphic"),)


@pytest.mark.slow
def test_candidates_in_processes_equal_the_sequential_search():
    """Two Anthropomorphic Walker gaits searched in two spawned processes come back (by
    pickle, the step problem rebuilt from the request) equal to the same searches in this
    process: controls, iterate, verdict and the derived times and states."""
    requests = [GaitRequest(model="anthropomorphic", speed_kmh=s, step_length=0.6, nodes=30) for s in (4.0, 4.5)]
    here = find_candidates(requests, workers=1)
    finished = []
    there = find_candidates(requests, workers=2, on_done=finished.append)
    assert sorted(g.request.speed_kmh for g in finished) == [4.0, 4.5]
    for a, b in zip(here, there):
        assert a.request == b.request and a.status == b.status == "solved"
        assert np.array_equal(a.solution.w, b.solution.w) and a.controls == b.controls
        assert np.array_equal(a.times, b.times) and np.array_equal(a.states, b.states)
        assert a.resim_error == b.resim_error
