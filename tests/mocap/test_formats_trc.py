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


def _rms_against_ik(setname):
    """RMS distance (m) per joint of the set's joint centres from the shared IK's."""
    R = up_rotation("y")
    walk, static, ik = read_trc(WALK).rotated(R), read_trc(STATIC).rotated(R), read_motion(H5)
    shared = replace(walk, positions=walk.positions[24:24 + ik.n_frames])  # the h5's frames (every rule is per frame)
    names, P = joint_centres(shared, load_markerset(setname), static)
    v = float(ik.reference_attrs["belt_speed_mps"])
    k = np.arange(ik.n_frames)
    P[:, :, 0] += v * k[:, None] / 60
    rms = {n: float(np.sqrt(np.mean(np.sum((P[:, j] - ik.joint(n)) ** 2, axis=1))))
           for j, n in enumerate(names) if n in ik.names}
    return rms


@pytest.fixture(scope="module")
def gait2354():
    return _rms_against_ik("gait2354")


# The built-in set gait2354 places hips, knees, ankles and mtp by inverse kinematics of the
# legs of the scaled OpenSim model the shared IK was solved with (problems.mocap.formats.leg_ik:
# the model's joints and marker coordinates from subject01_simbody.osim, the pelvis, thigh,
# shank and foot markers weighted alike, no trunk): hips 0.58 / 0.61 cm, knees 1.06 / 1.15 cm,
# ankles 0.53 / 0.63 cm, mtp 0.46 / 0.51 cm (right / left), marker RMS 8.8 mm.
# Other rules, for the record (right / left):
# * gait2354_segments, each joint carried by the rigid fit of one segment's model marker
#   coordinates (hips: pelvis; knee, ankle: tibia): hips 0.97 / 1.15 cm, knees 1.51 / 1.35 cm,
#   ankles 1.46 / 1.77 cm. Its rigid fits reproduce the pelvis and shank markers to 1.4 and
#   0.7-0.8 mm RMS, but the IK's own tibia does not: posed through the IK's knee and ankle
#   centres, the shank markers are at best 0.96 / 1.18 cm RMS from the measured ones (pelvis
#   0.80 cm; test_ik_segments_miss_their_own_markers): the IK trades them off against its
#   1-DOF knee and ankle and the foot markers, which the full IK above does too. (One-off: the
#   pelvis-thigh-shank chain alone, without the feet, gives knees 1.32 / 1.42 cm but ankles
#   2.81 / 3.53 cm.)
# * gait2354_landmarks (Harrington hips, epicondyle and malleolus midpoints from the static
#   trial): hips 3.69 / 3.76 cm, knees 2.48 / 2.15 cm, ankles 1.11 / 1.85 cm
#   (test_landmark_rules_against_the_shared_ik); Davis hips 3.39 / 3.72 cm.
# * Functional hips (SCoRE, Ehrig et al. 2006, pelvis against thigh clusters) 10.5 / 11.3 cm:
#   walking hardly moves the hip about other axes than flexion (test_score_hips_against_the_ik).
#   Functional knees (SARA, Ehrig et al. 2007, thigh against shank clusters: the least-squares
#   axis, at its point nearest the epicondyle midpoint; a one-off computation) 2.94 / 2.70 cm.
CHECKS = [("r_hip", 0.025), ("l_hip", 0.025), ("r_knee", 0.015), ("l_knee", 0.015), ("r_ankle", 0.015), ("l_ankle", 0.015)]


@pytest.mark.parametrize("joint, tolerance", CHECKS)
def test_joint_centres_match_the_shared_ik(gait2354, joint, tolerance):
    assert gait2354[joint] <= tolerance


def test_model_rule_numbers_of_the_comment(gait2354):
    expect = {"r_hip": 0.0058, "l_hip": 0.0061, "r_knee": 0.0106, "l_knee": 0.0115, "r_ankle": 0.0053, "l_ankle": 0.0063,
              "r_mtp": 0.0046, "l_mtp": 0.0051}
    for joint, value in expect.items():
        assert gait2354[joint] == pytest.approx(value, abs=1e-4), joint


def test_segment_rule_numbers_of_the_comment():
    rms = _rms_against_ik("gait2354_segments")
    expect = {"r_hip": 0.0097, "l_hip": 0.0115, "r_knee": 0.0151, "l_knee": 0.0135, "r_ankle": 0.0146, "l_ankle": 0.0177}
    for joint, value in expect.items():
        assert rms[joint] == pytest.approx(value, abs=5e-5), joint


