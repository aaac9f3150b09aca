"""The feet's sole geometry measured against the estimated ground instead of the file's ``up``.

Why. The fitted body's sole depth below the ankle and the heights of the heel, toe and ball
above the sole (``problems.mocap.lengths``) are measured on the frames where a foot rests,
taking a resting foot to be flat with its sole perpendicular to ``up``. On a slope that is
false, and the sole it gives is tilted against the foot's real one: on the -5 deg built
jump with 8 contact frames (``problems.contact.built_clips``) the refitted foot has its heel
19 mm and its toe 0 mm above the sole where the body that made the clip has 0 and 19 mm
(a sole pitched by about 12 deg), the plane of the resting sole points
(``problems.contact.support_plane``) comes out 2.86 deg from ``up`` against the true 5 deg
(2.87 deg off), inside the level floor's systematic error, and the estimate fell back on
``up`` (plane 4.62 deg off). With the clip's own foot geometry that plane is 1.3 deg off.

What. When the law's fit leaves the plane undetermined and the resting support points span
a plane (at least ``support_plane.MIN_FRAMES`` support frames spread wider than
``MIN_SPAN_M``; its tilt std may still be too large to call it determined), the lengths
are estimated again with the feet's rest rule taken against
that plane's normal (``rest_lengths``: ``estimate_lengths`` of the motion with ``up``
replaced by the normal; nothing else in it depends on ``up``, and the dynamics keep the
file's ``up`` for gravity), the body is fitted again from the first fit's poses, and the
plane is estimated again (``problems.contact.estimation.run``). One round: on the -5 deg
jump it recovers the clip's foot (heel 0.6, toe 19.1 mm above the sole; ankle 53.2 mm vs
53.9 mm) and the plane of the resting points comes out 6.05 deg from up (1.32 deg off); a
second round overshoots (6.30 deg, 1.56 deg off). On level clips it changes that plane by
< 0.1 deg (shared jump 2.06 -> 2.10 deg, OpenSim walk 1.32 -> 1.37 deg) and the estimate
not at all.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from problems.contact.support_plane import MIN_FRAMES, MIN_SPAN_M
from problems.contact.uncertainty import Uncertainty
from problems.mocap.lengths import estimate_lengths
from problems.mocap.motion import Motion


def rest_normal(spread: Uncertainty) -> np.ndarray | None:
    """The unit normal the feet's rest geometry is to be measured against (the plane of the
    resting support points), or None when the estimate did not need the prior or that plane
    has too few support frames or too narrow a spread to be fitted at all (then ``up``
    stays). Its tilt std need not be below the threshold of ``support_plane``'s
    ``determined``: the sole tilted by the rest rule against ``up`` is what widens the
    residuals on a slope, and whether the plane is determined is decided after the refit."""
    support = spread.support
    if not (spread.plane_prior and support and support.get("frames", 0) >= MIN_FRAMES
            and support.get("span_m", 0.0) > MIN_SPAN_M):
        return None
    normal = np.asarray(support["normal"], float)
    return normal / np.linalg.norm(normal)


def rest_lengths(motion: Motion, normal: np.ndarray) -> dict[str, float]:
    """``problems.mocap.lengths.estimate_lengths`` with a resting foot's sole perpendicular
    to ``normal`` (unit, world) instead of the file's ``up``."""
    return estimate_lengths(dataclasses.replace(motion, up=np.asarray(normal, float)))


def tilt_from(normal: np.ndarray, up: np.ndarray) -> float:
    """Angle (deg) between ``normal`` and ``up``."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    return math.degrees(math.acos(min(1.0, abs(float(np.asarray(normal, float) @ up)))))
