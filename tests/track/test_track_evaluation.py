"""The evaluation's pieces: the turning walk, HumanEva errors, the occlusion box and summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from problems.mocap.motion_file import read_motion
from problems.track.evaluation import occlusion_summary
from problems.track.evaluation_report import _latex, _rows
from problems.track.synthetic_clips import TURN_RADIUS_M, joint_errors, leg_box, make_clip, turning_walk

WALK = Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5"


@pytest.fixture(scope="module")
def walk():
    return read_motion(WALK)


def test_turning_walk_is_rigid_per_frame_and_follows_the_arc(walk) -> None:
    bent = turning_walk(walk)
    X, Y = np.asarray(walk.positions), np.asarray(bent.positions)
    # every pairwise joint distance of every frame is kept
    dx = np.linalg.norm(X[:, :, None] - X[:, None], axis=-1)
    dy = np.linalg.norm(Y[:, :, None] - Y[:, None], axis=-1)
    np.testing.assert_allclose(dy, dx, atol=1e-12)
    np.testing.assert_allclose(Y[..., 2], X[..., 2], atol=1e-12)  # heights unchanged
    pelvis = Y[:, walk.names.index("pelvis")]
    # the pelvis stays within its lateral sway of the circle of radius R about (0, R)
    sway = np.abs(X[:, walk.names.index("pelvis"), 1] - X[0, walk.names.index("pelvis"), 1]).max()
    r = np.linalg.norm(pelvis[:, :2] - np.array([0.0, TURN_RADIUS_M]), axis=1)
    assert np.abs(r - TURN_RADIUS_M).max() <= sway + 1e-9
    # total heading change = path length / R
    s = X[-1, 0, 0] - X[0, 0, 0]
    angle = np.arctan2(pelvis[-1, 0] - 0.0, TURN_RADIUS_M - pelvis[-1, 1])
    assert angle == pytest.approx(s / TURN_RADIUS_M, abs=0.02)


def test_joint_errors_known_offsets() -> None:
    names = ("pelvis", "l_knee", "r_knee")
    truth = np.zeros((4, 3, 3))
    truth[:, 1] = [0.1, 0.1, 0.5]
    truth[:, 2] = [0.1, -0.1, 0.5]
    est = truth + np.array([0.0, 0.0, 0.03])  # whole body 30 mm up: absolute 30, relative 0
    est[:, 1, 0] += 0.06  # one knee 60 mm forward
    absolute, relative, common = joint_errors(est, names, truth, names + ("head",))
    assert common == names
    np.testing.assert_allclose(relative, 60.0 / 3)
    np.testing.assert_allclose(absolute, (30 + np.hypot(30, 60) + 30) / 3)


def test_leg_box_covers_the_projected_legs() -> None:
    clip = make_clip("walk", occlude=True)
    a, b = clip.occlusion
    assert (b - a) == round(0.5 * clip.motion.fps)
    x0, y0, x1, y1 = leg_box(clip)
    legs = [j for j, n in enumerate(clip.motion.names) if n.endswith(("ankle", "heel", "toe"))]
    uv = clip.camera.project(np.asarray(clip.motion.positions)[a:b, legs])
    assert np.all((uv[..., 0] > x0) & (uv[..., 0] < x1) & (uv[..., 1] > y0) & (uv[..., 1] < y1))
    head = clip.camera.project(np.asarray(clip.motion.positions)[a:b, clip.motion.names.index("head")])
    assert np.all(head[:, 1] < y0)  # the head stays visible


def test_occlusion_summary_and_table() -> None:
    fps, frames = 30.0, 90
    rel_w = np.full(frames, 30.0)
    rel_w[30:45] = 60.0  # occluded 30..45, back under 40 mm at frame 50
    rel_w[45:50] = 50.0
    rel_k = np.full(frames, 30.0)
    rel_k[30:60] = 120.0
    case = lambda rel, prior: {"rel_per_frame": rel.tolist(), "abs_per_frame": (rel + 20).tolist(),  # noqa: E731
                               "frames": frames, "clip": "walk_occluded", "likelihood": "keypoints",
                               "prior": prior, "particles": 10, "rel_mm": rel.mean(), "abs_mm": rel.mean() + 20}
    out = occlusion_summary(case(rel_w, "anthropomorphic"), case(rel_k, "kinematic"), (30, 45), fps)
    assert out["walker"]["rel_mm"] == pytest.approx(rel_w[30:60].mean())
    assert out["kinematic"]["rel_mm"] == pytest.approx(120.0)
    assert out["walker"]["recovery_s"] == pytest.approx(5 / fps)
    assert out["pass_25_percent"] and out["pass_recovery"]
    rows = _rows([case(rel_w, "anthropomorphic")])
    tex = _latex(rows, out)
    assert tex.startswith(r"\begin{tabular}") and tex.rstrip().endswith(r"\end{tabular}")
    assert tex.count("&") >= 6


def test_video_only_report_and_bad_combination(tmp_path, capsys) -> None:
    from problems.track.evaluation import main
    from problems.track.evaluation_report import write_video_report

    frames = 20
    case = {"rel_per_frame": [60.0] * frames, "abs_per_frame": [100.0] * frames, "frames": frames, "fps": 30.0,
            "clip": "walk", "likelihood": "video", "prior": "kinematic", "particles": 10, "rel_mm": 60.0,
            "abs_mm": 100.0}
    write_video_report(tmp_path / "v", [case], "python -m problems.track.evaluation --video-only")
    names = sorted(p.name for p in (tmp_path / "v").iterdir())
    assert names == ["errors_per_frame.pdf", "errors_per_frame.png", "metrics.csv", "metrics.json", "table.tex"]
    tex = (tmp_path / "v" / "table.tex").read_text()
    assert tex.rstrip().endswith(r"\end{tabular}") and "occluded" not in tex
    assert "walk,video,kinematic,10,20,100,60,70,120,True" in (tmp_path / "v" / "metrics.csv").read_text()
    with pytest.raises(SystemExit) as e:
        main(["--out", str(tmp_path / "bad"), "--video-only", "--no-video"])
    assert e.value.code == 2 and not (tmp_path / "bad").exists()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_report_only_runs_nothing_and_lists_the_missing_cases(tmp_path, capsys) -> None:
    import json

    from problems.track.evaluation import main

    frames = 20
    case = {"rel_per_frame": [60.0] * frames, "abs_per_frame": [100.0] * frames, "frames": frames, "fps": 30.0,
            "clip": "walk", "likelihood": "keypoints", "prior": "anthropomorphic", "particles": 10, "rel_mm": 60.0,
            "abs_mm": 100.0, "seconds": 1.0}
    (tmp_path / "r" / "cases").mkdir(parents=True)
    (tmp_path / "r" / "cases" / "walk_keypoints_anthropomorphic.json").write_text(json.dumps(case))
    assert main(["--out", str(tmp_path / "r"), "--report-only", "--particles", "10", "--sweep", "10"]) == 0
    summary = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert len(summary["cases"]) == 1 and summary["occlusion"] is None
    assert "walk_keypoints_kinematic" in summary["not_run"] and "occluded_anthropomorphic" in summary["not_run"]
    assert summary["figures"] == ["errors_per_frame", "particle_sweep"]  # the walk case is the N = 10 sweep point
    assert not (tmp_path / "r" / "occlusion.png").exists()
    rows = (tmp_path / "r" / "metrics.csv").read_text().splitlines()
    assert rows[0].endswith(",set") and [r.rsplit(",", 1)[1] for r in rows[1:]] == ["main", "sweep"]  # the repeat is marked
    with pytest.raises(SystemExit) as e:
        main(["--out", str(tmp_path / "bad"), "--report-only", "--occlusion-only"])
    assert e.value.code == 2 and not (tmp_path / "bad").exists()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_per_joint_split_of_the_pelvis_relative_error() -> None:
    from problems.track.synthetic_clips import joint_errors, per_joint_rel_mm

    rng = np.random.default_rng(0)
    truth_names = ("pelvis", "l_knee", "r_knee", "nose")
    truth = rng.normal(size=(5, 4, 3))
    est = truth[:, :3].copy() + np.array([0.5, 0.0, 0.0])  # a pelvis (absolute) offset: not relative error
    est[:, 1, 2] += 0.03  # the left knee 30 mm up
    split = per_joint_rel_mm(est, truth_names[:3], truth, truth_names)
    assert split == pytest.approx({"pelvis": 0.0, "l_knee": 30.0, "r_knee": 0.0})
    _, relative, _ = joint_errors(est, truth_names[:3], truth, truth_names)
    assert np.mean(list(split.values())) == pytest.approx(relative.mean())


def test_refine_again_bad_input_writes_nothing(tmp_path, capsys) -> None:
    """``evaluation_refine``: a source without cases/ and paths/, the source as --out, a
    --ground-sd <= 0, or a case file that is not a case's JSON (malformed, not an object,
    without the fields naming its path; read before anything is written): one line, exit 2,
    nothing written."""
    from problems.track.evaluation_refine import main

    (tmp_path / "src" / "cases").mkdir(parents=True)
    for argv in ([str(tmp_path / "src"), "--out", str(tmp_path / "out")],
                 [str(tmp_path / "none"), "--out", str(tmp_path / "out")]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2 and not (tmp_path / "out").exists()
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    (tmp_path / "src" / "paths").mkdir()
    with pytest.raises(SystemExit) as e:
        main([str(tmp_path / "src"), "--out", str(tmp_path / "src")])
    assert e.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1
    with pytest.raises(SystemExit) as e:
        main([str(tmp_path / "src"), "--out", str(tmp_path / "out"), "--ground-sd", "0"])
    assert e.value.code == 2 and not (tmp_path / "out").exists()
    capsys.readouterr()
    good = {"clip": "walk", "likelihood": "video", "prior": "kinematic", "particles": 10, "seed": 0}
    (tmp_path / "src" / "cases" / "a_video_case.json").write_text(json.dumps(good))  # read, then skipped
    for bad in ("{not json", json.dumps([1, 2]), json.dumps({"clip": "walk"})):
        (tmp_path / "src" / "cases" / "z_bad.json").write_text(bad)
        with pytest.raises(SystemExit) as e:
            main([str(tmp_path / "src"), "--out", str(tmp_path / "out")])
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and not (tmp_path / "out").exists() and len(err) == 1 and "z_bad.json" in err[0]


def test_knee_limit_lever_reaches_both_priors_and_defaults_to_table_3_1(capsys) -> None:
    """``pipeline.make_prior(knee_max=...)``: the AW's stance and swing knee rows and the
    kinematic prior's knee limits get the limit (rad), their other entries kept; without it
    Table 3.1's pi; the evaluation CLI refuses limits outside (0, 180] deg with exit 2."""
    from problems.track.evaluation import main
    from problems.track.pipeline import make_prior
    from problems.track.priors.dofs3d import TABLE_3_1
    from problems.track.priors.state import DOF

    limit = np.radians(90.0)
    walker, _ = make_prior("anthropomorphic", 30.0, 1.62, knee_max=limit)
    plain, _ = make_prior("anthropomorphic", 30.0, 1.62)
    for row in ("stance_knee", "swing_knee"):
        assert walker.rows[row].upper == limit and plain.rows[row].upper == np.pi
        assert walker.rows[row].sigma == plain.rows[row].sigma and walker.rows[row].k == plain.rows[row].k
    assert plain.rows["swing_knee"] == TABLE_3_1["swing_knee"]
    kinematic, extra = make_prior("kinematic", 30.0, 1.62, knee_max=limit)
    knees = [DOF["l_knee"], DOF["r_knee"]]
    assert np.all(kinematic.transition_arrays()[2]["upper"][knees] == limit)
    assert np.all(make_prior("kinematic", 30.0, 1.62)[0].transition_arrays()[2]["upper"][knees] == np.pi)
    assert extra["walker_prior"].rows["swing_knee"].upper == limit
    with pytest.raises(SystemExit) as e:
        main(["--out", "unused", "--knee-max", "200"])
    assert e.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1


def test_given_body_lengths_replace_the_keypoint_fit() -> None:
    """``run_case(dims=...)`` (the oracle diagnostic of results/track/kp-depth): the case's body is
    the given one (no keypoint fit) and the walkers' stature its hip-to-sole length / 0.53."""
    import dataclasses

    from problems.track.evaluation import run_case
    from problems.track.priors.body_pose import BodyDimensions

    dims = BodyDimensions.for_leg_length(0.9)
    case = run_case(make_clip("opensim_walk"), "keypoints", "kinematic", 20, 0, tau=-1, n_frames=3, dims=dims,
                    laplace=False)
    assert case["body"] == dataclasses.asdict(dims)
    assert case["height_m"] == pytest.approx(0.9 / 0.53, rel=1e-12)
    assert case["frames"] == 3 and np.isfinite(case["abs_mm"])
