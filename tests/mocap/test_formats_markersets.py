"""Joint-centre rules with known answers, and marker sets from TOML (built in, extends,
parameters, errors)."""

from dataclasses import replace

import numpy as np
import pytest

from problems.mocap.formats import joint_centres as jc
from problems.mocap.formats.common import Markers
from problems.mocap.formats.markersets import MarkerSetError, joint_centres, load_markerset


def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_harrington_in_its_pelvis_frame():
    rng = np.random.default_rng(1)
    pw, pd = 0.25, 0.16
    local = {"r_asis": [0, 0, pw / 2], "l_asis": [0, 0, -pw / 2], "psis": [-pd, 0.02, 0]}  # x ant, y sup, z right
    R, t = _rotation(rng), rng.normal(size=3)
    world = {k: (R @ np.array(v) + t)[None] for k, v in local.items()}
    # the PSIS midpoint 2 cm up tilts nothing: x is perpendicular to the ASIS line in the ASIS-PSIS plane
    r_hip, l_hip = jc.harrington_hips(world["r_asis"], world["l_asis"], world["psis"])
    x_axis = np.array([-pd, 0.02, 0]) / np.hypot(pd, 0.02) * -1
    y_axis = np.cross([0, 0, 1.0], x_axis)
    pd_along_x = abs(np.dot([-pd, 0.02, 0], x_axis))
    expect = (-0.24 * pd_along_x - 0.0099) * x_axis + (-0.30 * pw - 0.0109) * y_axis
    np.testing.assert_allclose(R.T @ (r_hip[0] - t), expect + [0, 0, 0.33 * pw + 0.0073], atol=1e-12)
    np.testing.assert_allclose(R.T @ (l_hip[0] - t), expect - [0, 0, 0.33 * pw + 0.0073], atol=1e-12)


def test_davis_in_its_pelvis_frame():
    """Davis et al. (1991) with Plug-in Gait's numbers worked by hand: L = 0.9 m, r = 7 mm,
    inter-ASIS 0.25 m: C = 0.0882, d = 0.06736, theta 28.4 deg, beta 18 deg."""
    rng = np.random.default_rng(5)
    R, t = _rotation(rng), rng.normal(size=3)
    pts = [(R @ np.array(v) + t)[None] for v in ([0, 0, 0.125], [0, 0, -0.125], [-0.15, 0, 0])]
    r_hip, l_hip = jc.davis_hips(*pts, leg_length=0.9, marker_radius=0.007)
    c, d, th, be = 0.115 * 0.9 - 0.0153, 0.1288 * 0.9 - 0.04856, np.radians(28.4), np.radians(18)
    x = c * np.cos(th) * np.sin(be) - (d + 0.007) * np.cos(be)
    y = -c * np.cos(th) * np.cos(be) - (d + 0.007) * np.sin(be)
    assert (round(x, 4), round(y, 4)) == (-0.0467, -0.0968)  # 0.02398 - 0.07072, -0.07379 - 0.02298
    np.testing.assert_allclose(R.T @ (r_hip[0] - t), [x, y, 0.125 - c * np.sin(th)], atol=1e-12)
    np.testing.assert_allclose(R.T @ (l_hip[0] - t), [x, y, -(0.125 - c * np.sin(th))], atol=1e-12)


def test_rigid_transfer_follows_a_rigid_cluster_exactly():
    rng = np.random.default_rng(2)
    cluster, landmark = rng.normal(size=(4, 3)) * 0.1, rng.normal(size=3) * 0.1
    moves = [(_rotation(rng), rng.normal(size=3)) for _ in range(5)]
    moving = np.stack([cluster @ R.T + t for R, t in moves])
    moving[2, 1] = np.nan  # a cluster marker missing: that frame is NaN
    got = jc.rigid_transfer(landmark, cluster, moving)
    for k, (R, t) in enumerate(moves):
        if k == 2:
            assert np.isnan(got[k]).all()
        else:
            np.testing.assert_allclose(got[k], R @ landmark + t, atol=1e-12)


