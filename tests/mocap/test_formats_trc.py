"""TRC reader/writer and the Gait2354 joint centres against the shared OpenSim IK.

Frame mapping (shared data README): h5 frame k is TRC row 24 + k; the h5 point is
(x/1000 + v k/60, -z/1000, y/1000) of the TRC point, v = belt_speed_mps.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from problems.mocap.formats.common import up_rotation
from problems.mocap.formats.joint_centres import pelvis_frame
from problems.mocap.formats.markersets import joint_centres, load_markerset
from problems.mocap.formats.trc import read_trc, write_trc
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).parents[1] / "data"
WALK, STATIC = DATA / "formats" / "subject01_walk1.trc", DATA / "formats" / "subject01_static.trc"
H5 = DATA / "opensim_gait2354_walk.h5"


def test_reads_the_documented_header_facts():
    walk, static = read_trc(WALK), read_trc(STATIC)
    assert (walk.rate, walk.n_frames, len(walk.labels), walk.t0) == (60.0, 151, 41, 0.0)
    assert (static.rate, static.n_frames, len(static.labels)) == (60.0, 300, 49)
    assert set(walk.labels) < set(static.labels)
    assert {"R.Knee.Lat", "L.Ankle.Med"} <= set(static.labels) - set(walk.labels)
    assert not np.isnan(walk.positions).any()  # "no gaps"
    # first row, first marker R.ASIS: 617.247620 1055.275020 170.781980 mm
    np.testing.assert_allclose(walk.marker("R.ASIS")[0], [0.61724762, 1.05527502, 0.17078198], atol=1e-12)


def test_write_read_round_trip_keeps_positions_to_a_nanometre(tmp_path):
    walk = read_trc(WALK)
    P = walk.positions.copy()
    P[3, 2] = np.nan  # a gap survives as empty cells
    write_trc(tmp_path / "x.trc", walk.labels, P, walk.rate)
    back = read_trc(tmp_path / "x.trc")
    assert back.labels == walk.labels and back.rate == walk.rate
    assert np.isnan(back.positions[3, 2]).all()
    np.testing.assert_allclose(back.positions, P, atol=1e-9, equal_nan=True)


@pytest.fixture(scope="module")
def gait2354():
    R = up_rotation("y")
    walk, static = read_trc(WALK).rotated(R), read_trc(STATIC).rotated(R)
    names, P = joint_centres(walk, load_markerset("gait2354"), static)
    ik = read_motion(H5)
    v = float(ik.reference_attrs["belt_speed_mps"])
    k = np.arange(ik.n_frames)
    P = P[24:24 + ik.n_frames].copy()
    P[:, :, 0] += v * k[:, None] / 60
    rms = {n: float(np.sqrt(np.mean(np.sum((P[:, j] - ik.joint(n)) ** 2, axis=1))))
           for j, n in enumerate(names) if n in ik.names}
    return rms


# Measured with the rules as documented (Harrington hips from R/L.ASIS and V.Sacral,
# epicondyle and malleolus midpoints carried from the static trial by the thigh and shank
# clusters): hips 3.69 / 3.76 cm, knees 2.48 / 2.15 cm, ankles 1.11 / 1.85 cm (right / left);
# the knee landmarks carried by the shank cluster instead give 2.55 / 1.79 cm.
# The errors are biases, not noise (std over frames 2-8 mm): the IK hip is 2.9-3.2 cm more
# posterior and 1.6-2.0 cm lower in the pelvis frame than Harrington. Other hip rules tried:
# Bell et al. 1990 4.95 / 4.96 cm; Davis et al. 1991 (Plug-in Gait; leg length 0.973 m from
# the static trial's ASIS-to-medial-malleolus distance) 3.39 / 3.72 cm with 14 mm markers,
# 2.86 / 3.22 cm with 25 mm; a static trial holds one pose, so it cannot place a hip centre,
# and a functional fit on the walk (SCoRE, Ehrig et al. 2006, pelvis and thigh clusters)
# gives 10.4 / 11.4 cm (6.0 / 7.6 cm with the lateral offset fixed): walking moves the hip
# too little about other axes than flexion. (Bell, SCoRE: one-off computations, not rules of
# the package.) The IK model is scaled symmetrically (shank 0.425 m both sides) while the
# markers give 0.4375 m right and 0.425 m left, and its knee lies 1.7 / 1.2 cm below the
# epicondyle midpoint along the shank (test_ik_differences_are_biases). So these are model-vs-marker
# differences, kept as strict expected failures at the tolerances.
CHECKS = [("r_hip", 0.025, 0.0369), ("l_hip", 0.025, 0.0376), ("r_knee", 0.015, 0.0248), ("l_knee", 0.015, 0.0215),
          ("r_ankle", 0.015, None), ("l_ankle", 0.015, 0.0185)]


@pytest.mark.parametrize("joint, tolerance, measured", CHECKS)
def test_joint_centres_match_the_shared_ik(gait2354, joint, tolerance, measured, request):
    if measured is not None:
        request.applymarker(pytest.mark.xfail(strict=True, reason=f"{joint}: {measured * 100:.2f} cm RMS from the "
                                                                   f"OpenSim IK (see the comment above CHECKS)"))
    assert gait2354[joint] <= tolerance


def test_heel_and_toe_markers_sit_on_the_ik_model_markers(gait2354):
    # the h5 heel/toe are the model's R/L.Heel and Toe.Tip markers after IK: ~4 mm median off
    for joint in ("r_heel", "l_heel", "r_toe", "l_toe"):
        assert gait2354[joint] < 0.01, (joint, gait2354[joint])


@pytest.mark.parametrize("side, measured", [("r", 0.0339), ("l", 0.0372)])
def test_davis_hips_against_the_shared_ik(side, measured):
    """Plug-in Gait's regression (Davis et al. 1991) instead of Harrington: leg length from
    the static trial's ASIS-to-medial-malleolus distance, 14 mm markers."""
    R = up_rotation("y")
    walk, static = read_trc(WALK).rotated(R), read_trc(STATIC).rotated(R)
    base = load_markerset("gait2354")
    davis = replace(base, hips={**base.hips, "rule": "davis", "medial_malleoli": ["R.Ankle.Med", "L.Ankle.Med"]},
                    parameters={"marker_diameter_mm": 14.0})
    names, P = joint_centres(walk, davis, static)
    ik = read_motion(H5)
    P = P[24:24 + ik.n_frames, names.index(f"{side}_hip")].copy()
    P[:, 0] += float(ik.reference_attrs["belt_speed_mps"]) * np.arange(ik.n_frames) / 60
    rms = float(np.sqrt(np.mean(np.sum((P - ik.joint(f"{side}_hip")) ** 2, axis=1))))
    assert rms == pytest.approx(measured, abs=5e-5)  # the value quoted in the README
    assert rms > 0.025  # so the 2.5 cm is missed by this rule too


