"""Issue 16 item 5: the swing-lock knee sequences (``problems.gaits.swing_lock``): the
swing knee strikes its limit mid-swing (thesis (4.6)), is held and released before the
heel strike, which lands on a bent knee. Checked: the phases and the margin that keeps
the swing knee off its limit away from its strike and release; the resequenced guess;
the knee strike of the transcription is the impulse-momentum law (4.6), against an
independent implementation (the M-orthogonal projection onto the limits' tangent space);
a gait of the sequence found under the walker's bounds re-simulates within 1e-4 with the
swing knee's strike and release in the exact flow."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from ocp.hybrid import limit_lower_bounds, step_layout
from ocp.stride import stride
from problems.gaits.request import GaitRequest
from problems.gaits.step import LIMIT_MARGIN
from problems.gaits.swing_lock import SWING_LOCK_SEQUENCES, lock_fractions, resequenced, swing_lock_problem
from problems.gaits.walkers import stacked

REQUEST = GaitRequest(model="kneed", speed_kmh=5.0, step_length=0.7, slope_deg=4.3, knee_sequence="bent-contact",
                      method="radau5", nodes=30)


@pytest.fixture(scope="module")
def problems():
    return {name: swing_lock_problem(REQUEST, 30, name) for name in SWING_LOCK_SEQUENCES}


@pytest.mark.parametrize("name", sorted(SWING_LOCK_SEQUENCES))
def test_swing_knee_strikes_is_held_and_released_before_a_bent_contact(problems, name):
    problem = problems[name]
    modes = [phase.locked for phase in problem.phases]
    swing = [m[1] for m in modes]
    # free at both heel strikes, locked in exactly one run of phases (one strike, one release)
    assert not swing[0] and not swing[-1] and sum(a != b for a, b in zip(swing, swing[1:])) == 2
    assert not modes[0][0] and not modes[-1][0] and any(m[0] for m in modes)   # stance knee: bent contact, locks
    assert problem.slope_parameter and problem.intervals == 30
    # the swing knee keeps the margin inside its free phases (no graze at the legs' passing), but
    # not at its strike, its release or the heel strike
    lock = swing.index(True)
    n_points = problem.method.n_points(problem.phases[lock - 1].intervals)
    lower = limit_lower_bounds(problem, lock - 1, n_points)
    edge = 2 * problem.method.points_per_interval
    if lock - 1 > 0:
        assert lower[0, 1] == LIMIT_MARGIN
    assert lower[-1 - edge, 1] == 0.0 and lower[-1, 1] == 0.0
    assert lower[n_points // 2, 1] == LIMIT_MARGIN


def test_swing_lock_rejects_wrong_fractions():
    with pytest.raises(ValueError, match="5 positive phase fractions"):
        swing_lock_problem(REQUEST, 30, "swing-lock", fractions=(0.5, 0.5))


def _source():
    """The walker's own strike-release guess as a source solution (no NLP solved)."""
    from problems.gaits.step import initial_guess, step_problem

    request = dataclasses.replace(REQUEST, knee_sequence="strike-release")
    model = request.build_model()
    problem = step_problem(request, model, 30)
    return problem, initial_guess(request, model, problem)


@pytest.mark.parametrize("name", sorted(SWING_LOCK_SEQUENCES))
def test_resequenced_guess_holds_the_locked_knees_and_keeps_the_step(problems, name):
    source, values = _source()
    target = problems[name]
    fractions = lock_fractions(source, values, name)
    assert len(fractions) == 5 and abs(sum(fractions) - 1) < 1e-12 and min(fractions) > 0
    guess = resequenced(source, values, target, fractions)
    t_src, X_src, _ = stacked(source, values)
    t, X, _ = stacked(target, guess)
    assert t[-1] == pytest.approx(t_src[-1], rel=1e-12)
    for i, phase in enumerate(target.phases):
        Xi, Wi = guess[f"X{i}"], guess[f"W{i}"]
        for j, (thigh, shank) in enumerate(((1, 2), (3, 4))):
            if phase.locked[j]:
                np.testing.assert_array_equal(Xi[:, shank], Xi[:, thigh])
                np.testing.assert_array_equal(Xi[:, 5 + shank], Xi[:, 5 + thigh])
                assert (Wi[:, j] > 0).all()
            else:
                assert (Wi[:, j] == 0).all()
    # unlocked coordinates are the source's, interpolated in time
    np.testing.assert_allclose(X[:, 1], np.interp(t, t_src, X_src[:, 1]), atol=1e-12)


