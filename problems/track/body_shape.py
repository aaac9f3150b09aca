"""The 3D body of the image likelihood and the renderer (thesis 3.4.1): body parts as
tapered elliptical cylinders between joints, and their projections as convex polygons.

Sizes (metres) come from the anthropometry (:mod:`dynamics.anthropometry`, de Leva's
tables) for a body height: a uniform elliptical cylinder with semi-axes a, b has the
longitudinal radius of gyration k with k^2 = (a^2 + b^2) / 4, so each part's mean
cross-section follows from the tabulated k (% of the tabulated segment length x height)
and an aspect ratio a / b (1 for the limbs and head, 1.6 for the trunk, 1.3 for the feet).
The taper (hand set, documented in :data:`PART_SPECS`) makes the proximal semi-axes
(1 + taper) and the distal ones (1 - taper) times the mean. E.g. a 1.75 m male gets a
mean thigh radius of 8.9 cm (11.2 cm at the hip, 6.7 cm at the knee), a head radius of
9.0 cm, trunk semi-axes 17.4 x 10.9 cm (``BodyShape(JOINT_NAMES, 1.75).parts``).

Cross-section axes: ``a`` lies along the body's lateral direction (left hip minus right
hip, else left minus right shoulder), made orthogonal to the part's axis; ``b`` completes
the frame. A part is used when one of its proximal and one of its distal joints (each
listed in order of preference) are among the given joint names. The feet run from heel
to toe (else ankle to toe or mtp) with their axis lifted by b towards the ankle, so the
cylinder stands on the sole.

Two projections:
* :meth:`BodyShape.polygons` (the renderer): the convex hull of both end ellipses, each
  sampled at ``samples`` points and projected with the full camera (distortion
  included); exact for a convex solid up to the sampling.
* :meth:`BodyShape.quads` (the likelihood, vectorised over particles): the convex
  quadrilateral q_k +- w_k n (k = 0, 1), q_k the projected end centres, n the image normal
  of the projected axis, w_k the projected half-width of end k seen from the camera (the
  ellipse's extent perpendicular to both axis and viewing ray). It omits the end caps,
  so a limb pointing at the camera looks shorter than in :meth:`polygons`, and it puts
  the half-widths along the image normal where perspective moves the true silhouette
  points by up to ~1 px at 4 m (``tests/track/test_track_body_shape.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from dynamics.anthropometry import MASS_DISTRIBUTION, SEGMENT_LENGTHS, parse_sex
from problems.track.camera import Camera


@dataclass(frozen=True)
class PartSpec:
    """A part between two joints (each given as alternatives in order of preference);
    anthropometry segment; taper; aspect a/b; appearance group; ``lift``: a joint towards
    which the axis is moved by the semi-axis b (the foot: its axis heel-toe lies on the
    sole, the cylinder sits on it, on the side of the ankle)."""

    name: str
    proximal: tuple[str, ...]
    distal: tuple[str, ...]
    segment: str
    taper: float
    aspect: float
    group: str
    lift: str | None = None


PART_SPECS: tuple[PartSpec, ...] = (
    PartSpec("torso", ("pelvis",), ("neck", "lumbar"), "trunk", 0.0, 1.6, "torso"),
    PartSpec("head", ("neck",), ("head",), "head", 0.0, 1.0, "head"),
    PartSpec("l_upper_arm", ("l_shoulder",), ("l_elbow",), "upper_arm", 0.15, 1.0, "arms"),
    PartSpec("r_upper_arm", ("r_shoulder",), ("r_elbow",), "upper_arm", 0.15, 1.0, "arms"),
    PartSpec("l_forearm", ("l_elbow",), ("l_wrist",), "forearm", 0.2, 1.0, "arms"),
    PartSpec("r_forearm", ("r_elbow",), ("r_wrist",), "forearm", 0.2, 1.0, "arms"),
    PartSpec("l_thigh", ("l_hip",), ("l_knee",), "thigh", 0.25, 1.0, "legs"),
    PartSpec("r_thigh", ("r_hip",), ("r_knee",), "thigh", 0.25, 1.0, "legs"),
    PartSpec("l_shank", ("l_knee",), ("l_ankle",), "shank", 0.25, 1.0, "legs"),
    PartSpec("r_shank", ("r_knee",), ("r_ankle",), "shank", 0.25, 1.0, "legs"),
    PartSpec("l_foot", ("l_heel", "l_ankle"), ("l_toe", "l_mtp"), "foot", 0.0, 1.3, "feet", lift="l_ankle"),
    PartSpec("r_foot", ("r_heel", "r_ankle"), ("r_toe", "r_mtp"), "foot", 0.0, 1.3, "feet", lift="r_ankle"),
)
"""The parts, proximal to distal; groups share an appearance model (feet, legs, torso,
head as in the thesis, plus arms)."""


@dataclass(frozen=True)
class Part:
    """A part of a body: joint indices, semi-axes (a, b) m at both ends, group."""

    name: str
    proximal: int
    distal: int
    semi_axes: np.ndarray  # (2 ends, 2 axes)
    group: str
    lift: int | None = None


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


class BodyShape:
    """The tapered elliptical cylinders of a body of ``height_m`` for joints ``names``."""

    def __init__(self, names: Sequence[str], height_m: float = 1.75, sex: str = "male"):
        if not (np.isfinite(height_m) and height_m > 0):
            raise ValueError(f"height_m must be a positive finite number, got {height_m!r}")
        self.names = tuple(names)
        self.height_m = float(height_m)
        sex_ = parse_sex(sex)
        index = {n: i for i, n in enumerate(self.names)}
        parts = []
        for spec in PART_SPECS:
            proximal = next((d for d in spec.proximal if d in index), None)
            distal = next((d for d in spec.distal if d in index), None)
            if proximal is None or distal is None:
                continue
            length = SEGMENT_LENGTHS[spec.segment].percent(sex_) / 100 * height_m
            k = MASS_DISTRIBUTION[sex_][spec.segment].radii_of_gyration.longitudinal / 100 * length
            b = 2 * k / np.sqrt(1 + spec.aspect ** 2)
            mean = np.array([spec.aspect * b, b])
            semi = np.stack([(1 + spec.taper) * mean, (1 - spec.taper) * mean])
            lift = index[spec.lift] if spec.lift in index and spec.lift != proximal else None
            parts.append(Part(spec.name, index[proximal], index[distal], semi, spec.group, lift))
        if not parts:
            raise ValueError(f"no body part can be built from the joints {list(self.names)}")
        self.parts = tuple(parts)
        self.groups = tuple(dict.fromkeys(p.group for p in self.parts))
        self._lateral = next(((index[l], index[r]) for l, r in (("l_hip", "r_hip"), ("l_shoulder", "r_shoulder"))
                              if l in index and r in index), None)

    @property
    def part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parts)

    def _joints(self, joints: np.ndarray, names: Sequence[str]) -> np.ndarray:
        joints = np.asarray(joints, dtype=np.float64)
        if tuple(names) != self.names:
            idx = [list(names).index(n) for n in self.names]
            joints = joints[..., idx, :]
        return joints

    def frames(self, joints: np.ndarray, names: Sequence[str]):
        """Axis ends c0, c1 (..., P, 3) and cross-section directions u (lateral), v
        (..., P, 3) for joints (..., J, 3) m."""
        X = self._joints(joints, names)
        c0 = X[..., [p.proximal for p in self.parts], :]
        c1 = X[..., [p.distal for p in self.parts], :]
        e = _unit(c1 - c0)
        lifted = [i for i, p in enumerate(self.parts) if p.lift is not None]
        if lifted:
            towards = X[..., [self.parts[i].lift for i in lifted], :] - c0[..., lifted, :]
            towards = _unit(towards - np.sum(towards * e[..., lifted, :], axis=-1, keepdims=True) * e[..., lifted, :])
            b = self.semi_axes()[lifted, :, 1]  # (L, 2 ends)
            c0[..., lifted, :] += b[:, 0, None] * towards
            c1[..., lifted, :] += b[:, 1, None] * towards
        if self._lateral is not None:
            lat = X[..., self._lateral[0], :] - X[..., self._lateral[1], :]
        else:
            lat = np.broadcast_to(np.array([0.0, 1.0, 0.0]), X[..., 0, :].shape)
        lat = np.broadcast_to(lat[..., None, :], e.shape)
        u = lat - np.sum(lat * e, axis=-1, keepdims=True) * e
        # fallback where the lateral direction is parallel to the axis
        spare = np.cross(e, np.array([0.0, 0.0, 1.0]))
        spare = np.where(np.linalg.norm(spare, axis=-1, keepdims=True) > 1e-6, spare,
                         np.cross(e, np.array([1.0, 0.0, 0.0])))
        u = _unit(np.where(np.linalg.norm(u, axis=-1, keepdims=True) > 1e-6, u, spare))
        v = np.cross(e, u)
        return c0, c1, u, v

    def semi_axes(self) -> np.ndarray:
        """(P, 2 ends, 2 axes) semi-axes a (lateral), b in m."""
        return np.stack([p.semi_axes for p in self.parts])

    def surface_points(self, joints: np.ndarray, names: Sequence[str], samples: int = 16) -> np.ndarray:
        """Points on both end ellipses (..., P, 2 * samples, 3) m."""
        c0, c1, u, v = self.frames(joints, names)
        s = self.semi_axes()
        th = np.linspace(0, 2 * np.pi, samples, endpoint=False)
        cos, sin = np.cos(th)[:, None], np.sin(th)[:, None]
        rings = []
        for k, c in enumerate((c0, c1)):
            a, b = s[:, k, 0, None, None], s[:, k, 1, None, None]
            rings.append(c[..., None, :] + a * cos * u[..., None, :] + b * sin * v[..., None, :])
        return np.concatenate(rings, axis=-2)

    def polygons(self, camera: Camera, joints: np.ndarray,
                 names: Sequence[str], samples: int = 24) -> list[tuple[str, np.ndarray, float]]:
        """For one pose (J, 3): [(part name, convex polygon (V, 2) px, depth m of the part's
        centre)] for the parts fully in front of the camera, farthest first (painter's order)."""
        pts = self.surface_points(joints, names, samples)
        uv = camera.project(pts)
        depth = camera.depth(pts).mean(axis=-1)
        out = []
        for i, part in enumerate(self.parts):
            if not np.all(np.isfinite(uv[i])):
                continue
            hull = cv2.convexHull(uv[i].astype(np.float32)).reshape(-1, 2).astype(np.float64)
            out.append((part.name, hull, float(depth[i])))
        out.sort(key=lambda item: -item[2])
        return out

    def quads(self, camera: Camera, joints: np.ndarray, names: Sequence[str]):
        """Vectorised projected quadrilaterals of all parts of all poses (..., J, 3):
        projected end centres q (..., P, 2, 2) px, half-widths w (..., P, 2) px and end
        depths z (..., P, 2) m. NaN where an end is behind the camera."""
        c0, c1, u, v = self.frames(joints, names)
        s = self.semi_axes()
        centres = np.stack([c0, c1], axis=-2)  # (..., P, 2, 3)
        mid = 0.5 * (c0 + c1)
        e = _unit(c1 - c0)
        view = _unit(mid - camera.center)
        n3 = np.cross(e, view)
        n3 = _unit(np.where(np.linalg.norm(n3, axis=-1, keepdims=True) > 1e-9, n3, u))
        h = np.sqrt((s[..., 0] * np.sum(u * n3, axis=-1)[..., None]) ** 2
                    + (s[..., 1] * np.sum(v * n3, axis=-1)[..., None]) ** 2)  # (..., P, 2)
        q = camera.project(centres)
        edge = camera.project(centres + h[..., None] * n3[..., None, :])
        w = np.linalg.norm(edge - q, axis=-1)
        return q, w, camera.depth(centres)

    def expected_areas(self, camera: Camera, joints: np.ndarray, names: Sequence[str]) -> np.ndarray:
        """Image areas (..., P) px^2 of the quadrilaterals: |q1 - q0| (w0 + w1)."""
        q, w, _ = self.quads(camera, joints, names)
        return np.linalg.norm(q[..., 1, :] - q[..., 0, :], axis=-1) * (w[..., 0] + w[..., 1])