def _leg(rng, T=4):
    """A synthetic Plug-in Gait right leg with known knee and ankle centres."""
    hip = rng.normal(size=(T, 3)) * 0.02 + [0, -0.09, 0.9]
    knee = hip + [0.05, 0.0, -0.44]
    ankle = knee + [-0.03, 0.0, -0.40]
    lateral = np.array([0.0, -1.0, 0.0])  # right leg, +y is left
    kw, aw, md = 100.0, 70.0, 14.0
    kne = knee + 0.5e-3 * (kw + md) * lateral  # perpendicular to the thigh (thigh is in the x-z plane)
    ank = ankle + 0.5e-3 * (aw + md) * lateral
    thi = 0.5 * (hip + knee) + 0.06 * lateral  # the wands lie in the plane of the joints and lateral markers
    tib = 0.5 * (knee + ankle) + 0.05 * lateral
    return hip, knee, ankle, {"RKNE": kne, "RANK": ank, "RTHI": thi, "RTIB": tib}, (kw, aw, md)


def test_chord_recovers_a_known_joint_centre():
    hip, knee, _, m, (kw, _, md) = _leg(np.random.default_rng(3))
    got = jc.chord(hip, m["RTHI"], m["RKNE"], 0.5e-3 * (kw + md))
    np.testing.assert_allclose(got, knee, atol=1e-12)


def test_plugin_gait_lower_body_end_to_end():
    rng = np.random.default_rng(4)
    T = 4
    pelvis = {"RASI": [0.05, -0.12, 1.0], "LASI": [0.05, 0.12, 1.0], "RPSI": [-0.11, -0.04, 1.02], "LPSI": [-0.11, 0.04, 1.02]}
    P = {k: np.tile(v, (T, 1)) for k, v in pelvis.items()}
    r_hip, _ = jc.davis_hips(P["RASI"], P["LASI"], 0.5 * (P["RPSI"] + P["LPSI"]), 0.9, 0.007)
    hip, knee, ankle, leg, (kw, aw, md) = _leg(rng, T)
    shift = r_hip - hip  # put the leg under the regression's hip
    leg = {k: v + shift for k, v in leg.items()}
    labels = tuple(P) + tuple(leg) + ("RHEE", "RTOE")
    positions = np.stack([*P.values(), *leg.values(), ankle + shift - [0.05, 0, 0.05], ankle + shift + [0.15, 0, -0.06]], axis=1)
    trial = Markers(labels, positions, 100.0)
    mset = load_markerset("plugin_gait_lower").with_parameters({"knee_width_mm": kw, "ankle_width_mm": aw,
                                                                "leg_length_mm": 900})
    assert mset.parameters["marker_diameter_mm"] == md
    with pytest.raises(MarkerSetError, match="needs marker 'LTHI'"):  # the left leg is not in this trial
        joint_centres(trial, mset)
    right = replace(mset, joints=tuple(r for r in mset.joints if r.joint.startswith("r_")))
    names, got = joint_centres(trial, right)
    np.testing.assert_allclose(got[:, names.index("r_knee")], knee + shift, atol=1e-12)
    np.testing.assert_allclose(got[:, names.index("r_ankle")], ankle + shift, atol=1e-12)
    np.testing.assert_allclose(got[:, names.index("pelvis")], 0.5 * (got[:, names.index("r_hip")] + got[:, names.index("l_hip")]))
    with pytest.raises(MarkerSetError, match="needs parameter knee_width_mm"):
        joint_centres(trial, replace(right, parameters={"marker_diameter_mm": md, "leg_length_mm": 900}))
    with pytest.raises(MarkerSetError, match="needs parameter leg_length_mm"):
        joint_centres(trial, replace(right, parameters={"marker_diameter_mm": md}))


