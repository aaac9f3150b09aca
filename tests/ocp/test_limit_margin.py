"""ocp.hybrid's limit margin: a knee limit that is free in a phase keeps ``limit_margin``
from its boundary at the phase's points, except within ``LIMIT_MARGIN_EDGE`` intervals of
an end where the knee sequence reaches (knee strike) or leaves (release) that limit by
design, and of the heel strike (a knee may be straight at contact); and the NLP carries exactly these bounds on its free-limit rows."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.walkers import KneedWalker
from ocp.hybrid import LIMIT_MARGIN_EDGE, Phase, StepProblem, build_step_nlp, limit_lower_bounds
from ocp.transcription import Radau

MARGIN = 1e-3
STANCE, SWING = 0, 1


@pytest.fixture(scope="module")
def kw():
    return KneedWalker()


def _problem(model, phases, margin=MARGIN):
    bounds = {c: (0.0, 1.0) for c in model.control_names}
    return StepProblem(model=model, method=Radau(3), phases=phases, control_bounds=bounds, limit_margin=margin)


STRIKE_RELEASE = (Phase((True, False), 8), Phase((True, True), 3), Phase((False, True), 4))


def test_margin_off_the_designed_touches_of_strike_release(kw):
    problem = _problem(kw, STRIKE_RELEASE)
    edge = LIMIT_MARGIN_EDGE * 3  # points of the edge intervals (Radau-3: 3 per interval)
    swing = limit_lower_bounds(problem, 0, problem.method.n_points(8))[:, SWING]
    # phase 0: free swing knee; at the heel strike (start) and at its knee strike (end) 0
    assert np.all(swing[:edge + 1] == 0.0) and np.all(swing[-(edge + 1):] == 0.0)
    assert np.all(swing[edge + 1:-(edge + 1)] == MARGIN)
    stance = limit_lower_bounds(problem, 2, problem.method.n_points(4))[:, STANCE]
    # phase 2 (4 intervals): released at the start, heel strike at the end: no margin left
    assert np.all(stance == 0.0)
    longer = _problem(kw, STRIKE_RELEASE[:2] + (Phase((False, True), 6),))
    stance = limit_lower_bounds(longer, 2, longer.method.n_points(6))[:, STANCE]
    assert np.all(stance[:edge + 1] == 0.0) and np.all(stance[edge + 1:-(edge + 1)] == MARGIN)
    assert np.all(stance[-(edge + 1):] == 0.0)


def test_limits_the_sequence_never_locks_get_no_margin(kw):
    """``free`` never locks a knee (its stance knee may rest on the limit); bent-contact
    never locks the swing knee but locks the stance knee in mid-stance."""
    free = _problem(kw, (Phase((False, False), 6),))
    assert np.all(limit_lower_bounds(free, 0, free.method.n_points(6)) == 0.0)
    bent = _problem(kw, (Phase((False, False), 4), Phase((True, False), 12), Phase((False, False), 4)))
    lower = limit_lower_bounds(bent, 1, bent.method.n_points(12))
    assert np.all(lower[:, SWING] == 0.0)
    first = limit_lower_bounds(bent, 0, bent.method.n_points(4))
    assert np.all(first[:, SWING] == 0.0) and np.all(first[:, STANCE] == 0.0)  # heel strike and knee strike edges
    plain = _problem(kw, STRIKE_RELEASE, margin=0.0)
    assert np.all(limit_lower_bounds(plain, 0, plain.method.n_points(8)) == 0.0)


def test_nlp_bounds_carry_the_margin(kw):
    """The margin adds exactly the expected number of nonzero lower bounds to the NLP (same
    constraint count as without it)."""
    with_margin = build_step_nlp(_problem(kw, STRIKE_RELEASE))
    without = build_step_nlp(_problem(kw, STRIKE_RELEASE, margin=0.0))
    assert with_margin.g.shape == without.g.shape
    changed = np.nonzero(with_margin.lbg != without.lbg)[0]
    problem = _problem(kw, STRIKE_RELEASE)
    expected = sum(int(np.sum(limit_lower_bounds(problem, i, problem.method.n_points(p.intervals))[:, j] > 0))
                   for i, p in enumerate(STRIKE_RELEASE) for j in range(2) if not p.locked[j])
    assert len(changed) == expected > 0
    assert np.all(with_margin.lbg[changed] == MARGIN) and np.all(without.lbg[changed] == 0.0)


def test_negative_margin_is_rejected(kw):
    with pytest.raises(ValueError, match="limit_margin"):
        _problem(kw, STRIKE_RELEASE, margin=-1e-3)


def test_unlocked_margin_reaches_the_limit_bent_contact_never_locks(kw):
    """With ``unlocked_margin`` bent-contact's swing knee keeps the margin inside every phase
    (none of its ends is a designed touch but the heel strike); ``free`` stays without."""
    phases = (Phase((False, False), 4), Phase((True, False), 12), Phase((False, False), 6))
    bounds = {c: (0.0, 1.0) for c in kw.control_names}
    bent = StepProblem(model=kw, method=Radau(3), phases=phases, control_bounds=bounds, limit_margin=MARGIN,
                       unlocked_margin=True)
    edge = LIMIT_MARGIN_EDGE * 3
    middle = limit_lower_bounds(bent, 1, bent.method.n_points(12))
    assert np.all(middle[:, SWING] == MARGIN)
    first = limit_lower_bounds(bent, 0, bent.method.n_points(4))[:, SWING]
    assert np.all(first[:edge + 1] == 0.0) and np.all(first[edge + 1:] == MARGIN)   # heel strike at the start
    last = limit_lower_bounds(bent, 2, bent.method.n_points(6))[:, SWING]
    assert np.all(last[:-(edge + 1)] == MARGIN) and np.all(last[-(edge + 1):] == 0.0)
    free = StepProblem(model=kw, method=Radau(3), phases=(Phase((False, False), 6),), control_bounds=bounds,
                       limit_margin=MARGIN, unlocked_margin=True)
    assert np.all(limit_lower_bounds(free, 0, free.method.n_points(6)) == 0.0)
