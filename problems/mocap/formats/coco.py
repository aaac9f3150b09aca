"""COCO keypoint JSON -> the keypoint file of FORMATS.md.

Two layouts are read: the dataset layout (``{"images": [...], "annotations": [...]}`` with
``keypoints`` [x, y, v] per point, v = 0 not labelled, 1 labelled but occluded, 2 visible)
and the results layout (a list of ``{"image_id", "keypoints", "score"}``). The 17 COCO
points, in order: nose, left/right eye, left/right ear, left/right shoulder, elbow,
wrist, hip, knee, ankle.

Names onto the vocabulary (:data:`COCO_17`): the shoulders, elbows, wrists, hips, knees
and ankles keep their side (``left_hip`` -> ``l_hip``); ``pelvis`` is the midpoint of the
two hips (the vocabulary's definition) where both are seen, with the smaller score. The
face points have no vocabulary name and are dropped.

Coordinates are taken as pixel indices, x right and y down, as detectron2 reads COCO
keypoints (it adds 0.5 to reach corner-origin coordinates), i.e. the OpenCV convention of
the keypoint file. Scores: dataset layout 1 for v >= 1 (v = 0 is missing); results layout
the per-point value, clipped to 0..1 (missing when 0).

Frames are the images in ``frame_id`` order when the images have one, else in
``file_name`` order, else by ``image_id``. Per image the annotation with the highest
``score`` (results) or the most labelled points (dataset) is taken; an image with none is
all NaN. ``image_size`` comes from the images' width and height when they have them.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import MappingProxyType

import numpy as np

from problems.mocap.formats.common import FormatError

COCO_17 = MappingProxyType({5: "l_shoulder", 6: "r_shoulder", 7: "l_elbow", 8: "r_elbow", 9: "l_wrist", 10: "r_wrist",
                            11: "l_hip", 12: "r_hip", 13: "l_knee", 14: "r_knee", 15: "l_ankle", 16: "r_ankle"})
"""COCO-17 index -> vocabulary name."""
NAMES = ("pelvis", "l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist",
         "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle")


def read_coco(path: str | os.PathLike[str]) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, tuple[int, int] | None]:
    """Vocabulary names, positions (T, J, 2) px, scores (T, J) and the image size (or None)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FormatError(path, f"cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise FormatError(path, f"not JSON: {str(exc).splitlines()[0]}") from None
    try:
        if isinstance(data, dict):
            images = data["images"]
            annotations = data["annotations"]
            dataset = True
        else:
            annotations = data
            images = [{"id": i} for i in sorted({a["image_id"] for a in annotations})]
            dataset = False
        if images and any(k in images[0] for k in ("frame_id", "file_name")):
            key = "frame_id" if all("frame_id" in im for im in images) else "file_name"
            images = sorted(images, key=lambda im: im.get(key, ""))
        else:
            images = sorted(images, key=lambda im: im["id"])
        by_image: dict = {}
        for a in annotations:
            k = np.asarray(a["keypoints"], dtype=np.float64).reshape(-1, 3)
            if k.shape[0] != 17:
                raise FormatError(path, f"an annotation has {k.shape[0]} keypoints, COCO has 17")
            rank = float(a.get("score", 0.0)) if not dataset else float(np.sum(k[:, 2] > 0))
            if a["image_id"] not in by_image or rank > by_image[a["image_id"]][0]:
                by_image[a["image_id"]] = (rank, k)
    except (KeyError, TypeError, IndexError, ValueError) as exc:
        if isinstance(exc, FormatError):
            raise
        raise FormatError(path, f"not a COCO keypoint JSON ({type(exc).__name__}: {exc})") from None
    if not images:
        raise FormatError(path, "no images")
    T = len(images)
    positions = np.full((T, len(NAMES), 2), np.nan)
    scores = np.zeros((T, len(NAMES)))
    for t, image in enumerate(images):
        if image["id"] not in by_image:
            continue
        k = by_image[image["id"]][1]
        for i, name in COCO_17.items():
            j = NAMES.index(name)
            seen = k[i, 2] > 0
            if seen:
                if not np.all(np.isfinite(k[i])):
                    raise FormatError(path, "non-finite keypoint values")
                positions[t, j] = k[i, :2]
                scores[t, j] = 1.0 if dataset else float(np.clip(k[i, 2], 0.0, 1.0))
        hips = [NAMES.index("l_hip"), NAMES.index("r_hip")]
        if np.all(scores[t, hips] > 0):
            positions[t, 0] = positions[t, hips].mean(axis=0)
            scores[t, 0] = scores[t, hips].min()
    sizes = {(int(im["width"]), int(im["height"])) for im in images if "width" in im and "height" in im}
    if len(sizes) > 1:
        raise FormatError(path, f"the images differ in size {sorted(sizes)}; a keypoint file is one camera")
    return NAMES, positions, scores, (sizes.pop() if sizes else None)