def test_toml_files(tmp_path):
    good = tmp_path / "lab.toml"
    good.write_text('extends = "plugin_gait_lower"\nname = "lab"\n[parameters]\nknee_width_mm = 101\n'
                    '[joints]\nhead = { rule = "midpoint", markers = ["LFHD", "RFHD"] }\n')
    m = load_markerset(str(good))
    assert m.name == "lab" and m.parameters == {"marker_diameter_mm": 14.0, "knee_width_mm": 101.0}
    assert [r.joint for r in m.joints][-1] == "head" and m.hips["r_asis"] == "RASI"
    for text, word in (('name = "x"\n[joints]\ntail = { rule = "marker", markers = ["T"] }\n', "not a FORMATS.md joint"),
                       ('[joints]\nr_knee = { rule = "spline", markers = ["A"] }\n', "rule must be one of"),
                       ('[hips]\nr_asis = "A"\n', "[hips] needs"),
                       ('extends = "nope"\n', "extends unknown"),
                       ('[joints\n', "not valid TOML")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(MarkerSetError, match=word.replace("[", r"\[")) as exc:
            load_markerset(str(bad))
        assert "\n" not in str(exc.value)
    with pytest.raises(MarkerSetError, match="unknown marker set"):
        load_markerset("vicon_full_body")


def test_segment_rule_moves_its_points_with_the_segment(tmp_path):
    """[segments]: markers and points given in a segment frame; a trial that moves the
    segment rigidly gets the points exactly, and a joint a segment places overrides [hips]."""
    rng = np.random.default_rng(7)
    local = {"A": [0.1, 0.0, 0.02], "B": [0.0, 0.12, -0.03], "C": [-0.05, -0.02, 0.1], "D": [0.04, 0.05, 0.06]}
    hip = np.array([-0.07, -0.07, 0.085])
    moves = [(_rotation(rng), rng.normal(size=3)) for _ in range(4)]
    P = np.stack([np.stack([R @ np.array(v) + t for v in local.values()]) for R, t in moves])
    path = tmp_path / "seg.toml"
    marks = ", ".join(f'{k} = {v}' for k, v in local.items())
    path.write_text(f'name = "seg"\n[hips]\nr_asis = "A"\nl_asis = "B"\nsacrum = "C"\n'
                    f'[segments.pelvis]\nmarkers = {{ {marks} }}\n'
                    f'points = {{ r_hip = {hip.tolist()}, l_hip = {(hip * [1, 1, -1]).tolist()} }}\n')
    names, got = joint_centres(Markers(tuple(local), P, 100.0, 0.0, "z"), load_markerset(str(path)))
    assert names == ("pelvis", "l_hip", "r_hip")
    for k, (R, t) in enumerate(moves):
        np.testing.assert_allclose(got[k, 2], R @ hip + t, atol=1e-12)
        np.testing.assert_allclose(got[k, 1], R @ (hip * [1, 1, -1]) + t, atol=1e-12)
        np.testing.assert_allclose(got[k, 0], R @ (hip * [1, 1, 0]) + t, atol=1e-12)


@pytest.mark.parametrize("body, message", [
    ('[segments.s]\nmarkers = { A = [0, 0, 0], B = [1, 0, 0] }\npoints = { r_hip = [0, 0, 0] }', "at least 3 markers"),
    ('[segments.s]\nmarkers = { A = [0, 0, 0], B = [1, 0, 0], C = [0, 1] }\npoints = { r_hip = [0, 0, 0] }', "'C' must be [x, y, z]"),
    ('[segments.s]\nmarkers = { A = [0, 0, 0], B = [1, 0, 0], C = [0, 1, 0] }\npoints = { hipp = [0, 0, 0] }', "not a FORMATS.md"),
    ('[segments.s]\nmarkers = { A = [0, 0, 0], B = [1, 0, 0], C = [0, 1, 0] }', "exactly 'markers' and 'points'"),
    ('[segments.s]\nmarkers = { A = [0, 0, 0], B = [1, 0, 0], C = [0, 1, 0] }\npoints = { r_hip = [0, 0, 0] }\n'
     '[segments.t]\nmarkers = { A = [0, 0, 0], B = [1, 0, 0], C = [0, 1, 0] }\npoints = { r_hip = [0, 0, 0] }', "two segments"),
])
def test_bad_segments_are_one_line_errors(tmp_path, body, message):
    path = tmp_path / "bad.toml"
    path.write_text(body + "\n")
    with pytest.raises(MarkerSetError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_markerset(str(path))
