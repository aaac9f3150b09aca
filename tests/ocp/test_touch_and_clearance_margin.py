"""ocp.hybrid's two opt-in structures of session 9: a limit TOUCHED at a phase start
(``Phase.touched``: the knee strike (4.6) of a lock, then free) and the swing-foot
``clearance_margin`` while the swing foot is ahead of the stance foot. Checked on the
NLP itself: the touch adds exactly the strike's rows (on the limit, velocity not away
from it) and stops the velocity into the limit; the margin shifts exactly the clearance
rows where the foot is ahead, ramped over ``ARMED_RAMP``, and not at the heel strike's edge."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dynamics.walkers import KneedWalker
from ocp.hybrid import ARMED_RAMP, LIMIT_MARGIN_EDGE, Phase, StepProblem, build_step_nlp
from ocp.transcription import Radau

FREE, STANCE = (False, False), (True, False)


@pytest.fixture(scope="module")
def kw():
    return KneedWalker()


def _problem(model, phases, **options):
    bounds = {c: (0.0, 1.0) for c in model.control_names}
    return StepProblem(model=model, method=Radau(3), phases=phases, control_bounds=bounds, **options)


def _rows(problem):
    kinds: list[str] = []
    nlp = build_step_nlp(problem, kinds)
    return nlp, np.array(kinds)


def _point(nlp, seed=0):
    rng = np.random.default_rng(seed)
    w = rng.uniform(-0.3, 0.3, nlp.w.shape[0])
    g = ca.Function("g", [nlp.w, nlp.parameters], [nlp.g])
    return np.asarray(g(w, [1.0, 0.7])).ravel(), w


def test_a_touch_adds_the_strike_rows_and_stops_the_velocity_into_the_limit(kw):
    plain = _problem(kw, (Phase(FREE, 4), Phase(STANCE, 4), Phase(STANCE, 4), Phase(FREE, 4)))
    touched = _problem(kw, (Phase(FREE, 4), Phase(STANCE, 4), Phase(STANCE, 4, touched=(False, True)),
                            Phase(FREE, 4)))
    (_, kinds0), (nlp1, kinds1) = _rows(plain), _rows(touched)
    strikes0 = np.flatnonzero(kinds0 == "knee strikes and releases")
    strikes1 = np.flatnonzero(kinds1 == "knee strikes and releases")
    assert len(strikes1) == len(strikes0) + 2          # a_j^T u = 0 and a_j^T du <= 0 at the touch
    g1, w = _point(nlp1)
    values = nlp1.layout.unpack(w)
    x_end, x_next = np.asarray(values["X1"])[-1], np.asarray(values["X2"])[0]
    stopped = np.asarray(kw.limit_stop(x_end, [1.0, 1.0])).ravel()
    n = x_end.size
    # the 1 -> 2 transition: the state after the strike of both knees (stance held, swing touched),
    # not the stance knee's alone (which the plain sequence applies there)
    assert not np.allclose(stopped, np.asarray(kw.limit_stop(x_end, [1.0, 0.0])).ravel(), atol=1e-9)
    assert any(np.allclose(g1[strikes1][k:k + n], stopped - x_next, atol=1e-12) for k in range(len(strikes1) - n + 1))
    rows = np.asarray(kw.limit_rows)
    q = rows.shape[1]
    assert any(np.isclose(g1[r], rows[1] @ x_end[:q], atol=1e-12) for r in strikes1)
    assert any(np.isclose(g1[r], rows[1] @ x_end[q:], atol=1e-12) for r in strikes1)


def test_the_clearance_margin_shifts_the_rows_ahead_of_the_stance_foot_only(kw):
    phases = (Phase(FREE, 6), Phase(STANCE, 6), Phase(FREE, 6))
    margin = 2e-3
    (nlp0, kinds0), (nlp1, kinds1) = _rows(_problem(kw, phases)), _rows(_problem(kw, phases, clearance_margin=margin))
    assert np.array_equal(kinds0, kinds1)
    g0, w = _point(nlp0, seed=1)
    g1, _ = _point(nlp1, seed=1)
    rows = kinds0 == "swing-foot clearance"
    values = nlp0.layout.unpack(w)
    states = np.vstack([np.asarray(values[f"X{i}"]) for i in range(3)])[1:-1]
    armed = np.array([float(np.asarray(kw.heel_strike(x)[1]).squeeze()) for x in states])
    ramp = np.clip(armed / ARMED_RAMP, 0.0, 1.0)
    ramp[len(ramp) - LIMIT_MARGIN_EDGE * 3:] = 0.0     # Radau-3: 3 points per interval
    assert np.allclose(g0[rows] - g1[rows], margin * ramp, atol=1e-14)
    assert np.allclose(g0[~rows], g1[~rows], atol=1e-14)
    assert (ramp > 0).any() and (ramp == 0).any()
