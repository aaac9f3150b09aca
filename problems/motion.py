"""The motion file (HDF5, FORMATS.md version 1): a validating reader and an atomic writer.

One file holds one motion of one subject: 3D joint centres ``/joints/positions`` (T, J, 3)
in metres (NaN where missing) with their ``/joints/names`` from the 22-name vocabulary
:data:`JOINT_NAMES`, an optional ``/joints/confidence`` (T, J), the frame rate ``fps``,
the nominal ``up`` direction and free-text ``source`` as root attributes, and optional
``/subject`` and ``/reference`` groups (measured ground reaction forces, the true ground
plane, clean positions when ``/joints/positions`` is a corrupted copy).

Conventions of this reader
--------------------------
* A point is present when all three coordinates are finite; a point with some but not
  all coordinates NaN, or any infinite coordinate, is an error (NaN alone means missing).
* ``confidence`` is always a (T, J) array: the file's values where a point is present
  (each must lie in 0..1), 1 where the file has none, and 0 where the point is missing.
* ``up`` is stored as a unit vector; absent ``up`` means ``[0, 0, 1]``, absent ``source``
  the empty string.
* Subject defaults when ``/subject`` or one of its attributes is absent:
  :data:`DEFAULT_MASS_KG` = 70 kg, :data:`DEFAULT_HEIGHT_M` = 1.75 m,
  :data:`DEFAULT_SEX` = "male" (typical adult values, and de Leva's male table).
  ``Subject.from_file`` says whether ``/subject`` exists, ``Subject.defaulted`` which
  attributes took their default (the four files in ``shared/data`` have mass and height
  but no sex).
* ``/reference/ground`` ``normal`` must be a unit vector (to 1e-6; it is renormalised).
  GRF forces and centres of pressure may hold NaN (unloaded foot), not infinities.

Every problem with a file raises :class:`MotionFileError`, a ``ValueError`` whose message
is one line naming the file and the problem, e.g.
``walk.h5: unknown joint names 'l_finger', 'tail' (the vocabulary is pelvis, lumbar, ...)``.

``python -m problems.motion FILE...`` prints a one-line summary per file, or the error
(exit status 2).
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import h5py
import numpy as np

from problems.atomic import atomic_path
from problems.cli import BAD_INPUT, Parser

FORMAT = "motion"
VERSION = 1

JOINT_NAMES = (
    "pelvis", "lumbar", "neck", "head",
    "l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist",
    "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle",
    "l_heel", "r_heel", "l_toe", "r_toe", "l_mtp", "r_mtp",
)
"""The FORMATS.md joint-name vocabulary (22 names)."""

DEFAULT_MASS_KG = 70.0
DEFAULT_HEIGHT_M = 1.75
DEFAULT_SEX = "male"
SEXES = ("male", "female")
GRF_SIDES = ("left", "right")
DEFAULT_UP = (0.0, 0.0, 1.0)


class MotionError(ValueError):
    """Invalid motion content; ``problem`` is a one-line description."""

    def __init__(self, problem: str):
        super().__init__(problem)
        self.problem = problem


class MotionFileError(MotionError):
    """A motion file that cannot be used: one line naming the file and the problem."""

    def __init__(self, path: str | os.PathLike[str], problem: str):
        ValueError.__init__(self, f"{os.fspath(path)}: {problem}")
        self.problem = problem
        self.path = os.fspath(path)


def _positive(value: Any, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise MotionError(f"{what} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise MotionError(f"{what} must be a positive finite number, got {x!r}")
    return x


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _float_array(value: Any, what: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionError(f"{what} must be numeric") from None
    return a


def _no_inf(a: np.ndarray, what: str) -> None:
    bad = np.isinf(a)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise MotionError(f"{what} has {int(bad.sum())} infinite value(s) (first at index {first}); "
                          "use NaN for missing values")


@dataclass(frozen=True)
class Subject:
    """Body size. ``from_file``: the file has ``/subject``; ``defaulted``: the attributes
    (of mass_kg, height_m, sex) that took the module defaults (70 kg, 1.75 m, male)."""

    mass_kg: float
    height_m: float
    sex: str
    from_file: bool = True
    defaulted: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_kg", _positive(self.mass_kg, "/subject mass_kg"))
        object.__setattr__(self, "height_m", _positive(self.height_m, "/subject height_m"))
        if self.sex not in SEXES:
            raise MotionError(f"/subject sex must be 'male' or 'female', got {self.sex!r}")
        unknown = set(self.defaulted) - {"mass_kg", "height_m", "sex"}
        if unknown:
            raise ValueError(f"Subject.defaulted: unknown attributes {sorted(unknown)}")
        object.__setattr__(self, "defaulted", tuple(self.defaulted))

    @classmethod
    def default(cls) -> "Subject":
        """The documented defaults, used when a file has no ``/subject``."""
        return cls(DEFAULT_MASS_KG, DEFAULT_HEIGHT_M, DEFAULT_SEX, from_file=False,
                   defaulted=("mass_kg", "height_m", "sex"))


@dataclass(frozen=True, eq=False)
class Motion:
    """One motion of one subject; validated when built, arrays read-only.

    ``positions`` (T, J, 3) m, NaN where missing; ``confidence`` (T, J) (None: 1 where
    present); ``reference_grf`` {"left"/"right": {"force": (T, 3) N, "cop": (T, 3) m}};
    ``reference_ground`` (unit normal (3,), offset) of the plane n . p = offset;
    ``reference_positions`` (T, J, 3) clean positions; ``reference_attrs`` any other
    attributes of ``/reference`` (e.g. ``belt_speed_mps``), kept for writing back.
    """

    fps: float
    up: np.ndarray
    source: str
    names: tuple[str, ...]
    positions: np.ndarray
    confidence: np.ndarray | None = None
    subject: Subject = field(default_factory=Subject.default)
    reference_grf: Mapping[str, Mapping[str, np.ndarray]] | None = None
    reference_ground: tuple[np.ndarray, float] | None = None
    reference_positions: np.ndarray | None = None
    reference_attrs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        put("fps", _positive(self.fps, "fps"))
        up = _float_array(self.up, "up")
        if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) == 0:
            raise MotionError(f"up must be a finite non-zero 3-vector, got {np.asarray(self.up).tolist()!r}")
        put("up", _readonly(up / np.linalg.norm(up)))
        put("source", str(self.source))

        p = _float_array(self.positions, "/joints/positions")
        if p.ndim != 3 or p.shape[2] != 3:
            raise MotionError(f"/joints/positions must have shape (T, J, 3), got {p.shape}")
        T, J, _ = p.shape
        names = tuple(self.names)
        if not all(isinstance(n, str) for n in names):
            raise MotionError("/joints/names must be strings")
        if len(names) != J:
            raise MotionError(f"/joints/names has {len(names)} names but /joints/positions has {J} joints")
        unknown = [n for n in names if n not in JOINT_NAMES]
        if unknown:
            raise MotionError(f"unknown joint names {', '.join(map(repr, unknown))} "
                              f"(the vocabulary is {', '.join(JOINT_NAMES)})")
        seen: set[str] = set()
        duplicates = sorted({n for n in names if n in seen or seen.add(n)})
        if duplicates:
            raise MotionError(f"duplicate joint names {', '.join(map(repr, duplicates))}")
        put("names", names)
        _no_inf(p, "/joints/positions")
        nan = np.isnan(p)
        partial = nan.any(axis=2) & ~nan.all(axis=2)
        if partial.any():
            k, j = (int(i) for i in np.argwhere(partial)[0])
            raise MotionError(f"/joints/positions frame {k} joint {names[j]!r} has some but not all "
                              f"coordinates NaN ({int(partial.sum())} such point(s))")
        present = ~nan[:, :, 0]
        if T == 0 or J == 0:
            raise MotionError(f"no usable frame: /joints/positions has shape {p.shape}")
        if not present.any():
            raise MotionError(f"no usable frame: all {T} frames of /joints/positions are missing (NaN)")
        put("positions", _readonly(p))

        if self.confidence is None:
            c = present.astype(np.float64)
        else:
            c = _float_array(self.confidence, "/joints/confidence")
            if c.shape != (T, J):
                raise MotionError(f"/joints/confidence must have shape (T, J) = {(T, J)}, got {c.shape}")
            where = present & ~((c >= 0) & (c <= 1))
            if where.any():
                k, j = (int(i) for i in np.argwhere(where)[0])
                raise MotionError(f"/joints/confidence must lie in 0..1 where a position is present, "
                                  f"got {float(c[k, j])!r} at frame {k} joint {names[j]!r}")
            c = np.where(present, c, 0.0)
        put("confidence", _readonly(c))

        if not isinstance(self.subject, Subject):
            raise MotionError("subject must be a Subject")
        put("reference_grf", None if self.reference_grf is None else self._check_grf(self.reference_grf, T))
        put("reference_ground", None if self.reference_ground is None else self._check_ground(self.reference_ground))
        if self.reference_positions is not None:
            r = _float_array(self.reference_positions, "/reference/joints/positions")
            if r.shape != p.shape:
                raise MotionError(f"/reference/joints/positions must have the shape of /joints/positions "
                                  f"{p.shape}, got {r.shape}")
            _no_inf(r, "/reference/joints/positions")
            put("reference_positions", _readonly(r))
        put("reference_attrs", MappingProxyType(dict(self.reference_attrs)))

    @staticmethod
    def _check_grf(grf: Mapping, T: int) -> Mapping:
        if not isinstance(grf, Mapping) or not grf:
            raise MotionError("/reference/grf must hold a 'left' and/or 'right' group")
        out = {}
        for side, group in grf.items():
            if side not in GRF_SIDES:
                raise MotionError(f"/reference/grf has unknown group {side!r} (expected left, right)")
            if not isinstance(group, Mapping):
                raise MotionError(f"/reference/grf/{side} must be a group with 'force' and 'cop'")
            extra = set(group) - {"force", "cop"}
            if extra:
                raise MotionError(f"/reference/grf/{side} has unknown entries {sorted(extra)} (expected force, cop)")
            arrays = {}
            for key in ("force", "cop"):
                what = f"/reference/grf/{side}/{key}"
                if key not in group:
                    raise MotionError(f"/reference/grf/{side} lacks the dataset '{key}'")
                a = _float_array(group[key], what)
                if a.shape != (T, 3):
                    raise MotionError(f"{what} must have shape (T, 3) = {(T, 3)}, got {a.shape}")
                _no_inf(a, what)
                arrays[key] = _readonly(a)
            out[side] = MappingProxyType(arrays)
        return MappingProxyType(out)

    @staticmethod
    def _check_ground(ground) -> tuple[np.ndarray, float]:
        try:
            normal, offset = ground
        except (TypeError, ValueError):
            raise MotionError("/reference/ground must be (normal, offset)") from None
        n = _float_array(normal, "/reference/ground normal")
        if n.shape != (3,) or not np.all(np.isfinite(n)) or abs(np.linalg.norm(n) - 1) > 1e-6:
            raise MotionError(f"/reference/ground normal must be a finite unit 3-vector, got {n.tolist()!r}")
        try:
            d = float(offset)
        except (TypeError, ValueError):
            raise MotionError(f"/reference/ground offset must be a finite number, got {offset!r}") from None
        if not math.isfinite(d):
            raise MotionError(f"/reference/ground offset must be a finite number, got {d!r}")
        return _readonly(n / np.linalg.norm(n)), d

    # -- access ----------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def t(self) -> np.ndarray:
        """Frame times in seconds: frame k at k / fps."""
        return np.arange(self.n_frames) / self.fps

    @property
    def present(self) -> np.ndarray:
        """(T, J) bool: the point is observed."""
        return ~np.isnan(self.positions[:, :, 0])

    def joint(self, name: str) -> np.ndarray:
        """(T, 3) positions of one joint; all NaN if the file lacks it."""
        if name not in JOINT_NAMES:
            raise KeyError(f"unknown joint name {name!r} (the vocabulary is {', '.join(JOINT_NAMES)})")
        if name not in self.names:
            return np.full((self.n_frames, 3), np.nan)
        return self.positions[:, self.names.index(name)].copy()


# -- reading -------------------------------------------------------------------------------
def _text(value: Any) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _text(value[()])
    return value if isinstance(value, str) else str(value)


def _dataset(f: h5py.File, path: str, required: bool = True):
    if path not in f:
        if required:
            raise MotionError(f"missing dataset /{path}")
        return None
    obj = f[path]
    if not isinstance(obj, h5py.Dataset):
        raise MotionError(f"/{path} must be a dataset, found a group")
    return obj


def _numeric(ds: h5py.Dataset, what: str) -> np.ndarray:
    if ds.dtype.kind not in "fiub":
        raise MotionError(f"{what} must be numeric, got dtype {ds.dtype}")
    return np.asarray(ds[()], dtype=np.float64)


def _names(ds: h5py.Dataset) -> tuple[str, ...]:
    if ds.dtype.kind not in "OSU" or ds.ndim != 1:
        raise MotionError(f"/joints/names must be a 1-D array of strings, got dtype {ds.dtype} shape {ds.shape}")
    return tuple(_text(v) if isinstance(v, (bytes, np.bytes_)) else str(v) for v in ds[()])


def _version(f: h5py.File) -> None:
    if "version" not in f.attrs:
        raise MotionError("missing root attribute 'version'")
    v = f.attrs["version"]
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v[()]
    ok = isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
    if not ok and isinstance(v, (float, np.floating)) and float(v).is_integer():
        ok, v = True, int(v)
    if not ok or int(v) != VERSION:
        raise MotionError(f"unsupported version {_text(v) if not ok else int(v)!r} (this reader supports version {VERSION})")


def _subject(f: h5py.File) -> Subject:
    if "subject" not in f:
        return Subject.default()
    attrs = f["subject"].attrs
    defaulted = []
    values = {}
    for key, default in (("mass_kg", DEFAULT_MASS_KG), ("height_m", DEFAULT_HEIGHT_M)):
        if key in attrs:
            v = attrs[key]
            values[key] = v[()] if isinstance(v, np.ndarray) and v.shape == () else v
            if isinstance(values[key], np.ndarray):
                raise MotionError(f"/subject {key} must be a number, got an array of shape {values[key].shape}")
        else:
            values[key] = default
            defaulted.append(key)
    if "sex" in attrs:
        sex = _text(attrs["sex"]).strip().lower()
    else:
        sex = DEFAULT_SEX
        defaulted.append("sex")
    return Subject(values["mass_kg"], values["height_m"], sex, True, tuple(defaulted))


def _reference(f: h5py.File) -> dict[str, Any]:
    out: dict[str, Any] = {"reference_attrs": {}}
    if "reference" not in f:
        return out
    ref = f["reference"]
    if not isinstance(ref, h5py.Group):
        raise MotionError("/reference must be a group")
    out["reference_attrs"] = {k: (v[()] if isinstance(v, np.ndarray) and v.shape == () else v)
                              for k, v in ref.attrs.items()}
    if "grf" in ref:
        grf = ref["grf"]
        if not isinstance(grf, h5py.Group):
            raise MotionError("/reference/grf must be a group")
        sides: dict[str, dict[str, np.ndarray]] = {}
        for side in grf:
            group = grf[side]
            if not isinstance(group, h5py.Group):
                raise MotionError(f"/reference/grf/{side} must be a group with 'force' and 'cop'")
            sides[side] = {}
            for key in group:
                ds = group[key]
                if not isinstance(ds, h5py.Dataset):
                    raise MotionError(f"/reference/grf/{side}/{key} must be a dataset")
                sides[side][key] = _numeric(ds, f"/reference/grf/{side}/{key}")
        out["reference_grf"] = sides
    if "ground" in ref:
        attrs = ref["ground"].attrs
        for key in ("normal", "offset"):
            if key not in attrs:
                raise MotionError(f"/reference/ground lacks the attribute '{key}'")
        out["reference_ground"] = (attrs["normal"], attrs["offset"])
    if "joints" in ref:
        ds = _dataset(f, "reference/joints/positions", required=False)
        if ds is None:
            raise MotionError("/reference/joints lacks the dataset 'positions'")
        out["reference_positions"] = _numeric(ds, "/reference/joints/positions")
    return out


def read_motion(path: str | os.PathLike[str]) -> Motion:
    """Read and validate a motion file; any problem raises :class:`MotionFileError`."""
    path = Path(path)
    if not path.exists():
        raise MotionFileError(path, "no such file")
    if path.is_dir():
        raise MotionFileError(path, "is a directory, not a motion file")
    if not h5py.is_hdf5(path):
        raise MotionFileError(path, "not an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            if "format" not in f.attrs:
                raise MotionError("not a motion file: no root attribute 'format'")
            fmt = _text(f.attrs["format"])
            if fmt != FORMAT:
                raise MotionError(f"not a motion file: format is {fmt!r}, expected {FORMAT!r}")
            _version(f)
            if "fps" not in f.attrs:
                raise MotionError("missing root attribute 'fps'")
            fps = f.attrs["fps"]
            positions_ds = _dataset(f, "joints/positions")
            names_ds = _dataset(f, "joints/names")
            positions = _numeric(positions_ds, "/joints/positions")
            names = _names(names_ds)
            confidence_ds = _dataset(f, "joints/confidence", required=False)
            confidence = None if confidence_ds is None else _numeric(confidence_ds, "/joints/confidence")
            return Motion(
                fps=fps[()] if isinstance(fps, np.ndarray) and fps.shape == () else fps,
                up=f.attrs.get("up", DEFAULT_UP),
                source=_text(f.attrs.get("source", "")),
                names=names,
                positions=positions,
                confidence=confidence,
                subject=_subject(f),
                **_reference(f),
            )
    except MotionFileError:
        raise
    except MotionError as exc:
        raise MotionFileError(path, exc.problem) from None
    except (OSError, KeyError, TypeError) as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MotionFileError(path, f"cannot read: {detail}") from None


# -- writing -------------------------------------------------------------------------------
def write_motion(path: str | os.PathLike[str], motion: Motion) -> None:
    """Write ``motion`` atomically in the FORMATS.md layout. ``/joints/confidence`` is
    written only where it says more than "1 where present"; ``/subject`` only when the
    subject came from a file or was given (``from_file``), without defaulted attributes."""
    if not isinstance(motion, Motion):
        raise TypeError("write_motion needs a Motion")
    strings = h5py.string_dtype()
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["version"] = np.int64(VERSION)
        f.attrs["fps"] = np.float64(motion.fps)
        f.attrs["up"] = np.asarray(motion.up, dtype=np.float64)
        f.attrs["source"] = motion.source
        f["joints/positions"] = motion.positions
        f["joints/names"] = np.array(motion.names, dtype=strings)
        if not np.array_equal(motion.confidence, motion.present.astype(np.float64)):
            f["joints/confidence"] = motion.confidence
        s = motion.subject
        if s.from_file:
            g = f.create_group("subject")
            for key in ("mass_kg", "height_m", "sex"):
                if key not in s.defaulted:
                    g.attrs[key] = getattr(s, key)
        has_reference = (motion.reference_grf is not None or motion.reference_ground is not None
                         or motion.reference_positions is not None or motion.reference_attrs)
        if has_reference:
            ref = f.create_group("reference")
            for key, value in motion.reference_attrs.items():
                ref.attrs[key] = value
            if motion.reference_grf is not None:
                for side, arrays in motion.reference_grf.items():
                    for key, a in arrays.items():
                        ref[f"grf/{side}/{key}"] = a
            if motion.reference_ground is not None:
                g = ref.create_group("ground")
                g.attrs["normal"] = motion.reference_ground[0]
                g.attrs["offset"] = np.float64(motion.reference_ground[1])
            if motion.reference_positions is not None:
                ref["joints/positions"] = motion.reference_positions


# -- CLI -----------------------------------------------------------------------------------
def describe(motion: Motion) -> str:
    s = motion.subject
    subject = (f"{s.mass_kg:g} kg, {s.height_m:g} m, {s.sex}"
               + (f" (defaults: {', '.join(s.defaulted)})" if s.defaulted else ""))
    refs = [name for name, value in (("grf", motion.reference_grf), ("ground", motion.reference_ground),
                                     ("clean positions", motion.reference_positions)) if value is not None]
    usable = int(motion.present.any(axis=1).sum())
    return (f"{motion.n_frames} frames at {motion.fps:g} Hz ({(motion.n_frames - 1) / motion.fps:.3f} s, "
            f"{usable} usable), {len(motion.names)} joints; subject {subject}; "
            f"reference: {', '.join(refs) if refs else 'none'}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.motion", description="Check and summarise motion files.")
    parser.add_argument("files", nargs="+", help="motion files (HDF5, FORMATS.md)")
    args = parser.parse_args(argv)
    status = 0
    for name in args.files:
        try:
            print(f"{name}: {describe(read_motion(name))}")
        except MotionFileError as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = BAD_INPUT
    return status


if __name__ == "__main__":
    raise SystemExit(main())
