"""Force plates -> ``/reference/grf`` (FORMATS.md): force and centre of pressure per foot,
resampled to the motion's frame times.

Input is a list of :class:`Plate` s, each a force (n, 3) N and centre of pressure (n, 3) m
at sample times (n,) s, already in the motion's world axes (+z up). Two kinds:

* OpenSim ``.mot`` force sets (``kind="set"``): OpenSim applies each set to one body for
  the whole trial (its ExternalLoads ``.xml`` says which). **Foot rule**: a set whose name
  starts with ``r_``/``l_``/``right``/``left`` (or ends with ``_r``/``_l``) goes to that
  foot; otherwise to the foot whose reference point (mean of its heel, ankle and mtp
  joint centres, those present) is horizontally nearest the set's COP in most frames where
  the set carries more than :data:`LOADED_N` vertically. ``sides`` overrides both. The
  force is kept as recorded in every frame (also below the threshold).
* C3D force platforms (``kind="plate"``): any foot may step on a plate, and an unloaded
  plate reads an offset (walking2: -14 N and -20 N). The offset, the median of the samples
  with |Fz| < :data:`PLATE_CONTACT_N`, is removed; a *contact* is a run of frames with
  Fz > :data:`PLATE_CONTACT_N`. **Foot rule**: each contact goes to the foot whose
  reference point is horizontally nearest the COP, median over the contact. Outside its
  contacts a plate contributes nothing. (The COP is ezc3d's, from the uncorrected
  moments; at hundreds of newtons the offsets move it by millimetres.)

Per foot the force is the sum of its plates and the COP their vertical-force-weighted mean
(exact for the vertical force's moment); the COP is NaN where the foot's vertical force is
below :data:`LOADED_N` (as in the shared files). Resampling is linear interpolation at the
frame times (NaN outside the plates' time range), as the shared data README does.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from problems.mocap.formats.common import FormatError

LOADED_N = 20.0
"""Vertical force (N) above which a foot counts as loaded (its COP is defined)."""
PLATE_CONTACT_N = 50.0
"""Vertical plate force (N) that marks a contact on a C3D plate (above the unloaded offsets)."""
FOOT_POINTS = MappingProxyType({"left": ("l_heel", "l_ankle", "l_mtp"), "right": ("r_heel", "r_ankle", "r_mtp")})


@dataclass(frozen=True, eq=False)
class Plate:
    """One force source in world axes (+z up): ``force`` (n, 3) N, ``cop`` (n, 3) m at
    ``time`` (n,) s; ``kind`` "set" (OpenSim force set) or "plate" (C3D platform)."""

    name: str
    time: np.ndarray
    force: np.ndarray
    cop: np.ndarray
    kind: str


def resample(time: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``values`` (n, k) sampled at ``time`` at the times ``at``
    (m,); NaN outside [time[0], time[-1]] (1e-9 s slack)."""
    out = np.stack([np.interp(at, time, values[:, j]) for j in range(values.shape[1])], axis=1)
    outside = (at < time[0] - 1e-9) | (at > time[-1] + 1e-9)
    out[outside] = np.nan
    return out


def foot_points(names: tuple[str, ...], positions: np.ndarray) -> dict[str, np.ndarray]:
    """(T, 3) reference point of each foot that has any of heel, ankle, mtp: their mean."""
    out = {}
    for side, joints in FOOT_POINTS.items():
        idx = [names.index(j) for j in joints if j in names]
        if idx:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN frames give NaN
                out[side] = np.nanmean(positions[:, idx], axis=1) if len(idx) > 1 else positions[:, idx[0]]
    return out


def _named_side(name: str) -> str | None:
    n = name.lower()
    if re.match(r"^(r|right)[_.]", n) or n.startswith("right") or re.search(r"[_.](r|right)$", n):
        return "right"
    if re.match(r"^(l|left)[_.]", n) or n.startswith("left") or re.search(r"[_.](l|left)$", n):
        return "left"
    return None


def _nearest(cop: np.ndarray, feet: Mapping[str, np.ndarray]) -> np.ndarray:
    """(n,) index into sorted(feet) of the horizontally nearest foot, -1 where unknown."""
    sides = sorted(feet)
    d = np.stack([np.linalg.norm(cop[:, :2] - feet[s][:, :2], axis=1) for s in sides], axis=1)
    ok = np.all(np.isfinite(d), axis=1)
    out = np.full(len(cop), -1)
    out[ok] = np.argmin(d[ok], axis=1)
    return out


def to_feet(plates: list[Plate], frame_times: np.ndarray, feet: Mapping[str, np.ndarray],
            sides: Mapping[str, str] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """``/reference/grf`` arrays {"left"/"right": {"force", "cop"}} (T, 3) at the frame
    times, by the foot rules of the module docstring. ``feet`` are the foot reference
    points (T, 3) at the frame times (:func:`foot_points`); ``sides`` maps set names to
    "left"/"right". Raises :class:`FormatError` when a plate cannot be given a foot."""
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {"left": [], "right": []}
    order = sorted(feet)
    for plate in plates:
        F = resample(plate.time, plate.force, frame_times)
        C = resample(plate.time, plate.cop, frame_times)
        if plate.kind == "plate":
            unloaded = np.abs(plate.force[:, 2]) < PLATE_CONTACT_N
            if unloaded.any():
                F = F - np.median(plate.force[unloaded], axis=0)
            contact = F[:, 2] > PLATE_CONTACT_N
            edges = np.flatnonzero(np.diff(np.concatenate([[0], contact.astype(int), [0]])))
            for start, stop in zip(edges[::2], edges[1::2]):
                w = slice(start, stop)
                pick = _nearest(C[w], {s: feet[s][w] for s in order}) if order else np.array([], int)
                pick = pick[pick >= 0]
                if not len(pick):
                    raise FormatError(None, f"plate {plate.name}: no foot position during its contact at frames "
                                            f"{start}-{stop - 1}, so it cannot be given to a foot")
                mask = np.zeros((len(frame_times), 1))
                mask[w] = 1.0
                parts[order[int(np.bincount(pick).argmax())]].append((F * mask, np.where(mask > 0, C, 0.0)))
            continue
        side = (sides or {}).get(plate.name) or _named_side(plate.name)
        if side is None:
            loaded = np.isfinite(F[:, 2]) & (F[:, 2] > LOADED_N)
            pick = _nearest(C[loaded], {s: feet[s][loaded] for s in order}) if order else np.array([], int)
            pick = pick[pick >= 0]
            if not len(pick):
                raise FormatError(None, f"force set {plate.name}: no foot joints to give it to "
                                        "(name the foot with --grf-side NAME=left|right)")
            side = order[int(np.bincount(pick).argmax())]
        if side not in parts:
            raise FormatError(None, f"force set {plate.name}: side must be left or right, got {side!r}")
        if parts[side]:
            raise FormatError(None, f"two force sets go to the {side} foot; name them with --grf-side NAME=left|right")
        parts[side].append((F, C))
    out = {}
    for side, contributions in parts.items():
        if not contributions:
            continue
        if len(contributions) == 1:
            f, cop = contributions[0][0], contributions[0][1].copy()
        else:
            f = sum(F for F, _ in contributions)
            with np.errstate(invalid="ignore", divide="ignore"):
                cop = sum(F[:, 2:3] * C for F, C in contributions) / f[:, 2:3]
        cop[~(f[:, 2] > LOADED_N)] = np.nan
        out[side] = {"force": f, "cop": cop}
    return out
