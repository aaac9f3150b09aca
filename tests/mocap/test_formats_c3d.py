"""C3D through ezc3d: walking2's markers, and its joint centres from its markers against the
lab's own LHJC LKJC LAJC RHJC RKJC RAJC."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from problems.mocap.formats.c3d import read_c3d
from problems.mocap.formats.joint_centres import davis_hips, pelvis_frame
from problems.mocap.formats.markersets import joint_centres, load_markerset

F = Path(__file__).parents[1] / "data" / "formats"


@pytest.fixture(scope="module")
def walking2():
    markers, plates = read_c3d(F / "walking2.c3d")
    names, P = joint_centres(markers, load_markerset(str(F / "walking2_markerset.toml")))
    return markers, plates, names, P


def test_reads_the_documented_facts(walking2):
    markers, plates, _, _ = walking2
    assert (markers.rate, markers.n_frames, len(markers.labels), markers.up) == (250.0, 1249, 44, "z")
    assert len(plates) == 2 and plates[0].time[1] == pytest.approx(1 / 2000)
    seen = np.isfinite(markers.positions[:, :, 0])
    assert abs(1 - seen.mean() - 0.5) < 0.02  # 50 % of the point samples are missing
    assert seen[423:837].all() and not seen[:, -14:][np.r_[0:423, 837:1249]].any()
    hip = markers.marker("RHJC")[423:837, 2]
    assert abs(np.median(hip) - 0.918) < 0.02  # hips 918 mm above the floor (median)


# The condyle and malleolus midpoints reproduce the lab's knee and ankle centres to 4e-8 m.
# The hips: no published rule comes within 2 cm of the lab's from these markers
# (test_each_hip_rule_against_the_lab, RMS right / left): Hara et al. 2016 (leg length 0.910
# m, the median ASIS-to-medial-malleolus distance) 3.34 / 3.38 cm, Davis et al. 1991 /
# Plug-in Gait (the set's rule; 14 mm markers) 3.60 / 4.51 (25 mm markers 3.69 / 4.54), Harrington et al. 2007 with the
# leg length 4.03 / 3.81, without 4.75 / 4.98, Bell et al. 1990 5.60 / 5.90; functional
# centres from the pelvis and thigh markers over the 495 frames they are seen: sphere fit
# 5.89 / 5.33, SCoRE 6.78 / 5.97 (thigh clusters against the anatomical pelvis frame; 6.86 /
# 5.87 against the pelvis cluster), bilateral SCoRE 7.06 / 6.20. The lab's asymmetry is not
# the obstacle: the best mirror-symmetric constant offsets (fitted to the lab's answer) are
# 0.67 / 0.70 cm from it (test_lab_hips_are_fixed_asymmetric_offsets). The offsets are:
# 11.3 / 11.1 cm below the ASIS plane, 4.0 / 4.4 cm behind the ASIS midpoint, 8.9 / 9.9 cm
# lateral, which no rule gives with parameters these markers support: Davis would need a leg
# length of 1.055 m (markers 0.910), a negative marker radius (-13 mm) and an inter-ASIS
# distance of 289 mm (markers 198), Harrington a pelvic depth of 133 mm (markers 186) and a
# width of 336 mm by one equation and 263 mm by another, Hara leg lengths of 0.84, 1.32 and
# 1.00 m by its three equations (test_no_rule_parameter_gives_the_lab_offsets). The
# functional centres miss along the hip's flexion axis, the pelvis's lateral axis (4.5-6.3
# cm too lateral), which walking leaves least determined (condition numbers 24-45; on
# walking2's own motion with synthetic thigh markers they are exact and 1 mm noise moves
# them mostly laterally: tests/mocap/test_formats_functional.py). The proof that no rule can
# reach the lab's hips from these markers is tests/mocap/test_formats_walking2_hips.py: the
# lab's hip is a fixed point of the pelvis (1.15 / 1.18 mm RMS about it), but every published
# rule needs a pelvic width of 271-324 mm (the ASIS markers are 198 mm apart) to come within
# 2 cm of it. Strict expected failures at the tolerance.
LAB = [("r_hip", "RHJC", (0.0360, 0.0334)), ("l_hip", "LHJC", (0.0451, 0.0338)), ("r_knee", "RKJC", None), ("l_knee", "LKJC", None),
       ("r_ankle", "RAJC", None), ("l_ankle", "LAJC", None)]


@pytest.mark.parametrize("joint, label, measured", LAB)
def test_joint_centres_within_2_cm_of_the_lab(walking2, joint, label, measured, request):
    markers, _, names, P = walking2
    if measured is not None:
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            f"{joint}: unreachable from these markers without the lab's unrecorded hip calibration: Davis (the set's "
            f"rule) is {measured[0] * 100:.2f} cm RMS from the lab's, the closest rule (Hara) {measured[1] * 100:.2f} cm; "
            "the lab's hip is a fixed pelvis point (RMS about it 1.2 mm, 3.2-3.8 mm in the rules' frame), which the "
            "rules reach within 2 cm only with a pelvic width of 271-324 mm against the ASIS markers' 198 mm "
            "(tests/mocap/test_formats_walking2_hips.py; comment above LAB)")))
    d = np.linalg.norm(P[:, names.index(joint)] - markers.marker(label), axis=1)
    d = d[np.isfinite(d)]
    assert len(d) == 414
    assert np.sqrt(np.mean(d ** 2)) <= 0.02


RULES = {"hara": (0.03342, 0.03380), "davis": (0.03603, 0.04507), "davis_25mm": (0.03690, 0.04536),
         "harrington_ll": (0.04033, 0.03811), "harrington": (0.04748, 0.04979), "bell": (0.05595, 0.05902),
         "sphere": (0.05893, 0.05333), "score": (0.06781, 0.05973), "score_bilateral": (0.07060, 0.06203)}


def _rule_hips(markers, rule):
    """(right, left) hips (T, 3) of one rule from walking2's markers (module comment above LAB)."""
    from problems.mocap.formats import joint_centres as jc
    from problems.mocap.formats.functional import cluster_poses, score, score_bilateral, sphere_centre
    g = markers.marker
    asis = (g("RASI"), g("LASI"), 0.5 * (g("RPSI") + g("LPSI")))
    leg = float(np.mean([np.nanmedian(np.linalg.norm(g(a) - g(m), axis=1)) for a, m in (("RASI", "RMMAL"), ("LASI", "LMMAL"))]))
    assert abs(leg - 0.9105) < 1e-4
    if rule in ("hara", "harrington_ll"):
        return (jc.hara_hips if rule == "hara" else jc.harrington_hips)(*asis, leg)
    if rule.startswith("davis"):
        return jc.davis_hips(*asis, leg, 0.0125 if rule.endswith("mm") else 0.007)  # 25 or 14 mm markers
    if rule in ("harrington", "bell"):
        return (jc.harrington_hips if rule == "harrington" else jc.bell_hips)(*asis)
    o, x, y, z = pelvis_frame(*asis)
    pelvis = (np.stack([x, y, z], axis=2), o)
    thighs = {s: np.stack([g(f"{s}TH{i}") for i in (1, 2, 3)], axis=1) for s in "RL"}
    if rule == "sphere":
        return tuple(sphere_centre(pelvis, thighs[s])[0] for s in "RL")
    poses = {s: cluster_poses(thighs[s])[:2] for s in "RL"}
    if rule == "score":
        return tuple(score(pelvis, poses[s])[0] for s in "RL")
    return score_bilateral(pelvis, poses["R"], poses["L"])[:2]