def test_landmark_rules_against_the_shared_ik():
    rms = _rms_against_ik("gait2354_landmarks")
    expect = {"r_hip": 0.0369, "l_hip": 0.0376, "r_knee": 0.0248, "l_knee": 0.0215, "r_ankle": 0.0111, "l_ankle": 0.0185}
    for joint, value in expect.items():
        assert rms[joint] == pytest.approx(value, abs=5e-5), joint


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
    base = load_markerset("gait2354_landmarks")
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
    """The landmark rules' misses: the IK hips sit 2.9-3.2 cm posterior and
    1.6-2.0 cm below Harrington's in the pelvis frame (frame-to-frame std < 6 mm); the IK
    shank is 0.425 m on both sides, the marker shank 0.4375 / 0.425 m, and the IK knee lies
    1.7 / 1.2 cm below the epicondyle midpoint along the shank."""
    R = up_rotation("y")
    walk, static = read_trc(WALK).rotated(R), read_trc(STATIC).rotated(R)
    names, P = joint_centres(walk, load_markerset("gait2354_landmarks"), static)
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


def _best_pose_residual(local, a, b, A, B, measured):
    """Smallest RMS (m) over rigid poses of the model points ``local`` (n, 3) that put the
    model points a, b (3,) at A, B (the line through them fixed; roll about it free,
    centred at the midpoint when |A - B| differs from |a - b|), from ``measured`` (n, 3)."""
    u, w = (b - a) / np.linalg.norm(b - a), (B - A) / np.linalg.norm(B - A)
    c, cos = np.cross(u, w), float(u @ w)
    K = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    R0 = np.eye(3) + K + K @ K / (1 + cos)
    Kw = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    centred = (local - 0.5 * (a + b)) @ R0.T
    phi = np.radians(np.arange(-180, 180, 0.25))[:, None, None]  # the roll, on a 0.25 deg grid
    Rw = np.eye(3) + np.sin(phi) * Kw + (1 - np.cos(phi)) * (Kw @ Kw)
    moved = np.einsum("pij,nj->pni", Rw, centred) + 0.5 * (A + B)
    return float(np.sqrt(np.mean(np.sum((moved - measured) ** 2, axis=2), axis=1)).min())


def test_ik_segments_miss_their_own_markers():
    """The bound behind the comment above CHECKS: posed through the IK's own joint centres
    (knee and ankle for the tibia, both hips for the pelvis), the model's shank markers are
    at best 0.96 / 1.18 cm RMS (right / left) and its pelvis markers 0.80 cm RMS from the
    measured markers, while the rigid fits of the rule reproduce them to under 1.5 mm."""
    from problems.mocap.formats.joint_centres import rigid_fit
    R = up_rotation("y")
    walk, ik = read_trc(WALK), read_motion(H5)  # the walk in OpenSim's axes, as the model
    v = float(ik.reference_attrs["belt_speed_mps"])
    mset = load_markerset("gait2354_segments")
    frames = range(24, 24 + ik.n_frames)

    def ik_point(name):  # the IK joint centres back in the TRC's axes, lab frame
        q = ik.joint(name).copy()
        q[:, 0] -= v * np.arange(ik.n_frames) / 60
        return q @ R

    cases = {"tibia_r": ("r_knee", "r_ankle", 0.0096), "tibia_l": ("l_knee", "l_ankle", 0.0118),
             "pelvis": ("r_hip", "l_hip", 0.0080)}
    for seg in mset.segments:
        first, second, expect = cases[seg.name]
        local = np.array(seg.marker_coordinates)
        measured = np.stack([walk.marker(m) for m in seg.markers], axis=1)[list(frames)]
        A, B = ik_point(first), ik_point(second)
        a, b = np.array(seg.points[first]), np.array(seg.points[second])
        best = np.array([_best_pose_residual(local, a, b, A[k], B[k], measured[k]) for k in range(ik.n_frames)])
        assert np.sqrt(np.mean(best ** 2)) == pytest.approx(expect, abs=3e-4), (seg.name, np.sqrt(np.mean(best ** 2)))
        fit = []
        for k in range(ik.n_frames):
            Rk, t = rigid_fit(local, measured[k])
            fit.append(np.sqrt(np.mean(np.sum((local @ Rk.T + t - measured[k]) ** 2, axis=1))))
        assert np.mean(fit) < 0.0015, (seg.name, np.mean(fit))


def test_score_hips_against_the_ik():
    """SCoRE from the walk's pelvis and thigh clusters, vs the IK hips (comment above CHECKS)."""
    from problems.mocap.formats.functional import cluster_poses, score
    walk, ik = read_trc(WALK).rotated(up_rotation("y")), read_motion(H5)
    cluster = lambda names: np.stack([walk.marker(n) for n in names], axis=1)
    pelvis = cluster_poses(cluster(["R.ASIS", "L.ASIS", "V.Sacral"]))
    for side, expect in (("R", 0.1047), ("L", 0.1133)):
        thigh = cluster_poses(cluster([f"{side}.Thigh.Upper", f"{side}.Thigh.Front", f"{side}.Thigh.Rear"]))
        centre = score(pelvis[:2], thigh[:2])[0][24:24 + ik.n_frames].copy()
        centre[:, 0] += float(ik.reference_attrs["belt_speed_mps"]) * np.arange(ik.n_frames) / 60
        rms = float(np.sqrt(np.mean(np.sum((centre - ik.joint(f"{side.lower()}_hip")) ** 2, axis=1))))
        assert rms == pytest.approx(expect, abs=5e-4)
