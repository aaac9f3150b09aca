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
# The hips by Plug-in Gait's own regression (Davis et al. 1991; leg length 0.910 m, the
# median ASIS-to-medial-malleolus distance, 14 mm markers) are 3.60 cm (right) and 4.51 cm
# (left) RMS from the lab's (Harrington: 4.75 / 4.98 cm; Davis with 25 mm markers 3.69 /
# 4.54 cm, a one-off computation). The lab's centres are fixed offsets in the pelvis frame (their superior
# component in the ASIS/PSIS frame is constant to 2e-8 m), 11.1-11.3 cm below the ASIS
# midpoint and asymmetric (lateral 8.9 vs 9.9 cm), while Davis gives 5.6 cm lateral from
# these markers' 19.8 cm inter-ASIS distance: no symmetric regression of these markers
# meets 2 cm. A functional method can find asymmetric centres, but SCoRE (Ehrig et al. 2006;
# pelvis RASI LASI RPSI LPSI against the thigh clusters RTH1-3 / LTH1-3, 495 frames) is
# 6.86 / 5.87 cm RMS from the lab's: walking turns the hip about its flexion axis (relative
# rotation std 15.5-16.1 deg) and only 2.6-4.6 deg about the others, so the centre's
# position along that near-lateral axis is hardly determined (condition number 25) and
# comes out 6.3 / 5.4 cm too lateral (test_score_hips_against_the_lab). Strict expected
# failures at the tolerance.
LAB = [("r_hip", "RHJC", (0.0360, 0.0686)), ("l_hip", "LHJC", (0.0451, 0.0587)), ("r_knee", "RKJC", None), ("l_knee", "LKJC", None),
       ("r_ankle", "RAJC", None), ("l_ankle", "LAJC", None)]


@pytest.mark.parametrize("joint, label, measured", LAB)
def test_joint_centres_within_2_cm_of_the_lab(walking2, joint, label, measured, request):
    markers, _, names, P = walking2
    if measured is not None:
        request.applymarker(pytest.mark.xfail(strict=True, reason=f"{joint}: Davis is {measured[0] * 100:.2f} cm RMS "
                                                                   f"from the lab's, SCoRE {measured[1] * 100:.2f} cm "
                                                                   "(see the comment above LAB)"))
    d = np.linalg.norm(P[:, names.index(joint)] - markers.marker(label), axis=1)
    d = d[np.isfinite(d)]
    assert len(d) == 414
    assert np.sqrt(np.mean(d ** 2)) <= 0.02


@pytest.mark.parametrize("label, measured", [("RHJC", 0.0475), ("LHJC", 0.0498)])
def test_harrington_hips_against_the_lab(walking2, label, measured):
    """The same trial with Harrington et al. (2007) hips instead of Davis."""
    markers = walking2[0]
    base = load_markerset(str(F / "walking2_markerset.toml"))
    names, P = joint_centres(markers, replace(base, hips={**base.hips, "rule": "harrington"}))
    d = np.linalg.norm(P[:, names.index(label[0].lower() + "_hip")] - markers.marker(label), axis=1)
    rms = float(np.sqrt(np.nanmean(d ** 2)))
    assert rms == pytest.approx(measured, abs=5e-5)  # the value quoted in the README
    assert rms > 0.02


def test_lab_hips_are_fixed_asymmetric_offsets(walking2):
    """The numbers behind the comment above LAB: in the ASIS/PSIS pelvis frame the lab's hip
    centres have a constant superior component (to 1e-6 m), lie 11.3 / 11.1 cm below the ASIS
    midpoint and 8.9 / 9.9 cm lateral (right / left); Davis from these markers (inter-ASIS
    19.8 cm, leg length 0.910 m, 14 mm markers) puts them 5.6 cm lateral."""
    markers = walking2[0]
    seen = slice(423, 837)
    m = {n: markers.marker(n)[seen] for n in ("RASI", "LASI", "RPSI", "LPSI", "RHJC", "LHJC")}
    origin, x, y, z = pelvis_frame(m["RASI"], m["LASI"], 0.5 * (m["RPSI"] + m["LPSI"]))
    for label, below, lateral, sign in (("RHJC", 0.1126, 0.0886, 1), ("LHJC", 0.1108, 0.0995, -1)):
        h = m[label] - origin
        si, lat = np.sum(h * y, axis=1), sign * np.sum(h * z, axis=1)
        assert si.std() < 1e-6 and abs(si.mean() + below) < 5e-4 and abs(lat.mean() - lateral) < 5e-4, (label, si.mean(), lat.mean())
    width = np.linalg.norm(m["RASI"] - m["LASI"], axis=1)
    assert abs(width.mean() - 0.198) < 0.001
    r_hip, _ = davis_hips(m["RASI"], m["LASI"], 0.5 * (m["RPSI"] + m["LPSI"]), 0.910, 0.007)
    assert abs(np.mean(np.sum((r_hip - origin) * z, axis=1)) - 0.056) < 0.001


def test_score_hips_against_the_lab(walking2):
    """The functional alternative of the comment above LAB: SCoRE from the pelvis and thigh
    clusters, its RMS from the lab's hips and its error along the pelvis's lateral axis."""
    from problems.mocap.formats.joint_centres import cluster_poses, score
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
