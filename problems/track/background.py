"""Appearance models of the image likelihood (thesis 3.4.1): the per-pixel background model
and the foreground Gaussian mixtures, over the same 5D measurement per pixel.

Measurement (unitless): the three colour channels / 255 (OpenCV's B, G, R order) and the
grey-level gradient (d/dx, d/dy, grey in 0..1 per pixel, Sobel after a 1-pixel Gaussian
blur). Background: per-pixel mean measurement (the median over the training frames, so
people passing through do not bias it) and ONE 5x5 covariance of the residuals of each
frame to the median of the other frames, estimated robustly (residuals beyond the 99 %
chi-square quantile of the previous estimate are dropped, three times). Foreground: a 3-component Gaussian mixture per body part, fitted by
EM (seeded) to the measurements of the pixels a part covers in a few labelled frames.

:meth:`BackgroundModel.foreground_mask` (the person's silhouette: the blob the tracker
starts from, the labelled pixels of the part mixtures, the overlap of issue 13 item 8) marks
pixels whose COLOUR Mahalanobis distance to the background exceeds the 99.9 % chi-square(3)
quantile, then opens the mask with a 3 x 3 square (drops isolated sensor-noise pixels). The
gradient channels are left out of the mask because the blur + Sobel spreads every edge of
the person 2-3 px outwards: with all 5 channels the silhouette had a rim of ~1700 px around
a 2900 px body (walk render, frame 40), its bottom 3 px low, which put the start's ground
point ~25 cm towards the camera (8 m away, f 640 px, eye 1.2 m up); colour only + opening
leaves 0 rim pixels, 9 body pixels missed and 0 false alarms on that frame
(``tests/track/test_track_likelihood_image.py``). :func:`foreground_overlap` is the fraction
of a projected body's area that this mask marks foreground.
"""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np
from scipy import stats
from scipy.special import logsumexp

from problems.track.body_shape import BodyShape
from problems.track.camera import Camera

N_FEATURES = 5
LOG_2PI = float(np.log(2 * np.pi))
SHADOW_MIN_RATIO = 0.7
"""Darkest shadow :meth:`BackgroundModel.shadow_mask` takes for one (brightness ratio to the
background): on vtest.avi the soft shadows around the pedestrians' feet (overcast) have ratios
near 0.9 (the mode of the ratios of his window's foreground pixels on frames 0-65 is 0.90-0.95),
his dark clothes mostly < 0.4."""


def features(frame: np.ndarray) -> np.ndarray:
    """(h, w, 5) float32 measurements of a BGR uint8 frame (h, w, 3)."""
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"a frame must be (h, w, 3) uint8 BGR, got {frame.shape} {frame.dtype}")
    colour = frame.astype(np.float32) / 255.0
    grey = cv2.GaussianBlur(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY).astype(np.float32) / 255.0, (0, 0), 1.0)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    return np.concatenate([colour, gx[..., None], gy[..., None]], axis=2)


