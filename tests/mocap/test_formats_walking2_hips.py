"""Why walking2's hip centres cannot come within the issue's 2 cm of the lab's from its markers.

The proof, in numbers (frames 423-836, the 414 frames the lab's centres are in the file; mm;
right / left; offsets in the pelvis frame of the hip rules, origin at the ASIS midpoint,
anterior, superior, lateral, the left mirrored):

(a) The lab's hip centre is a fixed point of the pelvis: its pelvis-frame coordinates have an
    RMS about their mean of 3.21 / 3.79 mm in the rules' frame (lateral axis along the ASIS
    markers) and 1.15 / 1.18 mm in the frame whose first axis runs from the PSIS midpoint to
    the ASIS midpoint (the lab's frame is closer to that one); the superior coordinate is
    constant to 1e-6 m in both.
(b) So a pelvis-fixed rule can come within 3.2 / 3.8 mm (the mean point is the least-squares
    point), 1.2 / 1.2 mm in the second frame: the 2 cm target is not beyond a marker rule
    as such.
(c) That point is (-39.9, -112.6, 88.6) / (-44.0, -110.8, 99.5) mm: 11 cm below the ASIS
    plane and only 10 / 0 mm medial of the ASIS markers (hip-to-hip 188 mm = 0.95 of the
    198 mm between the ASIS markers). Each published rule with the subject measurements the
    markers give (inter-ASIS width PW 198.2 mm, pelvic depth PD 185.7 mm, leg length LL
    0.910 m straight ASIS to medial malleolus, 0.960 / 0.931 m via the medial condyle) puts
    its point 3.3-5.9 cm away: Hara 33.3 / 33.6, Davis 35.9 / 44.9, Harrington with LL
    40.2 / 37.9, Harrington 47.4 / 49.6, Bell 55.9 / 58.9 mm (the distance of the mean
    points is a lower bound of the RMS, test_formats_c3d.py has the RMS). With each rule's
    subject measurements free (least squares, marker radius 0-12.5 mm), Hara and Bell still
    miss by 2.2-3.4 cm and Davis with the markers' width by 3.6 / 4.4 cm; only a pelvic width
    of 271-324 mm brings Davis (1.02 / 0.58 cm, PW 271 / 293 mm), Harrington (2.06 / 1.19 cm,
    the left only, PW 288 / 304 mm) or Harrington with LL (exact, PW 285 / 324 mm and LL
    1.49 / 1.30 m) within 2 cm: 37-64 % more than the 198 mm between the ASIS markers, which sit on the very
    landmarks that width is measured between. Bell's three equations ask PW 220 / 372 / 261 mm.
(d) The knees and ankles are the condyle and malleolus midpoints, equal to the lab's to 4e-8
    m (test_formats_c3d.py, plain tests).

Conclusion: the lab's hips are a pelvis-fixed calibration (a functional or static trial, or
measurements) that the file does not hold (no PROCESSING group, no subject measurements;
MARKER_SETS 'FULLBODY_2009'), so the 2 cm target for the hips is unreachable from these
markers; test_formats_c3d.py keeps it as a strict expected failure with this reason.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from problems.mocap.formats.c3d import read_c3d
from problems.mocap.formats.joint_centres import pelvis_frame

F = Path(__file__).parents[1] / "data" / "formats"
SEEN = slice(423, 837)
THETA, BETA = np.radians(28.4), np.radians(18.0)


@pytest.fixture(scope="module")
def pelvis():
    """Marker trajectories (m) over the lab's frames and the rules' pelvis frame."""
    markers, _ = read_c3d(F / "walking2.c3d")
    m = {n: markers.marker(n)[SEEN] for n in markers.labels}
    assert all(np.isfinite(v).all() for v in m.values())
    mid_psis = 0.5 * (m["RPSI"] + m["LPSI"])
    return m, mid_psis, pelvis_frame(m["RASI"], m["LASI"], mid_psis)


def _local(point, origin, axes, sign):
    """Pelvis-frame coordinates (T, 3) of ``point``, the lateral one mirrored by ``sign``."""
    return np.stack([np.sum((point - origin) * a, axis=1) for a in axes], axis=1) * [1, 1, sign]


def _lab_means(pelvis):
    m, _, (origin, x, y, z) = pelvis
    return {s: 1e3 * _local(m[s + "HJC"], origin, (x, y, z), sign).mean(axis=0) for s, sign in (("R", 1), ("L", -1))}


def test_lab_hip_is_a_fixed_point_of_the_pelvis(pelvis):
    """(a) and (b) of the module docstring: RMS of the lab's pelvis-frame hip coordinates
    about their mean, in the rules' frame and in the anterior-first frame."""
    m, mid_psis, (origin, x, y, z) = pelvis
    x2 = (origin - mid_psis) / np.linalg.norm(origin - mid_psis, axis=1, keepdims=True)
    y2 = np.cross(z, x2)
    y2 /= np.linalg.norm(y2, axis=1, keepdims=True)
    z2 = np.cross(x2, y2)
    for axes, expect in (((x, y, z), (3.21, 3.79)), ((x2, y2, z2), (1.15, 1.18))):
        for s, sign, e in (("R", 1, expect[0]), ("L", -1, expect[1])):
            local = _local(m[s + "HJC"], origin, axes, sign)
            rms = 1e3 * np.sqrt(np.mean(np.sum((local - local.mean(axis=0)) ** 2, axis=1)))
            assert rms == pytest.approx(e, abs=0.01) and local[:, 1].std() < 1e-6, (s, rms)
            assert rms < 20 / 5  # the best pelvis-fixed point is far inside the 2 cm target


