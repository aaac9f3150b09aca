"""Issue 12 item 2 (any track a user has), judged by its outcome: the smoothed feet stand on
the estimated ground. Small cases: the first 24 frames (0.4 s, 60 Hz) of the OpenSim walk,
whose force plates say when each foot is in stance (left: all 24 frames, right: 14-23),
smoothed at 60 Hz in one stage of 30 IPOPT iterations without the polish:

* ``no_feet``: ankle, heel, toe and mtp of both feet missing in every frame ("an input with
  no feet still gets feet on the ground"; a whole foot missing), and frames 5 and 11 missing
  entirely (gaps); until session 10 a separate case had the left foot missing with the gaps
  (one solve more, 70 s under load, for a subset of this case's gaps);
* ``pelvis_relative``: every joint minus the pelvis (root attribute ``root_relative``).

Outcome per foot, on the body's sole points (:func:`problems.smooth.metrics.result_soles`)
against the smoother's own plane: over the foot's plate-stance frames, the float (mean of
max(0, height of its lowest sole point), item 5's float <= 3 mm) and, over all frames, the
penetration (mean depth below the plane, item 5's <= 2 mm). Floats measured at 5fd840b
(``--runxfail``, session 10): below; the penetration test passes there. At 8f90df8 (the
corpus run of results/smooth/8f90df8-60hz, in git history since b19ea39; one thread): left foot
missing 13.9 / 78.6 mm, no feet (without the gaps) 8.1 / 89.3, pelvis-relative 0.7 / 30.8. At
3263d3e (30 iterations): penetration 0.0-0.32 mm (met); floats (the right foot strikes at frame
14 and is still 3-9 cm over the plane after it; e0088fe+475e89c: 0.0-0.19 mm, floats
2.5-127.7 mm).
Small and unconverged by design (test time): the corpus evaluation is the full-size check."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from problems.mocap.motion import JOINT_NAMES, Motion
from problems.mocap.motion_file import read_motion
from problems.smooth.metrics import PLATE_THRESHOLD_N, heights, result_soles

DATA = Path(__file__).resolve().parents[1] / "data"
FRAMES = 24
ITERATIONS = 30
CASES = ("no_feet", "pelvis_relative")
FOOT = ("ankle", "heel", "toe", "mtp")
SOLES = {"left": slice(0, 4), "right": slice(4, 8)}      # body.contact_points order: l_foot then r_foot
FLOAT_MM = 3.0
PENETRATION_MM = 2.0


def track(case: str) -> tuple[Motion, Motion]:
    """(the corrupted track of ``case``, the clean clip with its plates)."""
    m = read_motion(DATA / "opensim_gait2354_walk.h5")
    grf = {s: {k: np.asarray(v)[:FRAMES] for k, v in g.items()} for s, g in m.reference_grf.items()}
    clean = replace(m, positions=np.array(m.positions[:FRAMES]), confidence=None,
                    reference_positions=np.array(m.positions[:FRAMES]), reference_grf=grf)
    p = np.array(clean.positions)
    feet = {s: [m.names.index(f"{s[0]}_{n}") for n in FOOT if f"{s[0]}_{n}" in m.names] for s in SOLES}
    if case == "no_feet":
        p[:, feet["left"] + feet["right"]] = np.nan
        p[[5, 11]] = np.nan
    relative = case == "pelvis_relative"
    if relative:
        p = p - p[:, m.names.index("pelvis")][:, None]
    return replace(clean, positions=p, confidence=None, root_relative=relative), clean


_CACHE: dict[str, dict] = {}


def outcome(case: str) -> dict:
    """Per foot: float over its stance frames and penetration (mm), and the result itself."""
    if case not in _CACHE:
        from problems.smooth.smoother import SmoothOptions, smooth_motion
        motion, clean = track(case)
        # no polish (SmoothOptions' default, given: the command's is exact): unconverged by design
        result = smooth_motion(motion, SmoothOptions(rate_hz=motion.fps, max_iterations=ITERATIONS, polish=None))
        h = heights(result_soles(result, motion), (np.asarray(result.ground_normal), float(result.ground_offset)))
        up = np.asarray(clean.reference_ground[0])
        out = {"result": result}
        for side, cols in SOLES.items():
            stance = np.nan_to_num(clean.reference_grf[side]["force"]) @ up > PLATE_THRESHOLD_N
            lowest = h[:, cols].min(axis=1)
            out[side] = {"float_mm": 1000 * float(np.maximum(0.0, lowest[stance]).mean()),
                         "penetration_mm": 1000 * float(np.maximum(0.0, -h[:, cols]).mean())}
        _CACHE[case] = out
    return _CACHE[case]


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_every_joint_and_both_feet_come_out_and_stay_out_of_the_ground(case):
    o = outcome(case)
    r = o["result"]
    assert tuple(r.joint_names) == JOINT_NAMES and np.all(np.isfinite(r.joints))
    assert len(r.t) == FRAMES
    for side in SOLES:
        assert o[side]["penetration_mm"] <= PENETRATION_MM, (side, o[side])


MEASURED = {
    "no_feet": "left 9.3 / right 90.0 mm",
    "pelvis_relative": "left 0.7 / right 31.7 mm",
}
"""case -> float of the stance feet (target 3 mm) measured at the code named in the xfail reason;
a case that meets the target loses its strict xfail."""
CODE = "5fd840b"


@pytest.mark.slow
@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.xfail(
    strict=True, reason=f"measured at {CODE}: float {MEASURED[c]} > {FLOAT_MM} mm")) if c in MEASURED else c
    for c in CASES])
def test_the_stance_feet_are_on_the_estimated_ground(case):
    o = outcome(case)
    floats = {side: round(o[side]["float_mm"], 1) for side in SOLES}
    assert max(floats.values()) <= FLOAT_MM, floats
