"""Synthetic truth: the rendered keypoints and video reproduce the projection of the 3D truth."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from problems.mocap.keypoints import read_keypoints
from problems.mocap.motion_file import read_motion
from problems.track.body_shape import BodyShape
from problems.track.camera import Camera, read_camera
from problems.track.render import (Occluder, background_texture, default_camera, main, render_frames,
                                   render_keypoints, truth)

WALK = Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5"


@pytest.fixture(scope="module")
def walk():
    m = read_motion(WALK)
    return replace(m, positions=m.positions[:12], confidence=None)


def test_default_camera_sees_the_whole_clip():
    m = read_motion(WALK)
    cam = default_camera(m)
    uv = cam.project(truth(m))
    w, h = cam.image_size
    assert np.all((uv[..., 0] > 0) & (uv[..., 0] < w) & (uv[..., 1] > 0) & (uv[..., 1] < h))
    assert np.all(cam.depth(truth(m)) > 2.0)
    # the head is above the feet in the image (v grows downwards)
    names = m.names
    assert np.all(uv[:, names.index("head"), 1] < uv[:, names.index("l_ankle"), 1])


def test_noise_free_keypoints_are_the_projection(walk):
    cam = default_camera(walk)
    kp = render_keypoints(walk, cam, np.random.default_rng(0), noise_px=0.0, dropout=0.0)
    np.testing.assert_array_equal(kp.positions, cam.project(truth(walk)))
    np.testing.assert_array_equal(kp.reference_positions, truth(walk))
    assert Camera.from_dict(kp.camera, kp.image_size).project(truth(walk)).tolist() == kp.positions.tolist()


def test_keypoint_noise_and_dropout_statistics():
    m = read_motion(WALK)
    cam = default_camera(m)
    kp = render_keypoints(m, cam, np.random.default_rng(1), noise_px=2.0, dropout=0.1)
    present = kp.present
    assert abs(1 - present.mean() - 0.1) < 0.02  # 191 x 22 draws: sd of the rate 0.006
    err = (kp.positions - cam.project(truth(m)))[present] * kp.confidence[present][:, None]
    assert abs(err.std() - 2.0) < 0.1  # 7.6e3 draws: sd of the sd estimate 0.016 px


def test_occluder_hides_keypoints(walk):
    cam = default_camera(walk)
    uv = cam.project(truth(walk))
    box = Occluder((0, float(np.median(uv[..., 1])), 640, 480), 3, 8)  # the lower half of the body
    kp = render_keypoints(walk, cam, np.random.default_rng(0), noise_px=0.0, dropout=0.0, occluder=box)
    hidden = ~kp.present
    assert hidden[3:8].sum() > 0 and not hidden[:3].any() and not hidden[8:].any()
    assert np.all(box.covers(uv[3:8][hidden[3:8]]))


def test_video_frame_paints_the_projected_body(walk):
    cam = default_camera(walk)
    frame = next(render_frames(walk, cam, np.random.default_rng(0), sensor_noise=0.0))
    changed = np.any(frame != background_texture(cam.image_size), axis=2)
    body = BodyShape(walk.names, walk.subject.height_m)
    X = truth(walk)[0]
    mask = np.zeros_like(changed, np.uint8)
    for _, polygon, _ in body.polygons(cam, X, walk.names):
        cv2.fillConvexPoly(mask, np.round(polygon * 16).astype(np.int32), 1, cv2.LINE_8, shift=4)
    # painted pixels are the union of the projected part polygons (pixels that keep the
    # texture colour by chance are rare: a shaded part colour equal to the texture)
    assert (changed & (mask == 0)).sum() == 0
    assert (mask.astype(bool) & ~changed).sum() <= 0.01 * mask.sum()
    # every joint between two parts projects inside the painted body
    uv = np.round(cam.project(X)).astype(int)
    for name in ("pelvis", "neck", "l_knee", "r_knee", "l_elbow", "l_ankle"):
        x, y = uv[walk.names.index(name)]
        assert changed[y, x], name


def test_sensor_noise_level(walk):
    cam = default_camera(walk)
    frame = next(render_frames(walk, cam, np.random.default_rng(0), sensor_noise=3.0)).astype(float)
    clean = background_texture(cam.image_size).astype(float)
    far = np.zeros(frame.shape[:2], bool)
    far[:40, :40] = True  # a corner the body never reaches
    assert abs((frame - clean)[far].std() - 3.0) < 0.15


def test_cli_writes_keypoints_video_camera(tmp_path, walk):
    from problems.mocap.motion_file import write_motion
    motion = tmp_path / "walk.h5"
    write_motion(motion, walk)
    out = {k: tmp_path / v for k, v in (("kp", "kp.h5"), ("video", "v.mp4"), ("cam", "cam.yml"))}
    assert main([str(motion), "--keypoints", str(out["kp"]), "--video", str(out["video"]),
                 "--camera-out", str(out["cam"]), "--noise-px", "0", "--dropout", "0"]) == 0
    kp = read_keypoints(out["kp"])
    cam = read_camera(out["cam"])
    np.testing.assert_allclose(kp.positions, cam.project(truth(walk)), atol=1e-9)
    cap = cv2.VideoCapture(str(out["video"]))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 12
    assert int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 640 and int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == 480
    cap.release()
    # and reading that camera back renders the same keypoints
    assert main([str(motion), "--camera", str(out["cam"]), "--keypoints", str(tmp_path / "kp2.h5"),
                 "--noise-px", "0", "--dropout", "0"]) == 0
    np.testing.assert_allclose(read_keypoints(tmp_path / "kp2.h5").positions, kp.positions, atol=1e-9)


@pytest.mark.parametrize("args,expected", [
    (["{missing}", "--keypoints", "{out}"], "no such file"),
    (["{motion}", "--camera", "{missing}", "--keypoints", "{out}"], "no such file"),
    (["{motion}", "--keypoints", "{out}", "--dropout", "1.5"], "--dropout"),
    (["{motion}"], "nothing to do"),
])
def test_cli_bad_input(tmp_path, capsys, walk, args, expected):
    from problems.mocap.motion_file import write_motion
    write_motion(tmp_path / "walk.h5", walk)
    fill = {"missing": str(tmp_path / "none.yml"), "out": str(tmp_path / "out.h5"), "motion": str(tmp_path / "walk.h5")}
    with pytest.raises(SystemExit) as info:
        main([a.format(**fill) for a in args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert expected in err and err.count("\n") == 1
    assert not (tmp_path / "out.h5").exists()


def test_outline_overlay(walk):
    from problems.track.render import draw_outline
    cam = default_camera(walk)
    image = np.zeros((480, 640, 3), np.uint8)
    body = BodyShape(walk.names, walk.subject.height_m)
    draw_outline(image, body, cam, truth(walk)[0], walk.names, colour=(0, 0, 255))
    ys, xs = np.nonzero(image[..., 2])
    uv = cam.project(truth(walk)[0])
    assert len(xs) > 100 and image[..., :2].max() == 0
    # the outline hugs the body: its box contains the joints' box, with at most ~10 cm (~9 px) around
    assert xs.min() <= uv[:, 0].min() and xs.max() >= uv[:, 0].max() and ys.min() <= uv[:, 1].min()
    assert uv[:, 0].min() - xs.min() < 15 and xs.max() - uv[:, 0].max() < 15


def test_render_with_lens_distortion(walk):
    """Keypoints and painted body follow the distorted projection, not the pinhole one."""
    base = default_camera(walk)
    cam = Camera(base.K, np.array([-0.25, 0.08, 0.001, -0.001, 0.0]), base.R, base.t, base.image_size)
    kp = render_keypoints(walk, cam, np.random.default_rng(0), noise_px=0.0, dropout=0.0)
    np.testing.assert_array_equal(kp.positions, cam.project(truth(walk)))
    shift = np.abs(cam.project(truth(walk)) - base.project(truth(walk))).max()
    assert shift > 3.0  # the distortion matters at this camera
    frame = next(render_frames(walk, cam, np.random.default_rng(0), sensor_noise=0.0))
    changed = np.any(frame != background_texture(cam.image_size), axis=2)
    uv = np.round(cam.project(truth(walk)[0])).astype(int)
    for name in ("pelvis", "neck", "l_knee", "r_knee"):
        x, y = uv[walk.names.index(name)]
        assert changed[y, x], name


def test_a_clip_without_a_neck_is_drawn_with_its_upper_body():
    """The OpenSim walk has shoulders and a head but no neck: the render adds one at the
    shoulders' midpoint (``render.drawn_joints``), so its torso (pelvis to neck) and head (neck
    to head) are painted; before, the upper torso, the shoulders and the head kept the texture."""
    from problems.track.render import drawn_joints

    m = read_motion(WALK.parent / "opensim_gait2354_walk.h5")
    m = replace(m, positions=m.positions[:1], confidence=None, reference_grf=None)
    names, X = drawn_joints(m)
    assert names == tuple(m.names) + ("neck",)
    shoulders = [names.index("l_shoulder"), names.index("r_shoulder")]
    np.testing.assert_allclose(X[:, -1], X[:, shoulders].mean(axis=1), atol=1e-12)
    cam = default_camera(m)
    frame = next(render_frames(m, cam, np.random.default_rng(0), sensor_noise=0.0))
    changed = np.any(frame != background_texture(cam.image_size), axis=2)
    body = BodyShape(names, m.subject.height_m)
    assert {"torso", "head"} <= {name for name, _, _ in body.polygons(cam, X[0], names)}
    uv = cam.project(X[0])
    for name in ("neck", "l_shoulder", "r_shoulder", "head"):
        x, y = np.round(uv[names.index(name)]).astype(int)
        assert changed[y, x], name
    # a midpoint of the neck and the head is painted (the head part), not just the joints
    x, y = np.round(0.5 * (uv[names.index("neck")] + uv[names.index("head")])).astype(int)
    assert changed[y, x]
    walk_names, _ = drawn_joints(read_motion(WALK))  # a clip with a neck is drawn as it is
    assert walk_names == tuple(read_motion(WALK).names)