@pytest.mark.parametrize("rule", RULES)
def test_each_hip_rule_against_the_lab(walking2, rule):
    """The numbers of the comment above LAB: each rule's RMS (m) from the lab's hips over the
    414 frames the lab's are seen, right / left; none within the issue's 2 cm."""
    markers = walking2[0]
    for hip, label, expect in zip(_rule_hips(markers, rule), ("RHJC", "LHJC"), RULES[rule]):
        d = np.linalg.norm(hip - markers.marker(label), axis=1)
        d = d[np.isfinite(markers.marker(label)).all(axis=1)]
        assert len(d) == 414 and np.isfinite(d).all()
        rms = float(np.sqrt(np.mean(d ** 2)))
        assert rms == pytest.approx(expect, abs=5e-5), (rule, label, rms)
        assert rms > 0.02


def test_hip_rules_from_a_toml_set(walking2):
    """The TOML [hips] rules give the same hips as the functions (hara here)."""
    markers = walking2[0]
    base = load_markerset(str(F / "walking2_markerset.toml"))
    names, P = joint_centres(markers, replace(base, hips={**base.hips, "rule": "hara"}))
    for hip, joint in zip(_rule_hips(markers, "hara"), ("r_hip", "l_hip")):
        np.testing.assert_allclose(P[:, names.index(joint)], hip, atol=1e-12)


