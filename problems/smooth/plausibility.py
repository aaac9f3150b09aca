"""Checks that a converged smoother result is a motion on its ground, before it is called solved.

IPOPT can converge to a motion that is physically consistent but is not the recording's:
on a pelvis-relative track (no global position) the body may leave its estimated plane and
move through the air, where no contact force is needed and the root force stays small
(corpus ``opensim_gait2354_walk-relative`` at cb73efc: 'solved', lowest foot point 1.19 m
above the plane on the frames where the clean walk is in contact). A human motion on the
ground touches it: a result whose contact points come within :data:`TOUCH_M` of the plane
on fewer than :data:`MIN_TOUCH_FRACTION` of the frames is reported failed, with the numbers.
"""

from __future__ import annotations

import numpy as np

TOUCH_M = 0.05
"""A frame touches the ground when its lowest contact point is at most this high above the
plane (m; 2.5x the metrics' 2 cm contact band, so noise at the contact edge does not count
against it)."""
MIN_TOUCH_FRACTION = 0.10
"""Fewest frames (fraction) that must touch; the corpus's run, the clip with most flight,
touches on about half of its frames."""


def ground_contact_failure(heights_m: np.ndarray) -> str | None:
    """Why the result is not a motion on its ground, or None when it is.

    ``heights_m``: (T, Nc) signed heights of the body's contact points above the estimated
    plane (m, along its normal) at each output frame."""
    h = np.asarray(heights_m, float)
    if h.ndim != 2 or h.shape[0] == 0 or h.shape[1] == 0:
        raise ValueError(f"heights must be (frames, contact points), got shape {h.shape}")
    lowest = np.nanmin(h, axis=1)
    touching = float(np.mean(lowest <= TOUCH_M))
    if touching >= MIN_TOUCH_FRACTION:
        return None
    return (f"the body touches its estimated ground (a contact point within {TOUCH_M * 100:.0f} cm) on "
            f"{touching * 100:.0f} % of the frames (< {MIN_TOUCH_FRACTION * 100:.0f} %): its lowest point is "
            f"{np.nanmedian(lowest):.2f} m above the plane (median), so the motion floats")
