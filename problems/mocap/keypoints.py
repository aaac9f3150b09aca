"""The keypoint file (HDF5, FORMATS.md "Keypoint file format", version 1): one camera's
view of one person as 2D joints, a validating reader and an atomic writer of
:class:`Keypoints`.

Layout: root attributes ``format`` = "keypoints", ``version`` = 1, ``fps`` (Hz),
``image_size`` (width, height in pixels), ``source``; ``/keypoints/positions`` (T, J, 2)
pixels (x right, y down, centre of the top-left pixel at (0, 0) as in OpenCV; NaN where
missing), ``/keypoints/names`` (J,) from the joint vocabulary of the motion file,
optional ``/keypoints/confidence`` (T, J) detector scores 0..1, an optional ``/camera``
group with attributes ``K`` (3x3), ``dist`` (5: k1 k2 p1 p2 k3), ``R`` (3x3), ``t`` (3)
mapping world to camera (x_cam = R x_world + t, metres), and optional 3D truth
``/reference/joints/positions`` (T, Jr, 3) m with ``/reference/joints/names`` (Jr,).

Conventions of this reader (those of :mod:`problems.mocap.motion_file` where they apply)
---------------------------------------------------------------------------------------
* A keypoint is present when both coordinates are finite; one coordinate NaN, or any
  infinite coordinate, is an error. Keypoints outside the image are allowed (detectors
  extrapolate); a file with no present keypoint at all is an error.
* ``confidence`` is always a (T, J) array: the file's scores where a keypoint is present
  (each in 0..1), 1 where the file has none, 0 where the keypoint is missing.
* The camera must be usable: K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0 (no
  skew, as OpenCV's projectPoints), R a rotation (orthonormal to 1e-6, det +1), everything finite.

Every problem raises :class:`KeypointFileError` (a ``ValueError``) whose message is one
line naming the file and the problem, e.g.
``dets.h5: unknown joint names 'nose' (the vocabulary is pelvis, lumbar, ...)``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import h5py
import numpy as np

from problems.common.atomic import atomic_path
from problems.mocap.motion import JOINT_NAMES

FORMAT = "keypoints"
VERSION = 1
CAMERA_KEYS = ("K", "dist", "R", "t")
CAMERA_SHAPES = MappingProxyType({"K": (3, 3), "dist": (5,), "R": (3, 3), "t": (3,)})
ROTATION_TOL = 1e-6


class KeypointsError(ValueError):
    """Invalid keypoint content; the message is one line."""


class KeypointFileError(KeypointsError):
    """A keypoint file that cannot be used: one line naming the file and the problem."""

    def __init__(self, path: str | os.PathLike[str], problem: str):
        super().__init__(f"{os.fspath(path)}: {problem}")
        self.path = os.fspath(path)
        self.problem = problem


def _array(value: Any, what: str) -> np.ndarray:
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise KeypointsError(f"{what} must be numeric") from None


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def check_names(names: Any, what: str) -> tuple[str, ...]:
    """The names as a tuple, checked against the vocabulary and for duplicates."""
    names = tuple(names)
    if not all(isinstance(n, str) for n in names):
        raise KeypointsError(f"{what} must be strings")
    unknown = [n for n in names if n not in JOINT_NAMES]
    if unknown:
        raise KeypointsError(f"{what}: unknown joint names {', '.join(map(repr, unknown))} "
                             f"(the vocabulary is {', '.join(JOINT_NAMES)})")
    seen: set[str] = set()
    duplicates = sorted({n for n in names if n in seen or seen.add(n)})
    if duplicates:
        raise KeypointsError(f"{what}: duplicate joint names {', '.join(map(repr, duplicates))}")
    return names


def check_camera(K: Any, dist: Any, R: Any, t: Any) -> dict[str, np.ndarray]:
    """Validated camera arrays {K (3, 3), dist (5,), R (3, 3), t (3,)} (world -> camera,
    OpenCV conventions); raises :class:`KeypointsError` with a one-line message."""
    out = {}
    for key, value in zip(CAMERA_KEYS, (K, dist, R, t)):
        a = _array(value, f"camera {key}")
        shape = CAMERA_SHAPES[key]
        if a.size == math.prod(shape) and a.shape != shape:
            a = a.reshape(shape)  # (1, 5), (3, 1): the FileStorage shapes
        if a.shape != shape:
            raise KeypointsError(f"camera {key} must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise KeypointsError(f"camera {key} must be finite")
        out[key] = a
    K = out["K"]
    if not (K[0, 0] > 0 and K[1, 1] > 0 and K[0, 1] == 0 and K[1, 0] == 0
            and np.array_equal(K[2], [0.0, 0.0, 1.0])):
        raise KeypointsError(f"camera K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0 "
                             f"(OpenCV has no skew), got {K.tolist()}")
    R = out["R"]
    err = float(np.abs(R @ R.T - np.eye(3)).max())
    if err > ROTATION_TOL or np.linalg.det(R) <= 0:
        raise KeypointsError(f"camera R must be a rotation (R R^T = I to {ROTATION_TOL:g}, det +1); "
                             f"|R R^T - I| = {err:.3g}, det = {np.linalg.det(R):.6g}")
    return out


@dataclass(frozen=True, eq=False)
class Keypoints:
    """One camera's 2D view of one person; validated when built, arrays read-only.

    ``positions`` (T, J, 2) px, NaN where missing; ``confidence`` (T, J) (None: 1 where
    present); ``image_size`` (width, height) px; ``camera`` {K, dist, R, t} or None;
    ``reference_positions`` (T, Jr, 3) m with ``reference_names`` (Jr,) or both None.
    """

    fps: float
    image_size: tuple[int, int]
    names: tuple[str, ...]
    positions: np.ndarray
    confidence: np.ndarray | None = None
    source: str = ""
    camera: Mapping[str, np.ndarray] | None = None
    reference_positions: np.ndarray | None = None
    reference_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        try:
            fps = float(self.fps)
        except (TypeError, ValueError):
            raise KeypointsError(f"fps must be a positive finite number, got {self.fps!r}") from None
        if not (math.isfinite(fps) and fps > 0):
            raise KeypointsError(f"fps must be a positive finite number, got {fps!r}")
        put("fps", fps)
        size = np.asarray(self.image_size)
        if (size.shape != (2,) or size.dtype.kind not in "iuf" or not np.all(np.isfinite(size))
                or not np.all(size == np.round(size)) or not np.all(size > 0)):
            raise KeypointsError(f"image_size must be two positive integers (width, height), "
                                 f"got {np.asarray(self.image_size).tolist()!r}")
        put("image_size", (int(size[0]), int(size[1])))
        put("source", str(self.source))

        p = _array(self.positions, "/keypoints/positions")
        if p.ndim != 3 or p.shape[2] != 2:
            raise KeypointsError(f"/keypoints/positions must have shape (T, J, 2), got {p.shape}")
        T, J, _ = p.shape
        names = check_names(self.names, "/keypoints/names")
        if len(names) != J:
            raise KeypointsError(f"/keypoints/names has {len(names)} names but /keypoints/positions has {J} joints")
        put("names", names)
        if np.isinf(p).any():
            raise KeypointsError(f"/keypoints/positions has {int(np.isinf(p).sum())} infinite value(s); "
                                 "use NaN for missing keypoints")
        nan = np.isnan(p)
        partial = nan.any(axis=2) & ~nan.all(axis=2)
        if partial.any():
            k, j = (int(i) for i in np.argwhere(partial)[0])
            raise KeypointsError(f"/keypoints/positions frame {k} joint {names[j]!r} has one coordinate NaN")
        present = ~nan[:, :, 0]
        if T == 0 or J == 0 or not present.any():
            raise KeypointsError(f"no usable frame: /keypoints/positions of shape {p.shape} has no keypoint")
        put("positions", _readonly(p))

        if self.confidence is None:
            c = present.astype(np.float64)
        else:
            c = _array(self.confidence, "/keypoints/confidence")
            if c.shape != (T, J):
                raise KeypointsError(f"/keypoints/confidence must have shape (T, J) = {(T, J)}, got {c.shape}")
            bad = present & ~((c >= 0) & (c <= 1))
            if bad.any():
                k, j = (int(i) for i in np.argwhere(bad)[0])
                raise KeypointsError(f"/keypoints/confidence must lie in 0..1, got {float(c[k, j])!r} "
                                     f"at frame {k} joint {names[j]!r}")
            c = np.where(present, c, 0.0)
        put("confidence", _readonly(c))

        if self.camera is not None:
            missing = [k for k in CAMERA_KEYS if k not in self.camera]
            if missing:
                raise KeypointsError(f"/camera lacks {', '.join(missing)}")
            cam = check_camera(*(self.camera[k] for k in CAMERA_KEYS))
            put("camera", {k: _readonly(v) for k, v in cam.items()})

        if (self.reference_positions is None) != (self.reference_names is None):
            raise KeypointsError("/reference/joints needs both positions and names")
        if self.reference_positions is not None:
            r = _array(self.reference_positions, "/reference/joints/positions")
            rnames = check_names(self.reference_names, "/reference/joints/names")
            if r.ndim != 3 or r.shape[0] != T or r.shape[1] != len(rnames) or r.shape[2] != 3:
                raise KeypointsError(f"/reference/joints/positions must have shape (T, Jr, 3) = "
                                     f"{(T, len(rnames), 3)}, got {r.shape}")
            if np.isinf(r).any():
                raise KeypointsError("/reference/joints/positions has infinite values; use NaN for missing")
            put("reference_positions", _readonly(r))
            put("reference_names", rnames)

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def present(self) -> np.ndarray:
        """(T, J) bool: the keypoint is observed."""
        return ~np.isnan(self.positions[:, :, 0])


# -- reading -------------------------------------------------------------------------------
def _text(value: Any) -> str:
    if isinstance(value, (bytes, np.bytes_)):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _text(value[()])
    return value if isinstance(value, str) else str(value)


def _scalar(value: Any) -> Any:
    return value[()] if isinstance(value, np.ndarray) and value.shape == () else value


def _dataset(f: h5py.File, path: str, required: bool = True) -> h5py.Dataset | None:
    if path not in f:
        if required:
            raise KeypointsError(f"missing dataset /{path}")
        return None
    obj = f[path]
    if not isinstance(obj, h5py.Dataset):
        raise KeypointsError(f"/{path} must be a dataset, found a group")
    return obj


def _numeric(ds: h5py.Dataset, what: str) -> np.ndarray:
    if ds.dtype.kind not in "fiu":
        raise KeypointsError(f"{what} must be numeric, got dtype {ds.dtype}")
    return np.asarray(ds[()], dtype=np.float64)


def _names(ds: h5py.Dataset, what: str) -> tuple[str, ...]:
    if ds.dtype.kind not in "OSU" or ds.ndim != 1:
        raise KeypointsError(f"{what} must be a 1-D array of strings, got dtype {ds.dtype} shape {ds.shape}")
    return tuple(_text(v) for v in ds[()])


def _version(f: h5py.File) -> None:
    if "version" not in f.attrs:
        raise KeypointsError("missing root attribute 'version'")
    v = _scalar(f.attrs["version"])
    ok = isinstance(v, (int, np.integer, float, np.floating)) and not isinstance(v, (bool, np.bool_))
    if not ok or not float(v).is_integer() or int(v) != VERSION:
        raise KeypointsError(f"unsupported version {_text(v)!r} (this reader supports version {VERSION})")


def read_keypoints(path: str | os.PathLike[str]) -> Keypoints:
    """Read and validate a keypoint file; any problem raises :class:`KeypointFileError`."""
    path = Path(path)
    if not path.exists():
        raise KeypointFileError(path, "no such file")
    if path.is_dir():
        raise KeypointFileError(path, "is a directory, not a keypoint file")
    if not h5py.is_hdf5(path):
        raise KeypointFileError(path, "not an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            if "format" not in f.attrs:
                raise KeypointsError("not a keypoint file: no root attribute 'format'")
            fmt = _text(f.attrs["format"])
            if fmt != FORMAT:
                raise KeypointsError(f"not a keypoint file: format is {fmt!r}, expected {FORMAT!r}")
            _version(f)
            for key in ("fps", "image_size"):
                if key not in f.attrs:
                    raise KeypointsError(f"missing root attribute '{key}'")
            positions = _numeric(_dataset(f, "keypoints/positions"), "/keypoints/positions")
            names = _names(_dataset(f, "keypoints/names"), "/keypoints/names")
            conf_ds = _dataset(f, "keypoints/confidence", required=False)
            for group in ("camera", "reference"):
                if group in f and not isinstance(f[group], h5py.Group):
                    raise KeypointsError(f"/{group} must be a group, found a dataset")
            camera = None
            if "camera" in f:
                attrs = f["camera"].attrs
                missing = [k for k in CAMERA_KEYS if k not in attrs]
                if missing:
                    raise KeypointsError(f"/camera lacks the attribute(s) {', '.join(missing)}")
                camera = {k: attrs[k] for k in CAMERA_KEYS}
            ref_pos = ref_names = None
            if "reference/joints" in f:
                ref_pos = _numeric(_dataset(f, "reference/joints/positions"), "/reference/joints/positions")
                ref_names = _names(_dataset(f, "reference/joints/names"), "/reference/joints/names")
            return Keypoints(
                fps=_scalar(f.attrs["fps"]),
                image_size=f.attrs["image_size"],
                names=names,
                positions=positions,
                confidence=None if conf_ds is None else _numeric(conf_ds, "/keypoints/confidence"),
                source=_text(f.attrs.get("source", "")),
                camera=camera,
                reference_positions=ref_pos,
                reference_names=ref_names,
            )
    except KeypointFileError:
        raise
    except KeypointsError as exc:
        raise KeypointFileError(path, str(exc)) from None
    except (OSError, KeyError, TypeError, ValueError, RuntimeError) as exc:  # h5py on a corrupt or odd file
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise KeypointFileError(path, f"cannot read: {detail}") from None


# -- writing -------------------------------------------------------------------------------
def write_keypoints(path: str | os.PathLike[str], keypoints: Keypoints) -> None:
    """Write ``keypoints`` atomically in the FORMATS.md layout; ``/keypoints/confidence``
    only where it says more than "1 where present"."""
    if not isinstance(keypoints, Keypoints):
        raise TypeError("write_keypoints needs a Keypoints")
    kp = keypoints
    strings = h5py.string_dtype()
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["version"] = np.int64(VERSION)
        f.attrs["fps"] = np.float64(kp.fps)
        f.attrs["image_size"] = np.asarray(kp.image_size, dtype=np.int64)
        f.attrs["source"] = kp.source
        f["keypoints/positions"] = kp.positions
        f["keypoints/names"] = np.array(kp.names, dtype=strings)
        if not np.array_equal(kp.confidence, kp.present.astype(np.float64)):
            f["keypoints/confidence"] = kp.confidence
        if kp.camera is not None:
            g = f.create_group("camera")
            for key in CAMERA_KEYS:
                g.attrs[key] = np.asarray(kp.camera[key], dtype=np.float64)
        if kp.reference_positions is not None:
            f["reference/joints/positions"] = kp.reference_positions
            f["reference/joints/names"] = np.array(kp.reference_names, dtype=strings)