def test_ik_differences_are_biases():
    """The numbers behind the comment above CHECKS: the IK hips sit 2.9-3.2 cm posterior and
    1.6-2.0 cm below Harrington's in the pelvis frame (frame-to-frame std < 6 mm); the IK
    shank is 0.425 m on both sides, the marker shank 0.4375 / 0.425 m, and the IK knee lies
    1.7 / 1.2 cm below the epicondyle midpoint along the shank."""
    R = up_rotation("y")
    walk, static = read_trc(WALK).rotated(R), read_trc(STATIC).rotated(R)
    names, P = joint_centres(walk, load_markerset("gait2354"), static)
    ik = read_motion(H5)
    v = float(ik.reference_attrs["belt_speed_mps"])
    P = P[24:24 + ik.n_frames].copy()
    P[:, :, 0] += v * np.arange(ik.n_frames)[:, None] / 60
    origin, x, y, _ = pelvis_frame(*(walk.marker(n)[24:24 + ik.n_frames] for n in ("R.ASIS", "L.ASIS", "V.Sacral")))
    for side in ("r", "l"):
        e = ik.joint(f"{side}_hip") - P[:, names.index(f"{side}_hip")]
        ap, si = np.sum(e * x, axis=1), np.sum(e * y, axis=1)
        assert -0.033 < ap.mean() < -0.028 and -0.021 < si.mean() < -0.015, (side, ap.mean(), si.mean())
        assert ap.std() < 0.006 and si.std() < 0.006
        shank = np.linalg.norm(ik.joint(f"{side}_knee") - ik.joint(f"{side}_ankle"), axis=1)
        ours = np.linalg.norm(P[:, names.index(f"{side}_knee")] - P[:, names.index(f"{side}_ankle")], axis=1)
        assert abs(shank.mean() - 0.425) < 0.001
        assert abs(ours.mean() - {"r": 0.4375, "l": 0.425}[side]) < 0.0005, (side, ours.mean())
        knee, ankle = P[:, names.index(f"{side}_knee")], P[:, names.index(f"{side}_ankle")]
        along = np.sum((ik.joint(f"{side}_knee") - knee) * (knee - ankle), axis=1) / ours
        assert abs(along.mean() - {"r": -0.0169, "l": -0.0119}[side]) < 0.0005, (side, along.mean())
