"""Optical flow on a grid and its Student-t likelihood (thesis (3.20)).

Flow: OpenCV's DIS (dense inverse search) from the current grey frame to the previous one,
i.e. the backward flow f with I_t(x) ~ I_{t-1}(x + f(x)) in pixels, averaged over square
non-overlapping cells of ``cell`` x ``cell`` pixels (the regions of support). Each cell's
estimator covariance (px^2) is approximated from its gradient tensor G = sum grad I grad I^T
(grey in 0..1 per pixel) as Sigma = noise^2 (G + eps I)^-1 + floor^2 I: small along
well-textured directions, large (uninformative) in flat cells, never below the ``floor``
(DIS's own error, ~0.5 px).

(3.20): log p(p | p') = -1/2 log|Sigma| - (n + 2)/2 log(1 + e^2) + c with
e^2 = 1/2 (p - p')^T Sigma^-1 (p - p'), n = 2; for the background p' = 0 (static camera).
The cell centre of cell (i, j) is the pixel (j cell + cell // 2, i cell + cell // 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

DOF = 2.0


def grey(frame: np.ndarray) -> np.ndarray:
    """uint8 grey image of a BGR uint8 frame."""
    return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame


def dense_flow(current: np.ndarray, previous: np.ndarray,
               preset: int = cv2.DISOPTICAL_FLOW_PRESET_MEDIUM) -> np.ndarray:
    """(h, w, 2) float32 backward flow (px) from ``current`` to ``previous`` (BGR or grey uint8)."""
    dis = cv2.DISOpticalFlow_create(preset)
    return dis.calc(grey(current), grey(previous), None)


def cell_sums(a: np.ndarray, cell: int) -> np.ndarray:
    """Sums of a (h, w, ...) array over non-overlapping cell x cell blocks (the image is
    cropped to whole cells): (h // cell, w // cell, ...)."""
    gh, gw = a.shape[0] // cell, a.shape[1] // cell
    a = a[:gh * cell, :gw * cell]
    return a.reshape(gh, cell, gw, cell, *a.shape[2:]).sum(axis=(1, 3))


@dataclass(frozen=True)
class GridFlow:
    """Flow measurements of one frame: ``flow`` (gh, gw, 2) px, ``inv_cov`` (gh, gw, 2, 2)
    px^-2, ``log_det`` (gh, gw) of Sigma, cell size ``cell`` px."""

    flow: np.ndarray
    inv_cov: np.ndarray
    log_det: np.ndarray
    cell: int

    @classmethod
    def measure(cls, current: np.ndarray, previous: np.ndarray, cell: int, noise: float = 0.015,
                floor_px: float = 0.5, eps: float = 1e-6) -> "GridFlow":
        """Grid flow of ``current`` relative to ``previous`` (BGR uint8 frames)."""
        f = dense_flow(current, previous)
        n = cell * cell
        flow = cell_sums(f.astype(np.float64), cell) / n
        g = cv2.GaussianBlur(grey(current).astype(np.float32) / 255.0, (0, 0), 1.0)
        gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3) / 8.0
        gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3) / 8.0
        T = cell_sums(np.stack([gx * gx, gx * gy, gy * gy], axis=-1).astype(np.float64), cell)
        a, b, c = T[..., 0] + eps, T[..., 1], T[..., 2] + eps
        det = a * c - b * b
        # Sigma = noise^2 G^-1 + floor^2 I, with G^-1 = [[c, -b], [-b, a]] / det
        s11 = noise ** 2 * c / det + floor_px ** 2
        s22 = noise ** 2 * a / det + floor_px ** 2
        s12 = -noise ** 2 * b / det
        sdet = s11 * s22 - s12 * s12
        inv = np.stack([np.stack([s22, -s12], -1), np.stack([-s12, s11], -1)], -2) / sdet[..., None, None]
        return cls(flow, inv, np.log(sdet), cell)

    def centres(self) -> np.ndarray:
        """(gh, gw, 2) pixel coordinates (x, y) of the cell centres."""
        gh, gw = self.log_det.shape
        ys, xs = np.mgrid[0:gh, 0:gw]
        return np.stack([xs * self.cell + self.cell // 2, ys * self.cell + self.cell // 2], axis=-1).astype(np.float64)


def student_t_logpdf(p: np.ndarray, p_pred: np.ndarray, inv_cov: np.ndarray, log_det: np.ndarray,
                     dof: float = DOF) -> np.ndarray:
    """(3.20) without its constant c: -1/2 log|Sigma| - (dof + 2)/2 log(1 + e^2),
    e^2 = d^T Sigma^-1 d / dof (= 1/2 d^T Sigma^-1 d at the thesis's dof = 2), d = p - p_pred
    (..., 2); all arguments broadcast."""
    d = p - p_pred
    d0, d1 = d[..., 0], d[..., 1]
    e2 = (inv_cov[..., 0, 0] * d0 * d0 + (inv_cov[..., 0, 1] + inv_cov[..., 1, 0]) * d0 * d1
          + inv_cov[..., 1, 1] * d1 * d1) / dof
    return -0.5 * log_det - (dof + 2) / 2 * np.log1p(e2)
