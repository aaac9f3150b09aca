"""Calibrated pinhole cameras with lens distortion, in OpenCV's conventions, and the camera
file (OpenCV FileStorage YAML or XML, FORMATS.md "Camera file").

Frames and units: world frame of the motion file (metres); camera frame x right, y down,
z forward (optical axis), x_cam = R x_world + t; pixels x right, y down, the centre of the
top-left pixel at (0, 0). Distortion is OpenCV's five-coefficient model (k1 k2 p1 p2 k3):
with (x, y) = (X/Z, Y/Z) and r^2 = x^2 + y^2,
x'' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2),
y'' = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y,
u = fx x'' + cx, v = fy y'' + cy — what ``cv2.projectPoints`` computes (tested to 1e-9 px).

The camera file holds matrices ``K`` (3x3), ``dist`` (1x5; 1x4 is read with k3 = 0;
absent means no distortion), ``R`` (3x3), ``t`` (3x1) and ``image_size`` (width, height:
a sequence or a 1x2 / 2x1 matrix). Any problem is a :class:`CameraFileError`, one line
naming the file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import cv2
import numpy as np

from problems.common.atomic import atomic_path
from problems.mocap.keypoints import CAMERA_KEYS, Keypoints, KeypointsError, check_camera

CAMERA_SUFFIXES = (".yml", ".yaml", ".xml")
MIN_DEPTH = 1e-6
"""Points closer than this to the camera plane (m), or behind it, project to NaN."""


class CameraError(ValueError):
    """An unusable camera; the message is one line."""


class CameraFileError(CameraError):
    """A camera file that cannot be used: one line naming the file and the problem."""

    def __init__(self, path: str | os.PathLike[str], problem: str):
        super().__init__(f"{os.fspath(path)}: {problem}")
        self.path = os.fspath(path)
        self.problem = problem


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera: intrinsics ``K`` (3, 3) px, distortion ``dist`` (5,), world ->
    camera rotation ``R`` (3, 3) and translation ``t`` (3,) m, ``image_size`` (width,
    height) px. Validated when built; arrays read-only."""

    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    image_size: tuple[int, int]

    def __post_init__(self) -> None:
        try:
            arrays = check_camera(self.K, self.dist, self.R, self.t)
        except KeypointsError as exc:
            raise CameraError(str(exc)) from None
        for key, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, key, a)
        size = np.asarray(self.image_size)
        if size.shape != (2,) or not np.all(np.isfinite(size)) or not np.all(size == np.round(size)) \
                or not np.all(size > 0):
            raise CameraError(f"image_size must be two positive integers (width, height), got {size.tolist()!r}")
        object.__setattr__(self, "image_size", (int(size[0]), int(size[1])))

    # -- geometry --------------------------------------------------------------------------
    @property
    def center(self) -> np.ndarray:
        """Optical centre in the world frame (m): -R^T t."""
        return -self.R.T @ self.t

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) m -> camera frame (..., 3) m."""
        return np.asarray(points, dtype=np.float64) @ self.R.T + self.t

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (..., 2) of world points (..., 3) m, with distortion; NaN for
        points behind the camera (depth < MIN_DEPTH) and for NaN inputs."""
        pc = self.to_camera(points)
        z = pc[..., 2]
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(z >= MIN_DEPTH, z, np.nan)
            x, y = pc[..., 0] / z, pc[..., 1] / z
        k1, k2, p1, p2, k3 = self.dist
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        K = self.K
        return np.stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=-1)

    def depth(self, points: np.ndarray) -> np.ndarray:
        """Depth along the optical axis (...,) m of world points (..., 3)."""
        return self.to_camera(points)[..., 2]

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Normalised image coordinates (..., 2) (x = X/Z, y = Y/Z) of pixels (..., 2)."""
        px = np.asarray(pixels, dtype=np.float64)
        out = cv2.undistortPoints(px.reshape(-1, 1, 2), self.K, self.dist)
        return out.reshape(px.shape)

    def ray(self, pixels: np.ndarray) -> np.ndarray:
        """Unit viewing directions (..., 3) in the world frame through pixels (..., 2)."""
        xy = self.undistort_pixels(pixels)
        d = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1) @ self.R
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    # -- conversions -----------------------------------------------------------------------
    def as_dict(self) -> dict[str, np.ndarray]:
        """{K, dist, R, t}: the ``/camera`` attributes of a keypoint file."""
        return {k: np.array(getattr(self, k)) for k in CAMERA_KEYS}

    @classmethod
    def from_dict(cls, arrays: Mapping[str, Any], image_size: Any) -> "Camera":
        """From {K, dist, R, t} (a keypoint file's ``camera``) and ``image_size``."""
        missing = [k for k in CAMERA_KEYS if k not in arrays]
        if missing:
            raise CameraError(f"camera lacks {', '.join(missing)}")
        return cls(*(arrays[k] for k in CAMERA_KEYS), image_size=image_size)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray, focal_px: float,
            image_size: tuple[int, int], dist: np.ndarray | None = None) -> Camera:
    """A camera at ``eye`` (m) looking at ``target`` with image "up" along ``up`` (world),
    focal length ``focal_px`` (px) and the principal point at the image centre."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    z = target - eye
    if np.linalg.norm(z) == 0:
        raise CameraError("look_at: eye and target coincide")
    z = z / np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise CameraError("look_at: the viewing direction is parallel to up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    w, h = image_size
    K = np.array([[focal_px, 0.0, (w - 1) / 2], [0.0, focal_px, (h - 1) / 2], [0.0, 0.0, 1.0]])
    return Camera(K, np.zeros(5) if dist is None else dist, R, -R @ eye, image_size)


# -- the camera file -----------------------------------------------------------------------
def _matrix(fs: cv2.FileStorage, key: str) -> np.ndarray | None:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        return None
    if node.isSeq():
        items = [node.at(i) for i in range(node.size())]
        if not all(item.isReal() or item.isInt() for item in items):
            raise CameraError(f"{key} must be a matrix or a flat sequence of numbers")
        return np.array([item.real() for item in items], dtype=np.float64)
    if node.isReal() or node.isInt():
        return np.array([node.real()])
    if not node.isMap():
        raise CameraError(f"{key} must be a matrix or a flat sequence of numbers")
    try:
        m = node.mat()
    except cv2.error:
        m = None
    if m is None:
        raise CameraError(f"{key} must be a matrix (!!opencv-matrix) or a flat sequence of numbers")
    return np.asarray(m, dtype=np.float64)


def read_camera(path: str | os.PathLike[str]) -> Camera:
    """Read and validate a camera file (FileStorage YAML or XML)."""
    path = Path(path)
    if not path.is_file():
        raise CameraFileError(path, "no such file" if not path.exists() else "not a file")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_FORMAT_AUTO)
    except (cv2.error, SystemError) as exc:  # a parse error surfaces as SystemError from cv2.error
        cause = exc.__cause__ or exc.__context__ or exc
        lines = [s.strip() for s in str(cause).splitlines() if s.strip()]
        raise CameraFileError(path, f"not an OpenCV FileStorage file ({lines[-1] if lines else 'parse error'})") from None
    try:
        if not fs.isOpened():
            raise CameraError("cannot open as an OpenCV FileStorage file")
        values = {key: _matrix(fs, key) for key in ("K", "dist", "R", "t", "image_size")}
    except CameraError as exc:
        raise CameraFileError(path, str(exc)) from None
    finally:
        fs.release()
    missing = [k for k in ("K", "R", "t", "image_size") if values[k] is None]
    if missing:
        what = {"K": "K (intrinsics)", "R": "R (pose)", "t": "t (pose)", "image_size": "image_size"}
        raise CameraFileError(path, f"missing {', '.join(what[k] for k in missing)}")
    dist = np.zeros(5) if values["dist"] is None else values["dist"].ravel()
    if dist.size == 4:
        dist = np.append(dist, 0.0)
    if dist.size != 5:
        raise CameraFileError(path, f"dist must have 4 or 5 coefficients (k1 k2 p1 p2 [k3]), got {dist.size}")
    size = values["image_size"].ravel()
    if size.size != 2:
        raise CameraFileError(path, f"image_size must be (width, height), got {size.size} values")
    try:
        return Camera(values["K"], dist, values["R"], values["t"].ravel(), tuple(size))
    except CameraError as exc:
        raise CameraFileError(path, str(exc)) from None


def keypoints_camera(keypoints: Keypoints, camera_path: str | os.PathLike[str] | None) -> Camera | None:
    """The camera of a keypoint file: the camera file ``camera_path`` if given (it wins),
    else the file's own ``/camera`` (world metres, its image size), else None."""
    if camera_path is not None:
        return read_camera(camera_path)
    if keypoints.camera is not None:
        return Camera.from_dict(keypoints.camera, keypoints.image_size)
    return None


def write_camera(path: str | os.PathLike[str], camera: Camera) -> None:
    """Write ``camera`` atomically as FileStorage YAML (.yml/.yaml) or XML (.xml)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CAMERA_SUFFIXES:
        raise CameraError(f"{path}: camera files end in {', '.join(CAMERA_SUFFIXES)}")
    with atomic_path(path) as tmp:
        target = tmp.with_suffix(suffix)  # FileStorage picks the format from the suffix
        try:
            fs = cv2.FileStorage(str(target), cv2.FILE_STORAGE_WRITE)
            fs.write("K", camera.K)
            fs.write("dist", camera.dist.reshape(1, 5))
            fs.write("R", camera.R)
            fs.write("t", camera.t.reshape(3, 1))
            fs.startWriteStruct("image_size", cv2.FileNode_SEQ | cv2.FileNode_FLOW)
            for v in camera.image_size:
                fs.write("", int(v))
            fs.endWriteStruct()
            fs.release()
            os.replace(target, tmp)
        finally:
            if target.exists():
                target.unlink()
