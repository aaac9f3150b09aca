"""The keypoint likelihood (issue 13 item 3a): a robust Student-t on 2D keypoints with
detector confidences, summed over cameras (thesis (3.23)).

For camera i with detections u_j (px) and scores c_j, a particle's world joints X_j (m)
project to x_j = P_i(X_j) and

    log p(O^i | s) = sum_j  log t_nu(u_j | x_j, sigma_j^2 I_2),   sigma_j = sigma_px / c_j,

the bivariate Student-t with nu degrees of freedom (default 2, as the flow term (3.20)):
log t = log Gamma((nu+2)/2) - log Gamma(nu/2) - log(nu pi sigma^2)
        - (nu+2)/2 log(1 + |u - x|^2 / (nu sigma^2)).
A low score widens a keypoint's noise (the renderer's model, :mod:`problems.track.render`);
keypoints missing or with c below ``min_confidence`` are skipped, as are keypoint names
that the tracked body lacks. A joint that projects behind the camera counts as a residual
of ``BEHIND_CAMERA_DIAGONALS`` image diagonals. Several cameras: the sum (3.23).
"""

from __future__ import annotations

import math
import os
from typing import Sequence

import numpy as np

from problems.mocap.keypoints import Keypoints, read_keypoints
from problems.track.camera import Camera, keypoints_camera

BEHIND_CAMERA_DIAGONALS = 2.0


class KeypointLikelihood:
    """log p(2D keypoints of all cameras at a frame | world joints), vectorised over particles.

    ``views``: one (Keypoints, Camera) per camera, all with the same number of frames and fps.
    """

    def __init__(self, views: Sequence[tuple[Keypoints, Camera]], sigma_px: float = 4.0, dof: float = 2.0,
                 min_confidence: float = 0.05):
        if not views:
            raise ValueError("KeypointLikelihood needs at least one (keypoints, camera) view")
        if not (sigma_px > 0 and dof > 0 and 0 <= min_confidence <= 1):
            raise ValueError(f"need sigma_px > 0, dof > 0, 0 <= min_confidence <= 1; got {sigma_px}, {dof}, "
                             f"{min_confidence}")
        frames = {kp.n_frames for kp, _ in views}
        fps = {kp.fps for kp, _ in views}
        if len(frames) != 1 or len(fps) != 1:
            raise ValueError(f"the cameras' keypoints disagree: frames {sorted(frames)}, fps {sorted(fps)}")
        self.views = tuple(views)
        self.n_frames = frames.pop()
        self.fps = fps.pop()
        self.sigma_px = float(sigma_px)
        self.dof = float(dof)
        self.min_confidence = float(min_confidence)
        self._const = math.lgamma((dof + 2) / 2) - math.lgamma(dof / 2) - math.log(dof * math.pi)

    @classmethod
    def from_files(cls, keypoint_paths: Sequence[str | os.PathLike[str]],
                   camera_paths: Sequence[str | os.PathLike[str] | None] | None = None,
                   **kwargs) -> "KeypointLikelihood":
        """From keypoint files, each with its camera file or (None) its own ``/camera``."""
        camera_paths = list(camera_paths) if camera_paths is not None else [None] * len(keypoint_paths)
        if len(camera_paths) != len(keypoint_paths):
            raise ValueError(f"{len(keypoint_paths)} keypoint files but {len(camera_paths)} cameras")
        views = []
        for kp_path, cam_path in zip(keypoint_paths, camera_paths):
            kp = read_keypoints(kp_path)
            camera = keypoints_camera(kp, cam_path)
            if camera is None:
                raise ValueError(f"{os.fspath(kp_path)}: no /camera in the file and no camera file given")
            views.append((kp, camera))
        return cls(views, **kwargs)

    def _views(self, frame: int, joints: np.ndarray, names: Sequence[str]):
        """Per camera with usable keypoints at ``frame``: (camera index, squared residuals
        d2 (N, K) px^2 with behind-camera joints at ``BEHIND_CAMERA_DIAGONALS`` diagonals,
        sigma^2 (K,) px^2, residual vectors (N, K, 2) px, NaN where not finite)."""
        if not 0 <= frame < self.n_frames:
            raise IndexError(f"frame {frame} outside 0..{self.n_frames - 1}")
        joints = np.asarray(joints, dtype=np.float64)
        if joints.ndim != 3 or joints.shape[2] != 3 or joints.shape[1] != len(names):
            raise ValueError(f"joints must have shape (N, {len(names)}, 3), got {joints.shape}")
        index = {n: i for i, n in enumerate(names)}
        for v, (kp, camera) in enumerate(self.views):
            c = kp.confidence[frame]
            use = [j for j, n in enumerate(kp.names) if n in index and kp.present[frame, j]
                   and c[j] >= max(self.min_confidence, 1e-12)]
            if not use:
                continue
            u = kp.positions[frame, use]  # (K, 2)
            sigma2 = (self.sigma_px / c[use]) ** 2  # (K,)
            diff = camera.project(joints[:, [index[kp.names[j]] for j in use]]) - u  # (N, K, 2)
            d2 = np.sum(diff ** 2, axis=-1)
            w, h = camera.image_size
            d2 = np.where(np.isfinite(d2), d2, (BEHIND_CAMERA_DIAGONALS * math.hypot(w, h)) ** 2)
            yield v, d2, sigma2, diff

    def per_camera(self, frame: int, joints: np.ndarray, names: Sequence[str]) -> np.ndarray:
        """(cameras, N) log-likelihoods of world joints (N, J, 3) m at ``frame``."""
        out = np.zeros((len(self.views), np.shape(joints)[0]))
        for v, d2, sigma2, _ in self._views(frame, joints, names):
            terms = self._const - np.log(sigma2) - (self.dof + 2) / 2 * np.log1p(d2 / (self.dof * sigma2))
            out[v] = terms.sum(axis=1)
        return out

    def residuals(self, frame: int, joints: np.ndarray, names: Sequence[str],
                  previous: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(e (N, R), w (N, R)): whitened residuals (projection - keypoint) / sigma_j, two per
        used keypoint of every camera, and their robust weights w = (nu + 2) / (nu + |e_j|^2)
        (the same for both coordinates of a keypoint), so that d log p = -sum w e de exactly
        (``laplace``'s Gauss-Newton linearisation). A joint behind the camera gives e = w = 0;
        ``previous`` as in ``log_likelihood`` (unused)."""
        es, ws = [np.zeros((np.shape(joints)[0], 0))], [np.zeros((np.shape(joints)[0], 0))]
        for _, _, sigma2, diff in self._views(frame, joints, names):
            e = diff / np.sqrt(sigma2)[None, :, None]
            finite = np.all(np.isfinite(e), axis=-1, keepdims=True)
            e = np.where(finite, e, 0.0)
            w = np.where(finite, (self.dof + 2) / (self.dof + np.sum(e * e, axis=-1, keepdims=True)), 0.0)
            es.append(e.reshape(len(e), -1))
            ws.append(np.broadcast_to(w, e.shape).reshape(len(e), -1))
        return np.concatenate(es, axis=1), np.concatenate(ws, axis=1)

    def log_likelihood(self, frame: int, joints: np.ndarray, names: Sequence[str],
                       previous: np.ndarray | None = None) -> np.ndarray:
        """(N,) log-likelihoods summed over cameras (3.23); ``previous`` is accepted for the
        image likelihood's interface and unused here."""
        return self.per_camera(frame, joints, names).sum(axis=0)
