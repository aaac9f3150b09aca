"""Where a real-video track leaves its person (issue 13 item 8): the tracked person's image
position taken from the foreground mask alone, against the MAP body's.

:func:`follow_blob` (:class:`BlobFollower` frame by frame) follows one foreground blob from a
start box: per frame the connected component (8-connected, at least ``min_area`` px) whose
centroid is nearest the previous centroid within ``reach_px`` (else the person is "not found"
that frame and the search goes on from the last centroid). It knows nothing of the tracker, so the offset of the projected
MAP pelvis from the blob's centroid, the MAP ground speed and the filter's ESS and fallen
fraction (``track.h5``) tell frame by frame when and how the track leaves him
(:func:`follow_table`); the blob's area shows where his blob merges with another person's
(then the centroid is the merged blob's). Pixels (u right, v down), metres, seconds.
"""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

from problems.track.camera import Camera


class BlobFollower:
    """:func:`follow_blob` one frame at a time (the likelihood's identity gate,
    ``likelihood_image.ImageLikelihood(follow_box=...)``): :meth:`step` takes the next frame's
    mask and returns the followed component's pixels, or None where no component is near."""

    def __init__(self, box: tuple[int, int, int, int], min_area: int = 150, reach_px: float = 40.0):
        self.box, self.min_area, self.reach_px = tuple(box), int(min_area), float(reach_px)
        self.last: np.ndarray | None = None
        """Centroid (u, v) px of the last followed component (None before the first frame)."""

    def step(self, mask: np.ndarray) -> tuple[np.ndarray, float] | None:
        """The followed component's (h, w) bool pixels and area (px) in this frame's mask
        (the largest in the box on the first frame, else the nearest within ``reach_px``)."""
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
        big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= self.min_area]
        if self.last is None:
            u0, v0, u1, v1 = self.box
            inside = [i for i in big if u0 <= centroids[i, 0] <= u1 and v0 <= centroids[i, 1] <= v1]
            if not inside:
                raise ValueError(f"no foreground blob of >= {self.min_area} px inside the start box {self.box}")
            pick = max(inside, key=lambda i: stats[i, cv2.CC_STAT_AREA])
        else:
            d = [float(np.hypot(*(centroids[i] - self.last))) for i in big]
            if not d or min(d) > self.reach_px:
                return None
            pick = big[int(np.argmin(d))]
        self.last = centroids[pick].astype(float)
        return labels == pick, float(stats[pick, cv2.CC_STAT_AREA])


class WindowFollower:
    """The person's pixels through merges with other people's blobs: a window of the start
    box's size times ``scale``, centred on frame 0 on the largest component in the box, moved
    each frame by mean shift on the foreground mask (its centre to the centroid of the mask
    pixels inside it, ``iterations`` times). :meth:`step` returns the mask pixels inside the
    final window (another person's pixels inside it included: the ambiguity of a merge), or
    None where the window holds no foreground (the window stays)."""

    def __init__(self, box: tuple[int, int, int, int], scale: float = 1.0, iterations: int = 5,
                 min_area: int = 150):
        self.box, self.iterations, self.min_area = tuple(box), int(iterations), int(min_area)
        self.half = scale * np.array([box[2] - box[0], box[3] - box[1]], float) / 2
        self.last: np.ndarray | None = None
        """Centre (u, v) px of the window (None before the first frame)."""

    def bounds(self, shape: tuple[int, int], centre: np.ndarray | None = None) -> tuple[int, int, int, int]:
        """The window (u0, v0, u1, v1) px (u1, v1 exclusive) in an image of ``shape`` (h, w),
        centred on ``centre`` (default: the last frame's centre)."""
        h, w = shape
        c = self.last if centre is None else centre
        (u0, v0), (u1, v1) = np.clip(np.round(c - self.half), 0, [w, h]), np.clip(np.round(c + self.half), 0, [w, h])
        return int(u0), int(v0), int(u1), int(v1)

    def _window(self, mask: np.ndarray, centre: np.ndarray) -> np.ndarray:
        u0, v0, u1, v1 = self.bounds(mask.shape, centre)
        inside = np.zeros_like(mask, bool)
        inside[v0:v1, u0:u1] = True
        return mask & inside

    def step(self, mask: np.ndarray) -> tuple[np.ndarray, float] | None:
        """The person's (h, w) bool pixels and their count in this frame's mask."""
        mask = np.asarray(mask, bool)
        if self.last is None:
            first = BlobFollower(self.box, self.min_area).step(mask)
            assert first is not None  # the first frame raises instead of returning None
            v, u = np.nonzero(first[0])
            self.last = np.array([u.mean(), v.mean()])
        centre = self.last
        for _ in range(self.iterations):
            v, u = np.nonzero(self._window(mask, centre))
            if not len(u):
                return None
            centre = np.array([u.mean(), v.mean()])
        self.last = centre
        pixels = self._window(mask, centre)
        return pixels, float(pixels.sum())


def follow_blob(masks: Sequence[np.ndarray], box: tuple[int, int, int, int], min_area: int = 150,
                reach_px: float = 40.0) -> np.ndarray:
    """(T, 3) centroid (u, v) px and area (px) of the blob followed from the largest component
    inside ``box`` (u0, v0, u1, v1) px on frame 0 (:class:`BlobFollower`); NaN on frames where
    no component is near. A jump of the area (the person's blob merged with another's) makes
    the centroid that of the merged blob."""
    out = np.full((len(masks), 3), np.nan)
    follower = BlobFollower(box, min_area, reach_px)
    for k, mask in enumerate(masks):
        if (found := follower.step(mask)) is not None:
            out[k] = (*follower.last, found[1])
    return out


def follow_table(camera: Camera, positions: np.ndarray, names: Sequence[str], fps: float, blob: np.ndarray,
                 ess: np.ndarray | None = None, fallen: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per frame: the projected MAP pelvis (u, v) px, the blob (:func:`follow_blob`: u, v, area),
    the pelvis's offset from the blob centroid (du, dv) px, the MAP pelvis's ground speed (m/s, central differences) and heading of travel (deg ccw
    from world x), and the filter's ESS and fallen fraction when given."""
    pelvis = np.asarray(positions, float)[:, list(names).index("pelvis")]
    uv = camera.project(pelvis)
    velocity = np.gradient(pelvis[:, :2], 1.0 / fps, axis=0)
    table = {"pelvis_u_px": uv[:, 0], "pelvis_v_px": uv[:, 1], "blob_u_px": blob[:, 0], "blob_v_px": blob[:, 1],
             "blob_area_px": blob[:, 2],
             "offset_u_px": uv[:, 0] - blob[:, 0], "offset_v_px": uv[:, 1] - blob[:, 1],
             "ground_speed_m_s": np.hypot(velocity[:, 0], velocity[:, 1]),
             "travel_deg": np.degrees(np.arctan2(velocity[:, 1], velocity[:, 0]))}
    if ess is not None:
        table["ess"] = np.asarray(ess, float)
    if fallen is not None:
        table["fallen_fraction"] = np.asarray(fallen, float)
    return table