def test_knee_strike_is_the_impulse_momentum_law():
    """(4.6) at the swing knee's strike with the stance knee held: the model's limit stop
    (used by the transcription's phase transition and by the simulator) equals the
    M-orthogonal projection of the velocity onto {A udot = 0}, the momentum changes only
    along the limit normals with a push out of the limit (lambda > 0), and kinetic energy
    is lost."""
    model = REQUEST.build_model()
    rng = np.random.default_rng(3)
    u = np.array([-0.02, -0.15, -0.15, 0.2, 0.2])            # both knees on their limits
    udot = np.array([0.3, -1.5, -1.5, 2.0, 0.0]) + 0.1 * rng.standard_normal(5)
    udot[2] = udot[1]                                          # stance knee held: no velocity into it
    udot[4] = udot[3] + 1.2                                    # swing shank outruns its thigh: into the limit
    A = model.limit_rows
    assert A[1] @ udot < 0
    x = np.concatenate([u, udot])
    after = np.asarray(model.limit_stop(x, [1.0, 1.0])).ravel()
    udot_plus = after[5:]
    M = np.asarray(model.dynamics(x, np.zeros(len(model.control_names)))[0])
    Minv_At = np.linalg.solve(M, A.T)
    expected = udot - Minv_At @ np.linalg.solve(A @ Minv_At, A @ udot)
    np.testing.assert_allclose(after[:5], u, atol=0)
    np.testing.assert_allclose(udot_plus, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(A @ udot_plus, 0.0, atol=1e-12)
    impulse, *_ = np.linalg.lstsq(A.T, M @ (udot_plus - udot), rcond=None)
    np.testing.assert_allclose(A.T @ impulse, M @ (udot_plus - udot), atol=1e-12)
    assert impulse[1] > 0
    assert 0.5 * udot_plus @ M @ udot_plus < 0.5 * udot @ M @ udot


STORED = Path(__file__).resolve().parents[2] / "results" / "bench" / "gaits_swing_lock.npz"
FOUND = "swing-lock-push/committed/4_0.8_-4.3"
"""A gait of the sequence under the walker's bounds (``python -m bench.gaits_swing_lock
--bounds committed --sequence swing-lock-push --point 4,0.8,-4.3``, from the committed
table's bent-contact optimum there), judged solved."""


def _projection(model, x: np.ndarray, active) -> np.ndarray:
    """(4.6) independently: the M-orthogonal projection of the velocity onto A_active udot = 0."""
    M = np.asarray(model.dynamics(x, np.zeros(len(model.control_names)))[0])
    A = model.limit_rows[np.asarray(active, bool)]
    udot = x[5:]
    Minv_At = np.linalg.solve(M, A.T)
    return udot - Minv_At @ np.linalg.solve(A @ Minv_At, A @ udot)


def test_found_swing_lock_gait_resimulates_with_its_lock_and_release():
    """The stored optimum: its transcription's x0 re-simulates within 1e-4 (the judge's
    gate) on the exact hybrid flow, which strikes the swing knee's limit and releases it
    before the heel strike, as the sequence says; at the transcribed lock the velocity
    jump is (4.6)'s."""
    data = np.load(STORED)
    w, p = data[f"{FOUND}/w"], data[f"{FOUND}/p"]
    request = dataclasses.replace(REQUEST, speed_kmh=4.0, step_length=0.8, slope_deg=-4.3, nodes=54)
    problem = swing_lock_problem(request, 54, "swing-lock-push")
    values = step_layout(problem).unpack(w)
    model = request.build_model()
    x0 = np.asarray(values["X0"])[0]
    result = stride(model, x0, p, t_max=3.0)
    assert np.max(np.abs(result.x_plus - x0)) <= 1e-4
    assert result.step_length == pytest.approx(0.8, rel=1e-3)
    assert result.step_length / result.period * 3.6 == pytest.approx(4.0, rel=1e-3)
    # the exact flow's events in the sequence's order (the simulator re-detects the swing
    # knee's limit at the strike itself with no velocity left: a repeated 'limit' of no effect)
    kinds = [e.kind for e in result.trajectory.events]
    distinct = [k for i, k in enumerate(kinds) if i == 0 or k != kinds[i - 1]]
    assert distinct == ["limit:stance_knee", "limit:swing_knee", "release:stance_knee", "release:swing_knee",
                        "heel_strike"]
    lock = [phase.locked[1] for phase in problem.phases].index(True)
    x_end, x_next = np.asarray(values[f"X{lock - 1}"])[-1], np.asarray(values[f"X{lock}"])[0]
    np.testing.assert_allclose(x_next[:5], x_end[:5], atol=1e-12)
    assert abs(model.limit_rows[1] @ x_end[:5]) <= 1e-8 and model.limit_rows[1] @ x_end[5:] < 0
    np.testing.assert_allclose(x_next[5:], _projection(model, x_end, problem.phases[lock].locked), atol=1e-8)


@pytest.mark.xfail(strict=True, reason=(
    "issue 16 items 2/5: no swing-lock gait at +4.3 deg (results/bench/gaits_swing_lock.md). Committed bounds: 0 of 8 "
    "tries converge (both sequences at 5 km/h 0.6/0.7/0.8 m and 4.5/0.7 from the table's +2.15 optimum: IPOPT at its "
    "30-50 s caps); the family's one gait (4/0.8/-4.3) has dK1, kH, dTo on their bounds 0 (multipliers 1.26, "
    "2.88, 0.67) and dies at -3.2 deg. Relaxed bounds: 0 of 4 converge; the relaxed bent-contact optima at +4.3 need "
    "kK1 -9.3/-4.1, dK1 -0.10/-0.09 and press the swing foot onto the ground (clearance multiplier 216/1061) with the "
    "swing knee on its limit (8.5/29) at the legs' passing (bench.gaits_swing_lock --kkt)"))
def test_a_swing_lock_gait_walks_at_plus_4_3():
    rows = json.loads(STORED.with_suffix(".json").read_text())["rows"]
    solved = [r for r in rows if r["point"][2] == 4.3 and r.get("judge", {}).get("status") == "solved"]
    assert solved


@pytest.mark.parametrize("argv", [["--point", "5,0.7"], ["--ladder", "5,0.7,2,1,0.5"], ["--bounds", "loose"]])
def test_bench_cli_malformed_options_exit_2_with_nothing_written(argv, tmp_path):
    from bench.gaits_swing_lock import main
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--out", str(tmp_path)])
    assert exc.value.code == 2 and not list(tmp_path.iterdir())


@pytest.mark.parametrize("argv", [["--ladder", "5,0.7,0,1,0.5", "--point", "5,0.7,0"], ["--out", "/nonexistent/dir"]])
def test_bench_cli_contradictory_options_are_a_one_line_error(argv, tmp_path, capsys):
    from bench.gaits_swing_lock import main
    assert main(argv + ([] if "--out" in argv else ["--out", str(tmp_path)])) == 2
    assert not list(tmp_path.iterdir())
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