def test_lab_hips_are_fixed_asymmetric_offsets(walking2):
    """The numbers behind the comment above LAB: in the ASIS/PSIS pelvis frame the lab's hip
    centres have a constant superior component (to 1e-6 m) and a constant distance between
    them, lie 11.3 / 11.1 cm below the ASIS midpoint, 4.0 / 4.4 cm behind it and 8.9 / 9.9 cm
    lateral (right / left; the anterior and lateral parts vary by 2-3 mm std, so the lab's
    pelvis frame is not exactly this one); the best mirror-symmetric constant offsets are 0.67
    / 0.70 cm RMS from them; Davis from these markers (inter-ASIS 19.8 cm, leg length 0.910 m,
    14 mm markers) puts them 5.6 cm lateral."""
    markers = walking2[0]
    seen = slice(423, 837)
    m = {n: markers.marker(n)[seen] for n in ("RASI", "LASI", "RPSI", "LPSI", "RHJC", "LHJC")}
    origin, x, y, z = pelvis_frame(m["RASI"], m["LASI"], 0.5 * (m["RPSI"] + m["LPSI"]))
    for label, below, lateral, sign in (("RHJC", 0.1126, 0.0886, 1), ("LHJC", 0.1108, 0.0995, -1)):
        h = m[label] - origin
        si, lat = np.sum(h * y, axis=1), sign * np.sum(h * z, axis=1)
        assert si.std() < 1e-6 and abs(si.mean() + below) < 5e-4 and abs(lat.mean() - lateral) < 5e-4, (label, si.mean(), lat.mean())
    local = {lab: np.stack([np.sum((m[lab] - origin) * a, axis=1) for a in (x, y, z)], axis=1) for lab in ("RHJC", "LHJC")}
    assert np.allclose(local["RHJC"][:, 0].mean(), -0.0399, atol=5e-4) and np.allclose(local["LHJC"][:, 0].mean(), -0.0440, atol=5e-4)
    assert abs(np.linalg.norm(m["RHJC"] - m["LHJC"], axis=1).std()) < 1e-6  # the two hips are rigid with each other
    # the best mirror-symmetric constant offsets (the mean of the right's and the mirrored left's)
    best = 0.5 * (local["RHJC"].mean(axis=0) + local["LHJC"].mean(axis=0) * [1, 1, -1])
    for lab, sign, expect in (("RHJC", 1, 0.00672), ("LHJC", -1, 0.00702)):
        e = local[lab] - best * [1, 1, sign]
        assert np.sqrt(np.mean(np.sum(e ** 2, axis=1))) == pytest.approx(expect, abs=5e-5)
    width = np.linalg.norm(m["RASI"] - m["LASI"], axis=1)
    assert abs(width.mean() - 0.198) < 0.001
    r_hip, _ = davis_hips(m["RASI"], m["LASI"], 0.5 * (m["RPSI"] + m["LPSI"]), 0.910, 0.007)
    assert abs(np.mean(np.sum((r_hip - origin) * z, axis=1)) - 0.056) < 0.001


