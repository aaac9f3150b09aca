"""The thesis's image likelihood (3.20)-(3.23), issue 13 item 3b, vectorised over particles.

Measurements on a grid of cells (``stride`` px; the cell centres are the pixels
(j s + s // 2, i s + s // 2)): the 5D appearance of :mod:`problems.track.background` at the
cell centre and the DIS flow of :mod:`problems.track.flow` averaged over the cell.

A particle's body is the set of projected part quadrilaterals of
:meth:`problems.track.body_shape.BodyShape.quads`; a grid point inside several parts
belongs to the nearest (depth linear along each part's axis): self-occlusion. Every
measurement m outside the body is explained by the background, so the pose-independent
background term cancels and the log-likelihood (3.22) is, up to a constant,

    log p(O | s) = sum_i  w_i  sum_{m in O(i)} [ log p_i(m) - log p_bg(m) ]
                   + flow_weight  w_i  sum_{m in O(i)} [ log t(p_m | p'_m) - log t(p_m | 0) ],

i.e. foreground/background log-ratios, evaluated only at the grid points inside the body;
the background is compared at the weight of the part that covers it. A grid point on the
body's outline counts with the fraction of its pixel the body covers (a linear ramp
``edge_px`` wide, default 1 px, across each side and end of the quad; the log-likelihood
interpolated linearly between "body" and "background" there), so the log-likelihood is
continuous in the pose except where the visible part changes. (A ramp as wide as the
4 px grid smooths more but flattens the depth profile on the walk render: the truth stops
ranking above 5-cm per-joint noise, ``tests/track/test_track_likelihood_image.py``.) Each appearance
density is mixed with a uniform outlier process (weight ``outlier``, 1 %, over the unit
measurement box), which bounds any one measurement's log-ratio (without it the tight
background Gaussian makes single pixels worth thousands of log units). w_i =
``part_weight`` / A_i with A_i the part's expected size: the mean over the particles of its
projected area, in grid points (3.22). p'_m is the backward image motion that the particle
predicts at m: the same relative place (along and across the axis) on the part's quad at
the previous frame's pose, minus m; it needs the particles' previous joints (the keyword
``previous``), without them the flow term is left out. Several cameras: sum (3.23), see
:class:`MultiCameraLikelihood`.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Mapping, Sequence

import cv2
import numpy as np

from problems.track.background import BackgroundModel, GaussianMixture, features
from problems.track.body_shape import BodyShape
from problems.track.camera import Camera
from problems.track.flow import GridFlow, student_t_logpdf
from problems.track.sole import sole_log_likelihood
from problems.track.video_follow import WindowFollower
from problems.track.video_frames import VideoFrames  # the frames the likelihood reads (importable from here too)

PARTICLE_CHUNK = 256
"""Particles evaluated together: bounds the (particles x grid points) work arrays."""


def part_pixels(camera: Camera, body: BodyShape, joints: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """(h, w) int label image of one pose: index of the visible part (painter's order), -1 = none."""
    w, h = camera.image_size
    labels = np.full((h, w), -1, np.int32)
    index = {n: i for i, n in enumerate(body.part_names)}
    for name, polygon, _ in body.polygons(camera, joints, names):
        mask = np.zeros((h, w), np.uint8)
        cv2.fillConvexPoly(mask, np.round(polygon * 16).astype(np.int32), 1, cv2.LINE_8, shift=4)
        labels[mask.astype(bool)] = index[name]
    return labels


def fit_foreground(frames: Sequence[np.ndarray], poses: Sequence[np.ndarray], names: Sequence[str],
                   camera: Camera, body: BodyShape, background: BackgroundModel, min_pixels: int = 60,
                   seed: int = 0) -> dict[str, GaussianMixture]:
    """Per-part 3-component mixtures from labelled frames: the pixels each part covers at
    the given poses (J, 3) m (eroded by one pixel), restricted to those the background
    model marks foreground; parts with fewer than ``min_pixels`` get the mixture of all
    body pixels."""
    samples: dict[int, list[np.ndarray]] = {i: [] for i in range(len(body.parts))}
    for frame, pose in zip(frames, poses):
        labels = part_pixels(camera, body, pose, names)
        fg = background.foreground_mask(frame)
        f = features(frame)
        for i in samples:
            mask = cv2.erode((labels == i).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & fg
            samples[i].append(f[mask])
    pooled = np.concatenate([a for lists in samples.values() for a in lists])
    generic = GaussianMixture.fit(pooled, seed=seed)
    out = {}
    for i, part in enumerate(body.parts):
        x = np.concatenate(samples[i])
        out[part.name] = GaussianMixture.fit(x, seed=seed) if len(x) >= min_pixels else generic
    return out


def expected_part_weights(q: np.ndarray, w: np.ndarray, stride: int, part_weight: float = 1.0) -> np.ndarray:
    """(P,) weights w_i = part_weight / A_i of (3.22): A_i the expected image size of part i,
    the mean over the particles (those projecting finitely) of its quad's area |q_1 - q_0|
    (w_0 + w_1) in grid points (px^2 / stride^2), at least 1; quads q (N, P, 2 ends, 2) px,
    half-widths w (N, P, 2) px. A part's summed log-ratios are so divided by its size: a part
    twice as far (a quarter of the area) weighs each of its grid points four times as much."""
    area = np.linalg.norm(q[:, :, 1] - q[:, :, 0], axis=-1) * w.sum(axis=-1) / stride ** 2
    finite = np.isfinite(area)
    mean_area = np.where(finite, area, 0.0).sum(axis=0) / np.maximum(finite.sum(axis=0), 1)
    return part_weight / np.maximum(mean_area, 1.0)


class ImageLikelihood:
    """log p(image of one camera at a frame | world joints) of the module doc; ``foreground``
    maps every part of ``body`` to its mixture (or one mixture for all). Experiments, off by
    default: ``sole_sd_px`` > 0 adds :mod:`problems.track.sole`'s depth cue (the silhouette's
    bottom row under the feet, Student-t scale px; ``sole_gate`` with ``follow_box``: the bottom is
    looked for in his window only), ``sole_shadow_free`` takes that silhouette without the shadow pixels
    (``BackgroundModel.foreground_mask(keep_shadows=False)``: on vtest.avi the mask holds a soft
    shadow around his feet); ``group_weights`` multiplies w_i of the
    parts of a group (e.g. {"torso": 3}; measured on vtest: results/track/vtest_levers).
    ``follow_box`` (u0, v0, u1, v1) px: the identity gate for a scene with several people: the
    person's pixels are followed from that box on frame 0 by motion continuity (a window of
    the box's size moved by mean shift on the foreground mask,
    :class:`problems.track.video_follow.WindowFollower`, frames 0..k in order whatever frame is
    asked; it stays on a person who stops next to others, where the blob merges), and a grid
    point on foreground OUTSIDE that window has its part's density replaced by the outlier
    floor and no flow term (another person's pixels and motion are
    explained by that person, not by this one: log-ratio log(eps) - log p_bg, about 0,
    instead of a reward)."""

    def __init__(self, frames: VideoFrames | Sequence[np.ndarray], camera: Camera, body: BodyShape,
                 background: BackgroundModel, foreground: Mapping[str, GaussianMixture] | GaussianMixture,
                 stride: int = 4, part_weight: float = 1.0, flow_weight: float = 1.0, outlier: float = 0.01,
                 edge_px: float = 1.0, sole_sd_px: float = 0.0, group_weights: Mapping[str, float] | None = None,
                 follow_box: Sequence[float] | None = None, sole_shadow_free: bool = False,
                 sole_gate: bool = False):
        self.frames = frames if isinstance(frames, VideoFrames) else VideoFrames(frames)
        if self.frames.image_size != camera.image_size or background.image_size != camera.image_size:
            raise ValueError(f"image sizes differ: video {self.frames.image_size}, camera {camera.image_size}, "
                             f"background {background.image_size}")
        if not (stride >= 1 and part_weight > 0 and flow_weight >= 0 and 0 < outlier < 1
                and edge_px > 0 and sole_sd_px >= 0):
            raise ValueError("need stride >= 1, part_weight > 0, flow_weight >= 0, 0 < outlier < 1, edge_px > 0, "
                             "sole_sd_px >= 0")
        self.sole_sd_px = float(sole_sd_px)
        self.sole_shadow_free, self.sole_gate = bool(sole_shadow_free), bool(sole_gate)
        self.group_weights = dict(group_weights or {})
        if unknown := sorted(set(self.group_weights) - set(body.groups)):
            raise ValueError(f"group_weights: no part group {unknown} in the body (groups {list(body.groups)})")
        if not all(v > 0 for v in self.group_weights.values()):
            raise ValueError("group_weights must be > 0")
        self._group_scale = np.array([self.group_weights.get(part.group, 1.0) for part in body.parts])
        self._feet = [i for i, part in enumerate(body.parts) if part.group == "feet"]
        self.edge_px = float(edge_px)
        self.outlier = float(outlier)
        self.camera, self.body, self.background = camera, body, background
        if isinstance(foreground, GaussianMixture):
            foreground = {name: foreground for name in body.part_names}
        missing = [n for n in body.part_names if n not in foreground]
        if missing:
            raise ValueError(f"no foreground model for the parts {missing}")
        self.foreground = tuple(foreground[n] for n in body.part_names)
        self.stride, self.part_weight, self.flow_weight = int(stride), float(part_weight), float(flow_weight)
        w, h = camera.image_size
        self.grid_shape = (h // self.stride, w // self.stride)
        self.n_frames = self.frames.n_frames
        self.last_points = np.zeros((0, 2))
        """Pixels (x, y) of the grid points evaluated by the last call: those inside some
        particle's body."""
        self._cache: OrderedDict[int, tuple[np.ndarray, GridFlow | None, np.ndarray | None]] = OrderedDict()
        self._keep = 6  # frames of measurements kept: the look-ahead revisits tau + 1 frames
        self.follow_box = None if follow_box is None else tuple(int(round(v)) for v in follow_box)
        self._follower = None if self.follow_box is None else WindowFollower(self.follow_box)
        self._others: list[np.ndarray] = []  # per frame from 0: (gh, gw) grid points on other people's blobs
        self._windows: list[tuple[int, int, int, int] | None] = []  # per frame: his window (u0, v0, u1, v1) px

    def _measurements(self, frame: int) -> tuple[np.ndarray, GridFlow | None, np.ndarray | None]:
        """Grid features (gh, gw, 5), flow and (with ``sole_sd_px``) the full-resolution
        foreground mask of a frame, computed once and kept a while."""
        if frame not in self._cache:
            s = self.stride
            gh, gw = self.grid_shape
            image = self.frames[frame]
            f = features(image)[s // 2::s, s // 2::s][:gh, :gw]
            flow = (GridFlow.measure(image, self.frames[frame - 1], s)
                    if frame > 0 and self.flow_weight > 0 else None)
            mask = (self.background.foreground_mask(image, keep_shadows=not self.sole_shadow_free)
                    if self.sole_sd_px > 0 else None)
            self._cache[frame] = (f, flow, mask)
            while len(self._cache) > self._keep:
                self._cache.popitem(last=False)
        self._cache.move_to_end(frame)
        return self._cache[frame]

    def _other_people(self, frame: int) -> np.ndarray | None:
        """(gh, gw) bool: grid points on foreground outside the followed person's window at
        ``frame`` (None without ``follow_box``); all foreground where his window is empty."""
        if self._follower is None:
            return None
        s, (gh, gw) = self.stride, self.grid_shape
        while len(self._others) <= frame:
            mask = self.background.foreground_mask(self.frames[len(self._others)])
            found = self._follower.step(mask)
            other = mask & ~found[0] if found is not None else mask
            self._others.append(other[s // 2::s, s // 2::s][:gh, :gw])
            self._windows.append(self._follower.bounds(mask.shape) if found is not None else None)
        return self._others[frame]

    @classmethod
    def from_video(cls, video: VideoFrames | Sequence[np.ndarray], camera: Camera, body: BodyShape,
                   pose: np.ndarray, names: Sequence[str], pose_frame: int = 0, background_frames: int = 20,
                   **kwargs) -> "ImageLikelihood":
        """The whole set-up from a video: the background model from ``background_frames``
        frames spread over the video, the part mixtures from ``pose`` (J, 3) m, the body's
        pose at frame ``pose_frame`` (the thesis's hand-set first pose)."""
        video = video if isinstance(video, VideoFrames) else VideoFrames(video)
        step = max(video.n_frames // max(background_frames, 3), 1)
        background = BackgroundModel.fit([video[k] for k in range(0, video.n_frames, step)][:max(background_frames, 3)])
        foreground = fit_foreground([video[pose_frame]], [np.asarray(pose, dtype=np.float64)], names, camera, body,
                                    background)
        return cls(video, camera, body, background, foreground, **kwargs)

    def _robust(self, log_density: np.ndarray) -> np.ndarray:
        """log((1 - eps) p + eps u): the density with an outlier process (u = 1, the unit
        volume of the measurement box), which bounds each log-ratio."""
        return np.logaddexp(np.log1p(-self.outlier) + log_density, np.log(self.outlier))

    def _roi(self, q: np.ndarray, w: np.ndarray) -> tuple[slice, slice] | None:
        """Grid rows and columns of the bounding box of all particles' quads."""
        pts = q.reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        if not len(pts):
            return None
        r = float(np.nanmax(w)) if np.isfinite(w).any() else 0.0
        lo, hi = pts.min(axis=0) - r, pts.max(axis=0) + r
        s, (gh, gw) = self.stride, self.grid_shape
        j0, i0 = np.floor((lo - s // 2) / s).astype(int).clip(0, [gw, gh])
        j1, i1 = (np.ceil((hi - s // 2) / s) + 1).astype(int).clip(0, [gw, gh])
        return (slice(i0, i1), slice(j0, j1)) if i1 > i0 and j1 > j0 else None

    def _visibility(self, grid: np.ndarray, q: np.ndarray, w: np.ndarray, z: np.ndarray):
        """For each particle and grid point: the visible part (-1: none), its place on the
        part's quad: tau along the axis (0..1) and lam across it (-1..1), and the point's
        coverage (0..1]: per part clip(d / edge_px + 1/2, 0, 1) of the signed distance d
        (px) inside the quad's sides, times the same for its ends; the largest over the
        parts covering it.
        The visible part is the nearest one covering the point at all (a z-buffer over the
        parts, each tested only on the grid points of its bounding box over all
        particles)."""
        N, P = q.shape[:2]
        G = len(grid)
        s = self.edge_px
        zbuf = np.full((N, G), np.inf, np.float32)
        vis = np.full((N, G), -1, np.int16)
        tau_v = np.zeros((N, G), np.float32)
        lam_v = np.zeros((N, G), np.float32)
        cover = np.zeros((N, G), np.float32)
        g32 = grid.astype(np.float32)
        for i in range(P):
            qi, wi = q[:, i], w[:, i]
            ok = np.isfinite(qi).all(axis=(1, 2)) & np.isfinite(wi).all(axis=1)
            if not ok.any():
                continue
            r = float(wi[ok].max()) + s / 2
            lo, hi = qi[ok].reshape(-1, 2).min(axis=0) - r, qi[ok].reshape(-1, 2).max(axis=0) + r
            sel = np.flatnonzero(np.all((grid >= lo) & (grid <= hi), axis=1))
            if not len(sel):
                continue
            a = qi[:, 0].astype(np.float32)
            d = (qi[:, 1] - qi[:, 0]).astype(np.float32)  # (N, 2)
            L2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
            normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.sqrt(L2)[:, None]
            rx = g32[sel, 0][None] - a[:, 0, None]  # (N, S)
            ry = g32[sel, 1][None] - a[:, 1, None]
            tau = (rx * d[:, 0, None] + ry * d[:, 1, None]) / L2[:, None]
            lat = rx * normal[:, 0, None] + ry * normal[:, 1, None]
            w0, w1 = wi[:, 0, None].astype(np.float32), wi[:, 1, None].astype(np.float32)
            t = np.clip(tau, 0, 1)
            half = w0 + t * (w1 - w0)
            length = np.sqrt(L2)[:, None]
            c = (np.clip((half - np.abs(lat)) / s + 0.5, 0, 1)
                 * np.clip(np.minimum(tau, 1 - tau) * length / s + 0.5, 0, 1))  # NaN where not finite
            inside = c > 0
            depth = z[:, i, 0, None] + t * (z[:, i, 1] - z[:, i, 0])[:, None]
            nearer = inside & (depth < zbuf[:, sel])  # NaN: never
            if not inside.any():
                continue
            rows, cols = np.nonzero(inside)
            target = sel[cols]
            cover[rows, target] = np.maximum(cover[rows, target], c[rows, cols])
            rows, cols = np.nonzero(nearer)
            target = sel[cols]
            zbuf[rows, target] = depth[rows, cols]
            vis[rows, target] = i
            tau_v[rows, target] = t[rows, cols]
            lam_v[rows, target] = np.clip(lat[rows, cols] / np.maximum(half[rows, cols], 1e-9), -1, 1)
        return vis, tau_v, lam_v, cover

    def log_likelihood(self, frame: int, joints: np.ndarray, names: Sequence[str],
                       previous: np.ndarray | None = None) -> np.ndarray:
        """(N,) log-likelihoods (up to a pose-independent constant) of world joints (N, J, 3)
        m at ``frame``; ``previous`` (N, J, 3): the same particles at ``frame - 1`` (flow)."""
        joints = np.asarray(joints, dtype=np.float64)
        N = joints.shape[0]
        q, w, z = self.body.quads(self.camera, joints, names)  # (N,P,2,2), (N,P,2), (N,P,2)
        out = np.zeros(N)
        self.last_points = np.zeros((0, 2))
        roi = self._roi(q, w)
        if roi is None:
            return out
        s = self.stride
        rows, cols = (a.ravel() for a in np.mgrid[roi[0], roi[1]])
        grid = np.stack([cols * s + s // 2, rows * s + s // 2], axis=-1).astype(np.float64)
        feats, flow, mask = self._measurements(frame)
        others = self._other_people(frame)
        P, G = len(self.body.parts), len(grid)
        weights = expected_part_weights(q, w, s, self.part_weight) * self._group_scale  # (P,)
        use_flow = flow is not None and previous is not None and self.flow_weight > 0
        if use_flow:
            qp, wp, _ = self.body.quads(self.camera, np.asarray(previous, dtype=np.float64), names)
        term = np.full((P, G), np.nan)  # appearance log-ratios, computed where first needed
        used = np.zeros(G, bool)
        for start in range(0, N, PARTICLE_CHUNK):  # chunks keep the (particles, points) arrays small
            sl = slice(start, min(start + PARTICLE_CHUNK, N))
            vis, tau, lam, cover = self._visibility(grid, q[sl], w[sl], z[sl])
            at = np.flatnonzero((vis >= 0).any(axis=0))  # grid points inside some body of the chunk
            if not len(at):
                continue
            used[at] = True
            vis, tau, lam, cover = vis[:, at], tau[:, at], lam[:, at], cover[:, at]
            covered = vis >= 0
            part = np.maximum(vis, 0)
            seen = np.zeros((P, len(at)), bool)  # part i is visible at point j for some particle
            hit_n, hit_g = np.nonzero(covered)
            seen[vis[hit_n, hit_g], hit_g] = True
            for i in np.flatnonzero(seen.any(axis=1)):
                need = at[seen[i]]
                need = need[np.isnan(term[i, need])]
                if len(need):
                    x = feats[rows[need], cols[need]]
                    fg = self.foreground[i].log_density(x)
                    if others is not None:  # another person's pixel: only the outlier process explains it
                        fg = np.where(others[rows[need], cols[need]], -np.inf, fg)
                    term[i, need] = (self._robust(fg)  # background: per pixel
                                     - self._robust(self.background.log_density(x, rows[need] * s + s // 2,
                                                                                cols[need] * s + s // 2)))
            score = term[part, at[None]]  # (n, G_chunk); NaN only where not covered
            if use_flow:
                n_idx = np.arange(sl.start, sl.stop)[:, None]
                ends, widths = qp[n_idx, part], wp[n_idx, part]  # (n, G_chunk, 2, 2), (n, G_chunk, 2)
                a0, d0 = ends[..., 0, :], ends[..., 1, :] - ends[..., 0, :]
                normal = np.stack([-d0[..., 1], d0[..., 0]], -1) / np.maximum(np.hypot(d0[..., 0], d0[..., 1]), 1e-9)[..., None]
                w0, w1 = widths[..., 0], widths[..., 1]
                before = a0 + tau[..., None] * d0 + (lam * (w0 + tau * (w1 - w0)))[..., None] * normal
                r, c = rows[at], cols[at]
                p, inv_cov, log_det = flow.flow[r, c], flow.inv_cov[r, c], flow.log_det[r, c]
                ratio = (student_t_logpdf(p[None], before - grid[at][None], inv_cov[None], log_det[None])
                         - student_t_logpdf(p, 0.0, inv_cov, log_det)[None])
                if others is not None:  # another person's motion is no evidence for this one's
                    ratio = np.where(others[r, c][None], 0.0, ratio)
                score = score + self.flow_weight * np.nan_to_num(ratio)  # NaN: previous pose behind the camera
            out[sl] = np.sum(np.where(covered, cover * weights[part] * score, 0.0), axis=1)
        self.last_points = grid[used]
        if mask is not None:
            if others is not None and self.sole_gate:  # the silhouette's bottom looked for in his window only
                gated, box = np.zeros_like(mask), self._windows[frame]
                if box is not None:
                    gated[box[1]:box[3], box[0]:box[2]] = mask[box[1]:box[3], box[0]:box[2]]
                mask = gated
            out += sole_log_likelihood(q, w, self._feet, mask, self.sole_sd_px)
        return out


class MultiCameraLikelihood:
    """The sum (3.23) of conditionally independent cameras' likelihoods (same frames)."""

    def __init__(self, likelihoods: Sequence[ImageLikelihood]):
        if not likelihoods or len({lk.n_frames for lk in likelihoods}) != 1:
            raise ValueError("need one or more likelihoods with the same number of frames")
        self.likelihoods = tuple(likelihoods)
        self.n_frames = likelihoods[0].n_frames

    def log_likelihood(self, frame: int, joints: np.ndarray, names: Sequence[str],
                       previous: np.ndarray | None = None) -> np.ndarray:
        return sum(lk.log_likelihood(frame, joints, names, previous) for lk in self.likelihoods)
