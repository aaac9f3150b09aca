"""The keypoint file of FORMATS.md: round trip, and every bad file is a one-line error."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from problems.mocap.keypoints import (KeypointFileError, Keypoints, KeypointsError, read_keypoints,
                                      write_keypoints)


def _camera() -> dict[str, np.ndarray]:
    a = 0.3
    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return {"K": np.array([[800.0, 0.0, 320.0], [0.0, 810.0, 240.0], [0.0, 0.0, 1.0]]),
            "dist": np.array([0.1, -0.05, 0.001, 0.002, 0.01]), "R": R, "t": np.array([0.1, 0.2, 5.0])}


def _keypoints(**changes) -> Keypoints:
    rng = np.random.default_rng(0)
    T, names = 7, ("pelvis", "head", "l_ankle")
    p = rng.uniform(0, 600, (T, 3, 2))
    p[2, 1] = np.nan
    c = rng.uniform(0, 1, (T, 3))
    kw = dict(fps=25.0, image_size=(640, 480), names=names, positions=p, confidence=c, source="test",
              camera=_camera(), reference_positions=rng.normal(size=(T, 2, 3)),
              reference_names=("pelvis", "r_knee"))
    kw.update(changes)
    return Keypoints(**kw)


def test_round_trip(tmp_path):
    kp = _keypoints()
    path = tmp_path / "kp.h5"
    write_keypoints(path, kp)
    back = read_keypoints(path)
    assert back.fps == 25.0 and back.image_size == (640, 480) and back.names == kp.names
    assert back.source == "test"
    np.testing.assert_array_equal(back.positions, kp.positions)
    np.testing.assert_array_equal(back.confidence, kp.confidence)
    assert back.confidence[2, 1] == 0.0  # missing keypoint
    for key in ("K", "dist", "R", "t"):
        np.testing.assert_array_equal(back.camera[key], kp.camera[key])
    np.testing.assert_array_equal(back.reference_positions, kp.reference_positions)
    assert back.reference_names == ("pelvis", "r_knee")
    assert [p.name for p in tmp_path.iterdir()] == ["kp.h5"]  # no temp file left


def test_minimal_file_defaults(tmp_path):
    kp = _keypoints(confidence=None, camera=None, reference_positions=None, reference_names=None)
    write_keypoints(tmp_path / "kp.h5", kp)
    with h5py.File(tmp_path / "kp.h5") as f:
        assert "keypoints/confidence" not in f and "camera" not in f and "reference" not in f
    back = read_keypoints(tmp_path / "kp.h5")
    np.testing.assert_array_equal(back.confidence, back.present.astype(float))
    assert back.camera is None and back.reference_positions is None


def _edit(path, fn):
    with h5py.File(path, "r+") as f:
        fn(f)


def _replace(f, name, value):
    del f[name]
    f[name] = value


BAD_FILES = {
    "other names": (lambda f: _replace(f, "keypoints/names", np.array(["pelvis", "nose", "l_ankle"],
                                                                       dtype=h5py.string_dtype())),
                    "unknown joint names 'nose'"),
    "names count": (lambda f: _replace(f, "keypoints/names", np.array(["pelvis", "head"],
                                                                       dtype=h5py.string_dtype())),
                    "has 2 names but /keypoints/positions has 3 joints"),
    "3d positions": (lambda f: _replace(f, "keypoints/positions", np.zeros((7, 3, 3))),
                     "must have shape (T, J, 2)"),
    "confidence shape": (lambda f: _replace(f, "keypoints/confidence", np.zeros((7, 2))),
                         "/keypoints/confidence must have shape"),
    "confidence range": (lambda f: _replace(f, "keypoints/confidence", np.full((7, 3), 1.5)),
                         "must lie in 0..1"),
    "duplicate names": (lambda f: _replace(f, "keypoints/names", np.array(["pelvis", "head", "head"],
                                                                           dtype=h5py.string_dtype())),
                        "duplicate joint names 'head'"),
    "format": (lambda f: f.attrs.__setitem__("format", "motion"), "not a keypoint file"),
    "version": (lambda f: f.attrs.__setitem__("version", 2), "unsupported version"),
    "fps": (lambda f: f.attrs.__setitem__("fps", np.nan), "fps must be a positive finite number"),
    "image size": (lambda f: f.attrs.__setitem__("image_size", [640, 0]), "image_size must be two positive"),
    "no image size": (lambda f: f.attrs.__delitem__("image_size"), "missing root attribute 'image_size'"),
    "no positions": (lambda f: f.__delitem__("keypoints/positions"), "missing dataset /keypoints/positions"),
    "all missing": (lambda f: _replace(f, "keypoints/positions", np.full((7, 3, 2), np.nan)), "no usable frame"),
    "half nan": (lambda f: f["keypoints/positions"].__setitem__((0, 0, 0), np.nan), "one coordinate NaN"),
    "camera K": (lambda f: f["camera"].attrs.__setitem__("K", np.eye(2)), "camera K must have shape (3, 3)"),
    "camera R": (lambda f: f["camera"].attrs.__setitem__("R", 2 * np.eye(3)), "camera R must be a rotation"),
    "camera no t": (lambda f: f["camera"].attrs.__delitem__("t"), "/camera lacks the attribute(s) t"),
    "reference shape": (lambda f: _replace(f, "reference/joints/positions", np.zeros((6, 2, 3))),
                        "/reference/joints/positions must have shape"),
    "reference names": (lambda f: _replace(f, "reference/joints/names", np.array(["pelvis", "tail"],
                                                                                  dtype=h5py.string_dtype())),
                        "unknown joint names 'tail'"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_file_is_one_line_error(tmp_path, case):
    path = tmp_path / "bad.h5"
    write_keypoints(path, _keypoints())
    edit, expected = BAD_FILES[case]
    _edit(path, edit)
    with pytest.raises(KeypointFileError) as info:
        read_keypoints(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path)) and expected in message, message


def test_not_hdf5_and_missing(tmp_path):
    (tmp_path / "x.h5").write_text("hello")
    with pytest.raises(KeypointFileError, match="not an HDF5 file"):
        read_keypoints(tmp_path / "x.h5")
    with pytest.raises(KeypointFileError, match="no such file"):
        read_keypoints(tmp_path / "none.h5")


def test_write_refuses_bad_content_and_keeps_old_file(tmp_path):
    path = tmp_path / "kp.h5"
    write_keypoints(path, _keypoints())
    with pytest.raises(KeypointsError):
        _keypoints(names=("pelvis", "head", "nose"))
    with pytest.raises(TypeError):
        write_keypoints(path, "not keypoints")
    assert read_keypoints(path).names == ("pelvis", "head", "l_ankle")
