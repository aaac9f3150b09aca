"""``python -m problems.track``: bad input (one line, exit 2, nothing written) and a short
run on a synthetic keypoint render whose output is a valid motion file with /track, which
``python -m problems.smooth`` then reads and smooths (the whole pipeline)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import h5py
import numpy as np
import pytest

from problems.mocap.keypoints import read_keypoints, write_keypoints
from problems.mocap.motion_file import read_motion
from problems.track.cli import main
from problems.track.camera import write_camera
from problems.track.render import default_camera, render_keypoints

WALK = Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5"


@pytest.fixture(scope="module")
def render(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("render")
    motion = read_motion(WALK)
    camera = default_camera(motion)
    kp = render_keypoints(motion, camera, np.random.default_rng(0))
    write_keypoints(d / "kp.h5", kp)
    write_camera(d / "cam.yml", camera)
    return d / "kp.h5", d / "cam.yml"


def run_bad(args: list[str], out: Path, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        main(args + ["--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and "Traceback" not in err
    assert not out.exists()
    assert not out.parent.exists() or not any(p.name.startswith(f".{out.name}") for p in out.parent.iterdir())
    return err


def test_help(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "--particles" in capsys.readouterr().out


def test_unreadable_video(tmp_path, render, capsys) -> None:
    video = tmp_path / "broken.avi"
    video.write_text("not a video")
    err = run_bad([str(video), "--camera", str(render[1])], tmp_path / "out" / "t.h5", capsys)
    assert "cannot read video" in err


def test_camera_without_K(tmp_path, render, capsys) -> None:
    text = render[1].read_text()
    start = text.index("K:")
    end = text.index("dist:")
    cam = tmp_path / "noK.yml"
    cam.write_text(text[:start] + text[end:])
    err = run_bad([str(render[0]), "--camera", str(cam)], tmp_path / "out" / "t.h5", capsys)
    assert "K" in err


def test_camera_without_pose(tmp_path, render, capsys) -> None:
    text = render[1].read_text()
    cam = tmp_path / "noR.yml"
    cam.write_text(text[:text.index("R:")] + text[text.index("image_size:"):])
    run_bad([str(render[0]), "--camera", str(cam)], tmp_path / "out" / "t.h5", capsys)


def _rewrite(src: Path, dst: Path, names=None, positions=None) -> None:
    with h5py.File(src, "r") as f_in, h5py.File(dst, "w") as f:
        for k, v in f_in.attrs.items():
            f.attrs[k] = v
        pos = f_in["keypoints/positions"][()] if positions is None else positions
        f["keypoints/positions"] = pos
        nm = [n.decode() if isinstance(n, bytes) else n for n in f_in["keypoints/names"][()]]
        f["keypoints/names"] = np.array(nm if names is None else names, dtype=h5py.string_dtype())


def test_keypoints_with_unknown_names(tmp_path, render, capsys) -> None:
    kp = read_keypoints(render[0])
    names = list(kp.names)
    names[0] = "nose_tip"
    bad = tmp_path / "names.h5"
    _rewrite(render[0], bad, names=names)
    err = run_bad([str(bad), "--camera", str(render[1])], tmp_path / "out" / "t.h5", capsys)
    assert "nose_tip" in err


def test_keypoints_with_wrong_shape(tmp_path, render, capsys) -> None:
    kp = read_keypoints(render[0])
    bad = tmp_path / "shape.h5"
    _rewrite(render[0], bad, positions=np.concatenate([kp.positions, kp.positions[..., :1]], axis=-1))
    run_bad([str(bad), "--camera", str(render[1])], tmp_path / "out" / "t.h5", capsys)


def test_bad_options(tmp_path, render, capsys) -> None:
    run_bad([str(render[0]), "--camera", str(render[1]), "--particles", "3"], tmp_path / "out" / "t.h5", capsys)
    run_bad([str(tmp_path / "missing.h5"), "--camera", str(render[1])], tmp_path / "out" / "t.h5", capsys)
    base = [str(render[0]), "--camera", str(render[1])]
    for box in (["nan", "1", "2", "3"], ["10", "10", "5", "5"], ["1", "9", "5", "2"]):
        assert "--start-box" in run_bad(base + ["--start-box", *box], tmp_path / "out" / "t.h5", capsys)
    for fps in ("0", "-30", "nan"):
        assert "--fps" in run_bad(base + ["--fps", fps], tmp_path / "out" / "t.h5", capsys)


def test_unwritable_outputs_fail_before_tracking(tmp_path, render, capsys) -> None:
    """An --out or --video under a regular file, or an --out that is a directory: one line, exit 2."""
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(SystemExit) as exc:
        main([str(render[0]), "--camera", str(render[1]), "--out", str(blocker / "t.h5")])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and "\n" not in err and "not a directory" in err
    assert blocker.read_text() == "x"
    err = run_bad([str(render[0]), "--camera", str(render[1]), "--video", str(blocker / "o.mp4")],
                  tmp_path / "out" / "t.h5", capsys)
    assert "not a directory" in err
    (tmp_path / "dir.h5").mkdir()
    with pytest.raises(SystemExit) as exc:
        main([str(render[0]), "--camera", str(render[1]), "--out", str(tmp_path / "dir.h5")])
    assert exc.value.code == 2 and "is a directory" in capsys.readouterr().err


@pytest.fixture(scope="module")
def short_track(tmp_path_factory, render) -> tuple[Path, int, str]:
    """(track.h5, exit code, stderr) of a 12-frame, 100-particle track of the render (with the
    overlay video beside it): run once, shared by the CLI and the pipeline test."""
    d = tmp_path_factory.mktemp("track")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main([str(render[0]), "--camera", str(render[1]), "--out", str(d / "track.h5"), "--particles", "100",
                     "--frames", "12", "--seed", "1", "--video", str(d / "overlay.mp4")])
    return d / "track.h5", code, err.getvalue()


def test_short_track_writes_motion_file(short_track, render) -> None:
    out, code, err = short_track
    assert code == 0
    assert "frame 12/12" in err
    motion = read_motion(out)
    assert motion.positions.shape == (12, 18, 3) and np.all(np.isfinite(motion.positions))
    with h5py.File(out, "r") as f:
        g = f["track"]
        assert g.attrs["prior"] == "anthropomorphic" and g.attrs["n_particles"] == 100
        assert g["ess"].shape == (12,) and np.all(g["ess"][()] >= 1) and np.all(g["ess"][()] <= 100)
        assert np.isfinite(g.attrs["log_likelihood"])
        filtered = g["smc_map_positions"][()]  # the filter's own MAP path; the motion is it refined
        assert filtered.shape == motion.positions.shape and g.attrs["seconds_refine"] > 0
        assert 0 < np.abs(filtered - motion.positions).max() < 0.3
    truth = read_keypoints(render[0]).reference_positions[:12, 0]
    assert np.linalg.norm(motion.positions[:, 0] - truth, axis=-1).mean() < 0.5  # pelvis within 0.5 m
    assert (out.parent / "overlay.mp4").stat().st_size > 1000


@pytest.mark.slow
def test_smooth_reads_the_track_the_whole_pipeline(short_track, tmp_path, capsys) -> None:
    """The thesis's pipeline: ``python -m problems.track`` keypoints -> track.h5 ->
    ``python -m problems.smooth track.h5`` reads the MAP track and smooths it (one IPOPT
    iteration at the track's 30 Hz and no polish, whose own cap --polish-iterations would add
    40 exact-Hessian iterations, 45 s here: a run, not a converged smoothing, so exit 1 with
    status "failed" is the honest outcome; exit 2 would mean the smoother refused the track)."""
    from problems.smooth.__main__ import main as smooth_main

    track, code, _ = short_track
    assert code == 0
    out = tmp_path / "smooth.h5"
    code = smooth_main([str(track), "--out", str(out), "--rate", "30", "--max-iterations", "1", "--polish", "none",
                       "--threads", "1"])
    err = capsys.readouterr().err
    assert code in (0, 1), err
    assert "kinematic fit: 12 frames" in err and "stage 1: 30 Hz, 12 frames" in err
    smoothed = read_motion(out)
    assert smoothed.fps == 30.0 and smoothed.positions.shape[0] == 12 and np.all(np.isfinite(smoothed.positions))
    tracked = read_motion(track)
    common = [n for n in tracked.names if n in smoothed.names]
    assert len(common) >= 12
    gap = np.linalg.norm(smoothed.positions[:, [smoothed.names.index(n) for n in common]]
                         - tracked.positions[:, [tracked.names.index(n) for n in common]], axis=-1)
    assert np.median(gap) < 0.1  # the smoothed body stays on the tracked one (m)
    with h5py.File(out, "r") as f:
        assert f["smooth"].attrs["status"] == ("solved" if code == 0 else "failed")
        assert "problems.track" in f.attrs["source"]


def test_lost_track_status() -> None:
    from problems.track.pipeline import TrackResult

    def result(fallen):
        return TrackResult(names=("pelvis",), fps=30.0, joints=np.zeros((4, 1, 3)), mean_joints=np.zeros((4, 1, 3)),
                           smc=None, prior="anthropomorphic", config=None, seconds=1.0,
                           fallen_fraction=None if fallen is None else np.asarray(fallen))
    assert result(None).status == "ok" and result(None).lost_at is None
    assert result([0.0, 0.5, 0.99, 0.2]).status == "ok"
    lost = result([0.0, 0.7, 1.0, 1.0])
    assert lost.status == "failed" and lost.lost_at == 2