def gaussian_logpdf(x: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """log N(x; mean, cov) over the last axis of x (..., D); mean broadcasts."""
    L = np.linalg.cholesky(cov)
    d = (x - mean).reshape(-1, cov.shape[0])
    z = np.linalg.solve(L, d.T).T
    log_det = 2 * np.sum(np.log(np.diag(L)))
    out = -0.5 * (np.sum(z * z, axis=1) + log_det + cov.shape[0] * LOG_2PI)
    return out.reshape(np.broadcast_shapes(x.shape, np.shape(mean))[:-1])


def median_over_frames(F: np.ndarray) -> np.ndarray:
    """``np.median(F, axis=0)`` bit for bit (the middle value, or the mean of the two middle
    values, of each pixel's K frames), by one sort along the frame axis: ~4x faster than
    numpy's partition-based median along a non-contiguous axis on a (20, 576, 768, 5) stack.
    NaN policy: non-finite input raises ValueError (a sort puts NaNs last, so a median of a
    stack with NaNs would silently differ from numpy's NaN; the measurements of uint8 frames
    are always finite)."""
    if not np.isfinite(F).all():
        raise ValueError("median_over_frames: the frames hold non-finite values")
    return _middle(np.sort(F, axis=0))


def _middle(s: np.ndarray) -> np.ndarray:
    """The median of values sorted along axis 0 (K, ...)."""
    k = len(s)
    return s[k // 2] if k % 2 else (s[k // 2 - 1] + s[k // 2]) / np.asarray(2, dtype=s.dtype)


class BackgroundModel:
    """Per-pixel mean measurement ``mean`` (h, w, 5) and one covariance ``cov`` (5, 5)."""

    def __init__(self, mean: np.ndarray, cov: np.ndarray):
        self.mean = np.asarray(mean, dtype=np.float32)
        self.cov = np.asarray(cov, dtype=np.float64)
        if self.mean.ndim != 3 or self.mean.shape[2] != N_FEATURES or self.cov.shape != (N_FEATURES, N_FEATURES):
            raise ValueError(f"background mean must be (h, w, 5) and cov (5, 5), got {self.mean.shape}, {self.cov.shape}")
        self._inv = np.linalg.inv(self.cov)
        self._log_norm = -0.5 * (np.linalg.slogdet(self.cov)[1] + N_FEATURES * LOG_2PI)

    @classmethod
    def fit(cls, frames: Sequence[np.ndarray], max_samples: int = 200_000, seed: int = 0) -> "BackgroundModel":
        """From a few BGR frames (at least 3): per-pixel median and a robust covariance."""
        if len(frames) < 3:
            raise ValueError(f"the background model needs at least 3 frames, got {len(frames)}")
        first = features(frames[0])
        F = np.empty((len(frames),) + first.shape, dtype=first.dtype)  # (K, h, w, 5), filled in place
        F[0] = first
        for k in range(1, len(frames)):
            F[k] = features(frames[k])
        # residuals of each frame to the median of the others (leave-one-out) at random
        # pixels: distributed as a new frame's residual, which a residual to a median that
        # includes the frame itself is not (too small for few frames)
        rng = np.random.default_rng(seed)
        K = len(F)
        flat = F.reshape(K, -1, N_FEATURES)
        idx = rng.choice(flat.shape[1], min(flat.shape[1], max(max_samples // K, 1)), replace=False)
        sample = flat[:, idx].astype(np.float64)  # a copy: F is sorted in place next
        F.sort(axis=0)
        mean = _middle(F)
        r = np.concatenate([sample[k] - median_over_frames(np.delete(sample, k, axis=0)) for k in range(K)])
        cov = np.cov(r.T) + 1e-8 * np.eye(N_FEATURES)
        limit = stats.chi2.ppf(0.99, N_FEATURES)
        for _ in range(3):
            d2 = np.einsum("ij,jk,ik->i", r, np.linalg.inv(cov), r)
            cov = np.cov(r[d2 < limit].T) + 1e-8 * np.eye(N_FEATURES)
        return cls(mean, cov)

    @property
    def image_size(self) -> tuple[int, int]:
        return self.mean.shape[1], self.mean.shape[0]

    def mahalanobis2(self, feats: np.ndarray, rows=slice(None), cols=slice(None)) -> np.ndarray:
        """Squared Mahalanobis distances of measurements to the background at pixels
        ``rows``, ``cols`` (index arrays or slices of the image)."""
        d = feats.astype(np.float64) - self.mean[rows, cols]
        return np.einsum("...i,ij,...j->...", d, self._inv, d)

    def log_density(self, feats: np.ndarray, rows=slice(None), cols=slice(None)) -> np.ndarray:
        """log p_background of measurements ``feats`` at the pixels ``rows``, ``cols``."""
        return self._log_norm - 0.5 * self.mahalanobis2(feats, rows, cols)

    def foreground_mask(self, frame: np.ndarray, quantile: float = 0.999, keep_shadows: bool = True) -> np.ndarray:
        """(h, w) bool silhouette: pixels whose colour is unlikely under the background
        (chi-square(3) ``quantile`` of the colour channels' Mahalanobis distance), opened
        with a 3 x 3 square (module doc: why not the gradient channels); ``keep_shadows``
        False: without the pixels of :meth:`shadow_mask` (removed before the opening)."""
        colour = features(frame)[..., :3].astype(np.float64)
        d = colour - self.mean[..., :3]
        d2 = np.einsum("...i,ij,...j->...", d, np.linalg.inv(self.cov[:3, :3]), d)
        raw = d2 > stats.chi2.ppf(quantile, 3)
        if not keep_shadows:
            raw &= ~self._shadow(colour, SHADOW_MIN_RATIO, quantile)
        return cv2.morphologyEx(raw.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)).astype(bool)

    def shadow_mask(self, frame: np.ndarray, min_ratio: float = SHADOW_MIN_RATIO,
                    quantile: float = 0.999) -> np.ndarray:
        """(h, w) bool: pixels whose colour c is the background's mean colour b darkened, as a
        shadow darkens it (Horprasert et al. 1999): the brightness ratio a = <c, b> / <b, b> in
        [``min_ratio``, 1] and the chromatic residual c - a b within the chi-square(2)
        ``quantile`` of the background's colour covariance (two degrees of freedom are left
        once a is fitted)."""
        return self._shadow(features(frame)[..., :3].astype(np.float64), min_ratio, quantile)

    def _shadow(self, colour: np.ndarray, min_ratio: float, quantile: float) -> np.ndarray:
        b = self.mean[..., :3].astype(np.float64)
        a = np.einsum("...i,...i->...", colour, b) / np.maximum(np.einsum("...i,...i->...", b, b), 1e-12)
        r = colour - a[..., None] * b
        d2 = np.einsum("...i,ij,...j->...", r, np.linalg.inv(self.cov[:3, :3]), r)
        return (a >= min_ratio) & (a <= 1.0) & (d2 < stats.chi2.ppf(quantile, 2))


class GaussianMixture:
    """A mixture of Gaussians over the 5D measurement: weights (K,), means (K, D), covs (K, D, D)."""

    def __init__(self, weights: np.ndarray, means: np.ndarray, covs: np.ndarray):
        self.weights, self.means, self.covs = (np.asarray(a, dtype=np.float64) for a in (weights, means, covs))

    @classmethod
    def fit(cls, x: np.ndarray, components: int = 3, iterations: int = 100, seed: int = 0,
            reg: float = 1e-5) -> "GaussianMixture":
        """EM from k-means++ seeds; ``reg`` is added to each covariance's diagonal."""
        x = np.asarray(x, dtype=np.float64).reshape(-1, N_FEATURES)
        if len(x) < 5 * components:
            raise ValueError(f"a {components}-component mixture needs at least {5 * components} samples, got {len(x)}")
        rng = np.random.default_rng(seed)
        centres = [x[rng.integers(len(x))]]
        for _ in range(components - 1):
            d2 = np.min([np.sum((x - c) ** 2, axis=1) for c in centres], axis=0)
            centres.append(x[rng.choice(len(x), p=d2 / d2.sum()) if d2.sum() > 0 else rng.integers(len(x))])
        means = np.array(centres)
        covs = np.repeat((np.cov(x.T) + reg * np.eye(N_FEATURES))[None], components, axis=0)
        weights = np.full(components, 1.0 / components)
        previous = -np.inf
        for _ in range(iterations):
            log_r = np.stack([np.log(w) + gaussian_logpdf(x, m, c) for w, m, c in zip(weights, means, covs)], axis=1)
            total = logsumexp(log_r, axis=1)
            resp = np.exp(log_r - total[:, None])
            nk = resp.sum(axis=0) + 1e-12
            weights = nk / nk.sum()
            means = resp.T @ x / nk[:, None]
            for k in range(components):
                d = x - means[k]
                covs[k] = (resp[:, k, None] * d).T @ d / nk[k] + reg * np.eye(N_FEATURES)
            if total.mean() - previous < 1e-7:
                break
            previous = total.mean()
        return cls(weights, means, covs)

    def log_density(self, x: np.ndarray) -> np.ndarray:
        """log p(x) over the last axis of x (..., 5)."""
        return logsumexp(np.stack([np.log(w) + gaussian_logpdf(x, m, c)
                                   for w, m, c in zip(self.weights, self.means, self.covs)]), axis=0)


def body_mask(camera: Camera, body: BodyShape, joints: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """(h, w) bool: the union of the projected part polygons of one pose (J, 3) m."""
    w, h = camera.image_size
    mask = np.zeros((h, w), np.uint8)
    for _, polygon, _ in body.polygons(camera, joints, names):
        cv2.fillConvexPoly(mask, np.round(polygon * 16).astype(np.int32), 1, cv2.LINE_8, shift=4)
    return mask.astype(bool)


def foreground_overlap(foreground: np.ndarray, camera: Camera, body: BodyShape, joints: np.ndarray,
                       names: Sequence[str]) -> float:
    """Fraction of the projected body's image area (pixels of :func:`body_mask`) that the
    ``foreground`` mask (h, w) bool marks foreground; NaN if the body is not in the image."""
    mask = body_mask(camera, body, joints, names)
    area = int(mask.sum())
    return float((mask & foreground).sum() / area) if area else float("nan")
