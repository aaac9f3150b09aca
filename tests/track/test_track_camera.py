"""Cameras: projection against OpenCV's projectPoints, the FileStorage camera file."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from problems.track.camera import Camera, CameraError, CameraFileError, look_at, read_camera, write_camera


def _camera() -> Camera:
    rvec = np.array([0.2, -0.4, 0.1])
    R, _ = cv2.Rodrigues(rvec)
    K = np.array([[820.0, 0.0, 330.5], [0.0, 790.0, 241.25], [0.0, 0.0, 1.0]])
    return Camera(K, np.array([-0.28, 0.09, 0.0012, -0.0007, -0.015]), R, np.array([0.3, -0.1, 4.0]), (640, 480))


def test_projection_matches_opencv_with_distortion():
    cam = _camera()
    rng = np.random.default_rng(1)
    X = rng.uniform(-1.2, 1.2, (500, 3))  # within ~2.5 m of the origin, 4 m in front of the camera
    u = cam.project(X)
    rvec, _ = cv2.Rodrigues(cam.R)
    ref, _ = cv2.projectPoints(X.reshape(-1, 1, 3), rvec, cam.t, cam.K, cam.dist)
    err = np.abs(u - ref.reshape(-1, 2)).max()
    assert err < 1e-9, err
    # shape-generic: (N, J, 3) -> (N, J, 2)
    np.testing.assert_array_equal(cam.project(X.reshape(50, 10, 3)), u.reshape(50, 10, 2))


def test_behind_camera_is_nan_and_rays_invert_projection():
    cam = _camera()
    behind = cam.center - 2.0 * cam.R[2]  # 2 m behind, on the optical axis
    assert np.isnan(cam.project(behind)).all()
    X = np.array([[0.1, 0.2, 0.3], [-0.5, 0.4, 0.2]])
    d = cam.ray(cam.project(X))
    expect = (X - cam.center) / np.linalg.norm(X - cam.center, axis=1, keepdims=True)
    np.testing.assert_allclose(d, expect, atol=1e-6)  # undistortPoints iterates: ~1e-7


def test_look_at_centres_the_target():
    cam = look_at([5.0, -3.0, 1.5], [0.0, 0.5, 1.0], [0.0, 0.0, 1.0], 700.0, (640, 480))
    np.testing.assert_allclose(cam.project(np.array([0.0, 0.5, 1.0])), [319.5, 239.5], atol=1e-9)
    np.testing.assert_allclose(cam.center, [5.0, -3.0, 1.5], atol=1e-12)
    # world up projects upwards in the image (smaller v)
    assert cam.project(np.array([0.0, 0.5, 1.5]))[1] < 239.5


@pytest.mark.parametrize("suffix", [".yml", ".xml"])
def test_filestorage_round_trip(tmp_path, suffix):
    cam = _camera()
    path = tmp_path / f"cam{suffix}"
    write_camera(path, cam)
    back = read_camera(path)
    for key in ("K", "dist", "R", "t"):
        np.testing.assert_allclose(getattr(back, key), getattr(cam, key), rtol=1e-15, atol=1e-15)
    assert back.image_size == (640, 480)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_opencv_written_file_is_read(tmp_path):
    """A file written by plain OpenCV calls (matrix image_size, 4 distortion coefficients)."""
    cam = _camera()
    path = tmp_path / "opencv.yaml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("K", cam.K)
    fs.write("dist", cam.dist[:4].reshape(1, 4))
    fs.write("R", cam.R)
    fs.write("t", cam.t.reshape(3, 1))
    fs.write("image_size", np.array([[640, 480]], dtype=np.int32))
    fs.release()
    back = read_camera(path)
    np.testing.assert_array_equal(back.dist, np.append(cam.dist[:4], 0.0))
    assert back.image_size == (640, 480)


def _write_without(path, skip):
    cam = _camera()
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for key, value in (("K", cam.K), ("dist", cam.dist.reshape(1, 5)), ("R", cam.R), ("t", cam.t.reshape(3, 1)),
                       ("image_size", np.array([[640, 480]]))):
        if key != skip:
            fs.write(key, value)
    fs.release()


@pytest.mark.parametrize("skip,expected", [("K", "missing K (intrinsics)"), ("R", "missing R (pose)"),
                                           ("t", "missing t (pose)"), ("image_size", "missing image_size")])
def test_camera_file_without_k_or_pose(tmp_path, skip, expected):
    path = tmp_path / "cam.yml"
    _write_without(path, skip)
    with pytest.raises(CameraFileError) as info:
        read_camera(path)
    assert expected in str(info.value) and "\n" not in str(info.value)


def test_bad_camera_files_are_one_line_errors(tmp_path):
    garbage = tmp_path / "garbage.yml"
    garbage.write_text("%YAML:1.0\nK: [1, 2\n  ::: nonsense {{\n")
    bad_r = tmp_path / "bad_r.yml"
    cam = _camera()
    fs = cv2.FileStorage(str(bad_r), cv2.FILE_STORAGE_WRITE)
    fs.write("K", cam.K)
    fs.write("R", 1.5 * cam.R)
    fs.write("t", cam.t.reshape(3, 1))
    fs.write("image_size", np.array([[640, 480]]))
    fs.release()
    text_k = tmp_path / "text_k.yml"
    text_k.write_text("%YAML:1.0\nK: hello\nR: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nt: [0, 0, 1]\nimage_size: [640, 480]\n")
    empty = tmp_path / "empty.xml"
    empty.write_text("")
    for path, expected in ((garbage, "not an OpenCV FileStorage file"), (bad_r, "camera R must be a rotation"),
                           (tmp_path / "none.yml", "no such file"), (text_k, "K must be a matrix"),
                           (empty, "not an OpenCV FileStorage file")):
        with pytest.raises(CameraFileError) as info:
            read_camera(path)
        message = str(info.value)
        assert expected in message and "\n" not in message and message.startswith(str(path)), message


def test_invalid_camera_values():
    cam = _camera()
    with pytest.raises(CameraError, match="OpenCV has no skew"):
        Camera(cam.K + np.array([[0, 1.0, 0], [0, 0, 0], [0, 0, 0]]), cam.dist, cam.R, cam.t, (640, 480))
    with pytest.raises(CameraError, match="image_size"):
        Camera(cam.K, cam.dist, cam.R, cam.t, (640, -1))