def test_where_the_lab_hip_sits(pelvis):
    """(c): the lab's point, the markers' own subject measurements, the hips' width."""
    m, mid_psis, (origin, x, _, _) = pelvis
    lab = _lab_means(pelvis)
    np.testing.assert_allclose(lab["R"], [-39.9, -112.6, 88.6], atol=0.05)
    np.testing.assert_allclose(lab["L"], [-44.0, -110.8, 99.5], atol=0.05)
    pw = 1e3 * np.linalg.norm(m["RASI"] - m["LASI"], axis=1).mean()
    pd = 1e3 * np.abs(np.sum((origin - mid_psis) * x, axis=1)).mean()
    assert (pw, pd) == pytest.approx((198.2, 185.7), abs=0.05)
    for s, straight, via_knee in (("R", 0.9195, 0.9600), ("L", 0.9015, 0.9305)):
        assert np.median(np.linalg.norm(m[s + "ASI"] - m[s + "MMAL"], axis=1)) == pytest.approx(straight, abs=5e-4)
        knee = np.linalg.norm(m[s + "ASI"] - m[s + "MFC"], axis=1) + np.linalg.norm(m[s + "MFC"] - m[s + "MMAL"], axis=1)
        assert np.median(knee) == pytest.approx(via_knee, abs=5e-4)
    hips = 1e3 * np.linalg.norm(m["RHJC"] - m["LHJC"], axis=1).mean()
    assert hips == pytest.approx(188.2, abs=0.05) and hips / pw == pytest.approx(0.95, abs=0.005)


def _rules(pw: float, pd: float, ll: float):
    """Each rule's pelvis-frame offset (mm) as A p + b in its subject measurements p (PW, PD
    mm; LL m for Hara, mm for Harrington and Davis; marker radius r mm), with the values the
    markers give and the bounds of the free fit (joint_centres' docstring has the rules)."""
    cx, cy = np.cos(THETA) * np.sin(BETA), np.cos(THETA) * np.cos(BETA)
    davis_a = np.array([[0.115 * cx - 0.1288 * np.cos(BETA), -np.cos(BETA), 0.0],
                        [-0.115 * cy - 0.1288 * np.sin(BETA), -np.sin(BETA), 0.0],
                        [-0.115 * np.sin(THETA), 0.0, 0.5]])
    davis_b = np.array([-15.3 * cx + 48.56 * np.cos(BETA), 15.3 * cy + 48.56 * np.sin(BETA), 15.3 * np.sin(THETA)])
    wide = (50.0, 600.0)
    return {
        "hara": (np.array([[-63.0], [-78.0], [86.0]]), np.array([11.0, -9.0, 8.0]), [ll], [(0.3, 3.0)]),
        "davis": (davis_a, davis_b, [1e3 * ll, 7.0, pw], [(300.0, 3000.0), (0.0, 12.5), wide]),
        "harrington_ll": (np.array([[0, -0.24, 0], [-0.16, 0, -0.04], [0.16, 0.28, 0]]), np.array([-9.9, -7.1, 7.9]),
                          [pw, pd, 1e3 * ll], [wide, wide, (300.0, 3000.0)]),
        "harrington": (np.array([[0, -0.24], [-0.30, 0], [0.33, 0]]), np.array([-9.9, -10.9, 7.3]), [pw, pd], [wide, wide]),
        "bell": (np.array([[-0.19], [-0.30], [0.36]]), np.zeros(3), [pw], [wide]),
    }


