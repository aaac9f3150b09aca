"""BVH (Biovision hierarchy) files: reader with forward kinematics, and a writer of joint
centres that Blender imports.

Reading. The HIERARCHY gives joints with an ``OFFSET`` (from the parent, in the parent's
frame) and ``CHANNELS``; MOTION gives ``Frames``, ``Frame Time`` and one row of channel
values per frame. A joint's frame is ``parent @ T(p) @ R``: ``p`` is its OFFSET, or its
position channels where it has them (they *replace* the offset, as Blender's importer and
the CMU conversions use them), ``R`` the product of its rotation channels in the order
listed (``Zrotation Yrotation Xrotation`` -> Rz Ry Rx, degrees). A joint centre is the
origin of its frame; an ``End Site`` is the point OFFSET in its joint's frame. Line
endings may be mixed (the CMU conversions are).

Names -> FORMATS.md vocabulary (:data:`NAME_MAP`, case-insensitive, a ``prefix:`` such
as Mixamo's ``mixamorig:`` stripped): the CMU / MotionBuilder names ``LeftUpLeg`` (hip),
``LeftLeg`` (knee), ``LeftFoot`` (ankle), ``LeftToeBase`` (mtp; its end site is the toe
tip), ``LeftArm`` (shoulder), ``LeftForeArm`` (elbow), ``LeftHand`` (wrist), ``Spine``
(lumbar), ``Neck`` (neck), ``Head``'s end site (head; in the CMU skeleton it lies below
the top of the head), and the right side alike. ``pelvis`` is the midpoint of the hips.

Writing (:func:`write_bvh`): a tree over the vocabulary joints present (pelvis root;
hips, knees, ankles, mtp, toes; lumbar, neck, head; shoulders, elbows, wrists; heels from
the ankles), Y up, metres. Every joint has three position channels holding its exact
offset from its parent in that frame (rotations are zero), so reading the file back gives
the joint centres to the printed precision (1e-12 m) even though measured segment
lengths vary; OFFSET is the median offset (the rest pose Blender shows).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from problems.common.atomic import atomic_path
from problems.mocap.formats.common import FormatError
from problems.mocap.motion import JOINT_NAMES

NAME_MAP = MappingProxyType({
    "leftupleg": "l_hip", "rightupleg": "r_hip", "leftleg": "l_knee", "rightleg": "r_knee",
    "leftfoot": "l_ankle", "rightfoot": "r_ankle", "lefttoebase": "l_mtp", "righttoebase": "r_mtp",
    "lefttoebase/end": "l_toe", "righttoebase/end": "r_toe", "leftarm": "l_shoulder", "rightarm": "r_shoulder",
    "leftforearm": "l_elbow", "rightforearm": "r_elbow", "lefthand": "l_wrist", "righthand": "r_wrist",
    "spine": "lumbar", "neck": "neck", "head/end": "head",
})
"""BVH joint name (lower case; ``NAME/end`` = that joint's end site) -> vocabulary name."""

_ROT = MappingProxyType({"xrotation": 0, "yrotation": 1, "zrotation": 2})
_POS = MappingProxyType({"xposition": 0, "yposition": 1, "zposition": 2})

WRITE_TREE = (
    ("pelvis", None), ("l_hip", "pelvis"), ("l_knee", "l_hip"), ("l_ankle", "l_knee"), ("l_heel", "l_ankle"),
    ("l_mtp", "l_ankle"), ("l_toe", "l_mtp"), ("r_hip", "pelvis"), ("r_knee", "r_hip"), ("r_ankle", "r_knee"),
    ("r_heel", "r_ankle"), ("r_mtp", "r_ankle"), ("r_toe", "r_mtp"), ("lumbar", "pelvis"), ("neck", "lumbar"),
    ("head", "neck"), ("l_shoulder", "neck"), ("l_elbow", "l_shoulder"), ("l_wrist", "l_elbow"),
    ("r_shoulder", "neck"), ("r_elbow", "r_shoulder"), ("r_wrist", "r_elbow"),
)
"""(joint, parent) of the written skeleton; a missing parent is replaced by its nearest present ancestor."""


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Forward kinematics result: ``names`` of the joints and end sites (an end site is
    ``JOINT/end``) and their ``positions`` (T, N, 3) in the file's units and axes, at
    ``1 / frame_time`` Hz."""

    names: tuple[str, ...]
    positions: np.ndarray
    frame_time: float


def _rotation(axis: int, degrees: np.ndarray) -> np.ndarray:
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def read_bvh(path: str | os.PathLike[str]) -> Skeleton:
    """Parse a BVH file and run forward kinematics on every frame (see the module docstring)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise FormatError(path, f"cannot read: {exc.strerror or exc}") from None
    parts = re.split(r"^\s*MOTION\s*$", text, maxsplit=1, flags=re.M)
    if not text.lstrip().startswith("HIERARCHY") or len(parts) != 2:
        raise FormatError(path, "not a BVH file (needs HIERARCHY and MOTION sections)")
    head, motion = parts
    tokens = head.split()[1:]
    joints: list[dict] = []  # name, parent index, offset, channels (list of (kind, axis))
    stack: list[int] = []
    i, n_channels = 0, 0
    try:
        while i < len(tokens):
            tok = tokens[i]
            if tok in ("ROOT", "JOINT"):
                joints.append({"name": tokens[i + 1], "parent": stack[-1] if stack else -1, "end": False,
                               "offset": np.zeros(3), "channels": []})
                i += 2
            elif tok == "End":
                parent = stack[-1]
                joints.append({"name": joints[parent]["name"] + "/end", "parent": parent, "end": True,
                               "offset": np.zeros(3), "channels": []})
                i += 2
            elif tok == "{":
                stack.append(len(joints) - 1)
                i += 1
            elif tok == "}":
                stack.pop()
                i += 1
            elif tok == "OFFSET":
                joints[stack[-1]]["offset"] = np.array([float(v) for v in tokens[i + 1:i + 4]])
                i += 4
            elif tok == "CHANNELS":
                k = int(tokens[i + 1])
                names = [t.lower() for t in tokens[i + 2:i + 2 + k]]
                if any(nm not in _ROT and nm not in _POS for nm in names):
                    raise FormatError(path, f"unknown channel in {' '.join(tokens[i + 2:i + 2 + k])}")
                joints[stack[-1]]["channels"] = [("r", _ROT[nm]) if nm in _ROT else ("p", _POS[nm]) for nm in names]
                joints[stack[-1]]["first"] = n_channels
                n_channels += k
                i += 2 + k
            else:
                raise FormatError(path, f"unexpected word {tok!r} in HIERARCHY")
    except (IndexError, ValueError):
        raise FormatError(path, "malformed HIERARCHY") from None
    if not joints or stack:
        raise FormatError(path, "malformed HIERARCHY (unbalanced braces or no joint)")
    lines = [ln for ln in motion.splitlines() if ln.strip()]
    try:
        n_frames = int(lines[0].split(":")[1])
        frame_time = float(lines[1].split(":")[1])
        values = np.array([[float(v) for v in ln.split()] for ln in lines[2:]])
    except (IndexError, ValueError):
        raise FormatError(path, "malformed MOTION section (Frames:, Frame Time:, rows of numbers)") from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise FormatError(path, f"Frame Time must be positive, got {frame_time!r}")
    if n_frames < 1 or values.shape != (n_frames, n_channels):
        raise FormatError(path, f"MOTION has {values.shape[0]} rows of {values.shape[1] if values.ndim == 2 else 0} "
                                f"values; the header says {n_frames} frames of {n_channels} channels")
    if not np.all(np.isfinite(values)):
        raise FormatError(path, "non-finite channel values")
    T = n_frames
    frames = np.zeros((len(joints), T, 4, 4))
    for j, joint in enumerate(joints):
        local = np.tile(np.eye(4), (T, 1, 1))
        translation = np.tile(joint["offset"], (T, 1))
        rotation = np.tile(np.eye(3), (T, 1, 1))
        positioned = False
        for c, (kind, axis) in enumerate(joint["channels"]):
            column = values[:, joint["first"] + c]
            if kind == "p":
                if not positioned:
                    translation = np.zeros((T, 3))
                    positioned = True
                translation[:, axis] = column
            else:
                rotation = rotation @ _rotation(axis, column)
        local[:, :3, :3] = rotation
        local[:, :3, 3] = translation
        frames[j] = local if joint["parent"] < 0 else frames[joint["parent"]] @ local
    names = tuple(joint["name"] for joint in joints)
    if len(set(names)) != len(names):
        raise FormatError(path, "duplicate joint names")
    return Skeleton(names, np.transpose(frames[:, :, :3, 3], (1, 0, 2)), frame_time)


def to_vocabulary(skeleton: Skeleton) -> tuple[tuple[str, ...], np.ndarray]:
    """Vocabulary names and (T, J, 3) positions by :data:`NAME_MAP`, plus ``pelvis``
    (midpoint of the hips) when both hips are there."""
    found = {}
    keys = [name.split(":")[-1].lower() for name in skeleton.names]
    for j, key in enumerate(keys):  # the mapped names first, then names that are vocabulary names
        if key in NAME_MAP and NAME_MAP[key] not in found:
            found[NAME_MAP[key]] = skeleton.positions[:, j]
    for j, key in enumerate(keys):
        if key in JOINT_NAMES and key not in found:
            found[key] = skeleton.positions[:, j]
    if "l_hip" in found and "r_hip" in found and "pelvis" not in found:
        found["pelvis"] = 0.5 * (found["l_hip"] + found["r_hip"])
    if not found:
        raise FormatError(None, "no BVH joint name matches the vocabulary (CMU/MotionBuilder names such as "
                                "LeftUpLeg, LeftLeg, LeftFoot, or the FORMATS.md names)")
    names = tuple(n for n in JOINT_NAMES if n in found)
    return names, np.stack([found[n] for n in names], axis=1)


def write_bvh(path: str | os.PathLike[str], names: tuple[str, ...], positions: np.ndarray, fps: float) -> None:
    """Write joint centres ``positions`` (T, J, 3), metres, in the BVH axes (Y up), at
    ``fps``, atomically (see the module docstring). Positions must be finite."""
    positions = np.asarray(positions, dtype=np.float64)
    if not np.all(np.isfinite(positions)):
        raise FormatError(path, "BVH cannot hold missing samples: fill or cut the NaN frames first")
    index = {n: j for j, n in enumerate(names)}
    tree = []
    present = set(names)
    if "pelvis" not in present:
        raise FormatError(path, "writing BVH needs the pelvis joint (the root)")
    parents = dict(WRITE_TREE)
    for joint, _ in WRITE_TREE:
        if joint in present:
            parent = parents[joint]
            while parent is not None and parent not in present:
                parent = parents[parent]
            tree.append((joint, parent))
    extra = present - set(parents)
    if extra:
        raise FormatError(path, f"no place in the BVH tree for {sorted(extra)}")
    children: dict[str | None, list[str]] = {}
    for joint, parent in tree:
        children.setdefault(parent, []).append(joint)
    local = {j: positions[:, index[j]] - (positions[:, index[p]] if p else 0.0) for j, p in tree}
    order: list[str] = []
    out = ["HIERARCHY"]

    def emit(joint: str, depth: int) -> None:
        pad = "\t" * depth
        out.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {joint}")
        out.append(pad + "{")
        offset = np.median(local[joint], axis=0) if depth else np.zeros(3)
        out.append(f"{pad}\tOFFSET {offset[0]:.12f} {offset[1]:.12f} {offset[2]:.12f}")
        out.append(f"{pad}\tCHANNELS 3 Xposition Yposition Zposition")
        order.append(joint)
        for child in children.get(joint, []):
            emit(child, depth + 1)
        if not children.get(joint):
            out.append(f"{pad}\tEnd Site")
            out.append(f"{pad}\t{{")
            out.append(f"{pad}\t\tOFFSET 0.0 0.0 0.0")
            out.append(f"{pad}\t}}")
        out.append(pad + "}")

    emit("pelvis", 0)
    T = positions.shape[0]
    out += ["MOTION", f"Frames: {T}", f"Frame Time: {1.0 / fps:.10f}"]
    block = np.concatenate([local[j] for j in order], axis=1)
    out += [" ".join(f"{v:.12f}" for v in row) for row in block]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(out) + "\n", encoding="utf-8")
