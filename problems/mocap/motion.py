"""The motion of FORMATS.md version 1 in memory: :class:`Motion`, :class:`Subject`, the
joint-name vocabulary :data:`JOINT_NAMES` and the errors a bad motion raises.

A :class:`Motion` holds 3D joint centres ``positions`` (T, J, 3) in metres (NaN where
missing) with their ``names`` from :data:`JOINT_NAMES`, a (T, J) ``confidence``, the frame
rate ``fps`` (Hz), the nominal unit ``up`` direction and free-text ``source``, the
:class:`Subject` and the optional references (measured ground reaction forces, the true
ground plane, clean positions when ``positions`` is a corrupted copy). It validates
itself when built; :mod:`problems.mocap.motion_file` reads and writes it.

Subject defaults when ``/subject`` or one of its attributes is absent:
:data:`DEFAULT_MASS_KG` = 70 kg, :data:`DEFAULT_HEIGHT_M` = 1.75 m,
:data:`DEFAULT_SEX` = "male" (typical adult values, and de Leva's male table).
``Subject.from_file`` says whether ``/subject`` exists, ``Subject.defaulted`` which
attributes took their default.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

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
    attributes of ``/reference`` (e.g. ``belt_speed_mps``), kept for writing back;
    ``root_relative``: the positions are relative to the pelvis (no global translation, as
    many video trackers give; FORMATS.md root attribute, absent = false).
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
    root_relative: bool = False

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
        if not isinstance(self.root_relative, (bool, np.bool_)):
            raise MotionError(f"root_relative must be a boolean, got {self.root_relative!r}")
        put("root_relative", bool(self.root_relative))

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
