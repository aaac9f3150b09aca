"""problems.smooth.root.planted_root: where a pelvis-relative track's root starts."""

from __future__ import annotations

import numpy as np
import pytest

from problems.smooth.root import FEET, LEVELS, planted_root

UP = np.array([0.0, 0.0, 1.0])


def _points(f, q: np.ndarray) -> np.ndarray:
    return np.asarray(f.map(len(q))(q.T)).reshape(3, -1, len(q), order="F").transpose(2, 1, 0)


def _rot_y(angle: float) -> np.ndarray:
    return np.array([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0])


@pytest.mark.parametrize("level", LEVELS)
def test_a_flat_standing_body_is_put_back_on_the_ground(body, level):
    """The reference pose with its root removed gets the reference root height (body.reference_q
    puts the soles on z = 0 from the segment anchors, an independent computation)."""
    q = np.tile(body.reference_q(), (4, 1))
    root = planted_root(body, q, UP, 30.0, level=level)
    np.testing.assert_allclose(root, np.tile([0.0, 0.0, body.reference_q()[2]], (4, 1)), atol=1e-12)
    q[:, 0:3] = root
    soles = _points(body.contact_points, q)[:, [k for k, s in enumerate(body.contact_point_segments) if s in FEET]]
    assert np.abs(soles[..., 2]).max() < 1e-12


def test_a_pitched_foot_does_not_lift_the_body(body):
    """A stance foot pitched 40 deg toe-down (as a noisy fit leaves it) dips its toe points
    9 cm below the flat sole; by the ankle the root stays where a flat foot puts it."""
    q = np.tile(body.reference_q(), (2, 1))
    for side in ("l", "r"):
        q[1, body.q_names.index(f"{side}_ankle_flex")] = np.radians(-40.0)
    q0 = q.copy()
    q0[:, 0:3] = 0.0
    soles = _points(body.contact_points, q0)
    dip = soles[0, :, 2].min() - soles[1, :, 2].min()
    assert dip > 0.08                                         # the pitched toes reach 9 cm lower
    root = planted_root(body, q, UP, 30.0)                            # the default: by the ankle
    np.testing.assert_allclose(root[:, 2], body.reference_q()[2], atol=1e-12)
    by_sole = planted_root(body, q, UP, 30.0, level="sole")          # the lowest sole point lifts it by the dip
    np.testing.assert_allclose(by_sole[:, 2] - body.reference_q()[2], [0.0, dip], atol=1e-12)
    with pytest.raises(ValueError, match="level"):
        planted_root(body, q, UP, 30.0, level="knee")


@pytest.mark.parametrize("level", LEVELS)
def test_the_lower_foot_does_not_slide(body, level):
    """Frames in which the left hip flexes and the right knee is bent (the right foot up):
    the left foot is the lower one, and the root moves so that its sole centre keeps its
    horizontal place."""
    T = 5
    q = np.tile(body.reference_q(), (T, 1))
    h = body.q_names.index("l_hip_qw")
    for t in range(T):
        q[t, h:h + 4] = _rot_y(np.radians(-5.0 * t))
    q[:, body.q_names.index("r_knee")] = 1.0
    root = planted_root(body, q, UP, 30.0, level=level)
    q[:, 0:3] = root
    segs = np.array(body.contact_point_segments)
    left = _points(body.contact_points, q)[:, segs == "l_foot"].mean(axis=1)
    assert np.ptp(left[:, 0]) < 1e-12 and np.ptp(left[:, 1]) < 1e-12
    assert np.ptp(root[:, 0]) > 0.02                           # the root did move