# distance (mm) of each rule's point from the lab's mean point, right / left: with the
# markers' measurements, and with the measurements fitted (davis_pw: the width fixed at the
# markers'), with the fitted parameters
WITH_MARKERS = {"hara": (33.3, 33.6), "davis": (35.9, 44.9), "harrington_ll": (40.2, 37.9), "harrington": (47.4, 49.6),
                "bell": (55.9, 58.9)}
FITTED = {"hara": ((28.2, [1.044]), (21.7, [1.105])),
          "bell": ((33.7, [286.4]), (25.9, [302.8])),
          "harrington": ((20.6, [288.2, 124.9]), (11.9, [303.7, 142.0])),
          "davis_pw": ((35.8, [901, 5.2]), (44.1, [854, 12.5])),
          "davis": ((10.2, [990, 0.0, 270.9]), (5.8, [995, 0.0, 293.3])),
          "harrington_ll": ((0.0, None), (0.0, None))}


@pytest.mark.parametrize("rule", WITH_MARKERS)
def test_rule_point_with_the_markers_measurements(pelvis, rule):
    """(c): each rule with the markers' PW, PD and LL (0.9105 m, 7 mm radius for Davis)."""
    A, b, p, _ = _rules(198.2, 185.7, 0.9105)[rule]
    lab = _lab_means(pelvis)
    for s, expect in zip("RL", WITH_MARKERS[rule]):
        d = float(np.linalg.norm(A @ p + b - lab[s]))
        assert d == pytest.approx(expect, abs=0.2) and d > 20, (rule, s, d)


@pytest.mark.parametrize("rule", FITTED)
def test_rule_point_with_its_measurements_fitted(pelvis, rule):
    """(c): each rule's nearest point to the lab's over its subject measurements (bounded
    least squares) and the measurements it takes; within 2 cm only with PW >= 271 mm."""
    rules = _rules(198.2, 185.7, 0.9105)
    A, b, _, bounds = rules["davis" if rule == "davis_pw" else rule]
    if rule == "davis_pw":  # the width fixed at the markers' 198.2 mm
        A, b, bounds = A[:, :2], b + A[:, 2] * 198.2, bounds[:2]
    lab = _lab_means(pelvis)
    for s, (expect, params) in zip("RL", FITTED[rule]):
        fit = lsq_linear(A, lab[s] - b, bounds=tuple(np.array(bounds).T))
        d = float(np.linalg.norm(A @ fit.x + b - lab[s]))
        assert d == pytest.approx(expect, abs=0.2), (rule, s, d, fit.x)
        if params is not None:
            np.testing.assert_allclose(fit.x, params, atol=0.6 if rule != "hara" else 6e-4)
        if d < 20:
            assert fit.x[-1 if rule == "davis" else 0] > 270  # the pelvic width it takes
    if rule == "harrington_ll":  # exact: PW, PD, LL (mm) per side
        for s, expect in zip("RL", ([285.4, 124.9, 1494.9], [323.9, 142.0, 1297.0])):
            np.testing.assert_allclose(np.linalg.solve(A, lab[s] - b), expect, atol=0.5)


def test_bell_inverted_per_equation(pelvis):
    """(c): Bell's three equations ask three different pelvic widths (mm) for the lab's point."""
    mean = 0.5 * (_lab_means(pelvis)["R"] + _lab_means(pelvis)["L"])
    np.testing.assert_allclose(mean / [-0.19, -0.30, 0.36], [220, 372, 261], atol=1)