def test_score_hips_against_the_lab(walking2):
    """The functional alternative of the comment above LAB: SCoRE from the pelvis and thigh
    clusters, its RMS from the lab's hips and its error along the pelvis's lateral axis."""
    from problems.mocap.formats.functional import cluster_poses, score
    markers = walking2[0]
    cluster = lambda names: np.stack([markers.marker(n) for n in names], axis=1)
    pelvis = cluster_poses(cluster(["RASI", "LASI", "RPSI", "LPSI"]))
    origin, _, _, z = pelvis_frame(markers.marker("RASI"), markers.marker("LASI"),
                                   0.5 * (markers.marker("RPSI") + markers.marker("LPSI")))
    for label, thigh, rms_expect, lateral_expect, sign in (("RHJC", ["RTH1", "RTH2", "RTH3"], 0.0686, 0.0632, 1),
                                                           ("LHJC", ["LTH1", "LTH2", "LTH3"], 0.0587, 0.0540, -1)):
        R, t, ok = cluster_poses(cluster(thigh))
        centre, _, _, condition = score(pelvis[:2], (R, t))
        assert (ok & pelvis[2]).sum() == 495 and 20 < condition < 30
        e = centre - markers.marker(label)
        seen = np.isfinite(e).all(axis=1)
        assert seen.sum() == 414
        rms = float(np.sqrt(np.mean(np.sum(e[seen] ** 2, axis=1))))
        lateral = sign * float(np.mean(np.sum(e[seen] * z[seen], axis=1)))
        assert rms == pytest.approx(rms_expect, abs=5e-4) and lateral == pytest.approx(lateral_expect, abs=5e-4), (rms, lateral)
        assert rms > 0.02


def test_no_rule_parameter_gives_the_lab_offsets(walking2):
    """Inverting each regression for the parameters that would give the lab's mean offsets
    (mean of right and mirrored left): none matches what the markers give (comment above LAB)."""
    markers = walking2[0]
    g = markers.marker
    seen = slice(423, 837)
    ra, la, mp = g("RASI")[seen], g("LASI")[seen], 0.5 * (g("RPSI") + g("LPSI"))[seen]
    origin, x, y, z = pelvis_frame(ra, la, mp)
    a, b, c = 1e3 * 0.5 * np.array([np.mean(np.sum((g("RHJC")[seen] - origin) * e, axis=1))
                                    + s * np.mean(np.sum((g("LHJC")[seen] - origin) * e, axis=1))
                                    for e, s in ((x, 1), (y, 1), (z, -1))])  # mm: anterior, superior, lateral
    assert (a, b, c) == pytest.approx((-41.9, -111.7, 94.0), abs=0.1)
    theta, beta = np.radians(28.4), np.radians(18.0)
    C = (a * np.sin(beta) - b * np.cos(beta)) / np.cos(theta)  # Davis: from the anterior and superior parts
    offset = -a * np.cos(beta) - b * np.sin(beta)  # ASIS-trochanter distance + marker radius
    leg = (C + 15.3) / 0.115
    radius = offset - (0.1288 * leg - 48.56)
    width = 2 * (c + C * np.sin(theta))
    assert (leg, radius, width) == pytest.approx((1055, -13.0, 289), abs=1)
    pw = 1e3 * np.median(np.linalg.norm(ra - la, axis=1))
    pd = 1e3 * np.median(np.abs(np.sum((origin - mp) * x, axis=1)))
    leg_markers = 1e3 * np.mean([np.nanmedian(np.linalg.norm(g(s + "ASI") - g(s + "MMAL"), axis=1)) for s in "RL"])
    assert (pw, pd, leg_markers) == pytest.approx((198.0, 185.7, 910.5), abs=0.5)
    # Harrington (pelvic width and depth): depth from x, width from y and from z
    assert (-(a + 9.9) / 0.24, -(b + 10.9) / 0.30, (c - 7.3) / 0.33) == pytest.approx((133, 336, 263), abs=1)
    # Hara (leg length): one leg length per equation
    assert ((11 - a) / 63, (-9 - b) / 78, (c - 8) / 86) == pytest.approx((0.84, 1.32, 1.00), abs=0.005)
