"""problems.smooth.plausibility: a converged result whose body does not touch its ground is failed."""

import numpy as np
import pytest

from problems.smooth.plausibility import MIN_TOUCH_FRACTION, TOUCH_M, ground_contact_failure


def _heights(frames: int, lowest: np.ndarray) -> np.ndarray:
    """(frames, 4) contact-point heights whose per-frame minimum is ``lowest`` (m)."""
    return lowest[:, None] + np.array([0.0, 0.03, 0.10, 0.25])[None, :]


def test_walk_on_its_ground_passes():
    lowest = np.where(np.arange(100) % 10 < 6, 0.004, 0.08)     # 60 % stance, swing 8 cm up
    assert ground_contact_failure(_heights(100, lowest)) is None


def test_run_with_half_flight_passes():
    lowest = np.where(np.arange(100) % 2 == 0, 0.01, 0.30)
    assert ground_contact_failure(_heights(100, lowest)) is None


def test_floating_body_fails_with_the_numbers():
    lowest = np.full(100, 1.19)
    lowest[:5] = 0.01                                         # touches on 5 % of the frames
    reason = ground_contact_failure(_heights(100, lowest))
    assert reason is not None and "5 % of the frames" in reason and "1.19 m" in reason


def test_threshold_is_inclusive():
    frames = 100
    touching = int(round(MIN_TOUCH_FRACTION * frames))
    lowest = np.full(frames, 1.0)
    lowest[:touching] = TOUCH_M
    assert ground_contact_failure(_heights(frames, lowest)) is None
    lowest[0] = TOUCH_M + 1e-6
    assert ground_contact_failure(_heights(frames, lowest)) is not None


def test_bad_shape_is_refused():
    with pytest.raises(ValueError, match="frames, contact points"):
        ground_contact_failure(np.zeros(5))
