"""OpenPose JSON (one ``*_keypoints.json`` per frame) -> the keypoint file of FORMATS.md.

OpenPose writes, per frame, ``{"people": [{"pose_keypoints_2d": [x0, y0, c0, x1, ...]}]}``
(``pose_keypoints`` before OpenPose 1.2)
in pixels with the OpenCV convention (x right, y down, centre of the top-left pixel at
(0, 0)), c the detector score; a keypoint not found is ``0, 0, 0``. The model is told by
the length: BODY_25 (25 points) or COCO-18 (18 points).

Names onto the vocabulary (:data:`BODY_25`, :data:`COCO_18`): Neck -> neck (OpenPose's
neck is the midpoint of the shoulders, at the base of the neck), MidHip -> pelvis
(BODY_25 only), R/L Shoulder, Elbow, Wrist, Hip, Knee, Ankle -> r_/l_ ..., BigToe -> toe,
Heel -> heel (BODY_25 only). Nose, eyes, ears and the small toes have no vocabulary name
and are dropped (the vocabulary's ``head`` is the top of the head, which no OpenPose
point marks).

Frames are the files in name order (OpenPose numbers them, ``video_000000000000_...``).
When a frame has several people, the one with the largest summed score is taken (the
keypoint file holds one person); a frame with nobody is all NaN.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import MappingProxyType

import numpy as np

from problems.mocap.formats.common import FormatError
from problems.mocap.motion import JOINT_NAMES

BODY_25 = MappingProxyType({1: "neck", 2: "r_shoulder", 3: "r_elbow", 4: "r_wrist", 5: "l_shoulder", 6: "l_elbow", 7: "l_wrist",
                            8: "pelvis", 9: "r_hip", 10: "r_knee", 11: "r_ankle", 12: "l_hip", 13: "l_knee", 14: "l_ankle",
                            19: "l_toe", 21: "l_heel", 22: "r_toe", 24: "r_heel"})
"""BODY_25 index -> vocabulary name."""
COCO_18 = MappingProxyType({1: "neck", 2: "r_shoulder", 3: "r_elbow", 4: "r_wrist", 5: "l_shoulder", 6: "l_elbow", 7: "l_wrist",
                            8: "r_hip", 9: "r_knee", 10: "r_ankle", 11: "l_hip", 12: "l_knee", 13: "l_ankle"})
"""OpenPose COCO-18 index -> vocabulary name."""
MODELS = MappingProxyType({25: BODY_25, 18: COCO_18})


def frame_files(path: str | os.PathLike[str]) -> list[Path]:
    """The per-frame JSON files: ``path`` itself, or the ``*.json`` in a directory, in name order."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.json"))
        if not files:
            raise FormatError(path, "directory holds no .json files")
        return files
    if not path.is_file():
        raise FormatError(path, "no such file or directory")
    return [path]


def read_openpose(path: str | os.PathLike[str]) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Vocabulary names, positions (T, J, 2) px (NaN where not found) and scores (T, J)."""
    files = frame_files(path)
    frames = []
    for f in files:
        try:
            data = json.loads(f.read_text(encoding="utf-8"))
            people = data["people"]
            points = [np.asarray(p["pose_keypoints_2d"] if "pose_keypoints_2d" in p else p["pose_keypoints"],
                                 dtype=np.float64).reshape(-1, 3) for p in people]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise FormatError(f, f"not an OpenPose keypoint JSON ({type(exc).__name__}: "
                                 f"{str(exc).splitlines()[0] if str(exc) else 'bad layout'})") from None
        frames.append(points)
    counts = {len(p) for points in frames for p in points}
    if not counts:
        raise FormatError(path, "no person in any frame")
    if len(counts) != 1 or next(iter(counts)) not in MODELS:
        raise FormatError(path, f"unknown pose model: {sorted(counts)} keypoints per person "
                                "(BODY_25 has 25, COCO-18 18)")
    model = MODELS[counts.pop()]
    names = tuple(n for n in JOINT_NAMES if n in model.values())
    index = [next(i for i, n in model.items() if n == name) for name in names]
    T, J = len(frames), len(names)
    positions = np.full((T, J, 2), np.nan)
    scores = np.zeros((T, J))
    for k, points in enumerate(frames):
        if not points:
            continue
        best = max(points, key=lambda p: float(np.nansum(p[:, 2])))[index]
        seen = best[:, 2] > 0
        if not np.all(np.isfinite(best[seen])):
            raise FormatError(files[k], "non-finite keypoint values")
        positions[k, seen] = best[seen, :2]
        scores[k, seen] = np.clip(best[seen, 2], 0.0, 1.0)
    return names, positions, scores
