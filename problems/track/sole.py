"""The silhouette's bottom against the body's lowest point: a depth cue of the image likelihood.

Why: a person standing on the known ground plane at depth d from a camera at eye height h
has the soles at image row v0 + f h / d (v0 the horizon's row), so a depth error of 0.3 m at
9.6 m moves the soles by 2.5 px. The per-part log-ratios of :mod:`likelihood_image`, sampled on
a 4-px grid and only inside the body, barely see that (track-video's heading_check step split
on the walk render: the MAP came 0.25-0.3 m nearer the camera within two steps). This term
compares, at full resolution, the lowest image row of the body's feet (the corners of the
projected foot quads) with the lowest foreground row (``BackgroundModel.foreground_mask``) of
the columns the feet span, through a Student-t in the difference (px).

Off by default (``ImageLikelihood(sole_sd_px=0)``). Measured at 2 px (results/track/video-6991a92
provenance, first 60 frames of the video cases, AW 100 particles, abs / rel mm, seeds 0 / 1):
walk 169 / 68, 223 / 106 -> 100 / 63, 94 / 69; OpenSim 293 / 151, 306 / 174 -> 295 / 143,
300 / 161; turning 214 / 73, 344 / 68 -> 314 / 78, 343 / 73 (worse); on vtest.avi the body
leaves the pedestrian earlier (results/track/vtest_levers/sole2): not the default. On the whole
clips (results/track/video-s15, session 15; AW 100 particles, abs / rel mm): walk seed 0 274.7 / 71.1
-> 95.6 / 59.9 (both video targets met), seed 1 975.0 / 280.3 -> 307.7 / 124.8, OpenSim seed 0
251.0 / 104.7 -> 213.7 / 93.4, seed 1 412.8 / 120.1 -> 412.6 / 120.7, turning seed 0 1968.7 / 282.2
(lost) -> 2025.1 / 263.1 (kept), seed 1 1347.1 / 228.4 (lost at 134) -> 1597.9 / 251.9 (lost at 145):
kinematic prior seed 0: walk 829.9 / 265.2 -> 688.8 / 258.8, OpenSim 120.1 / 63.9 -> 98.9 / 64.7
(both targets), turning 373.7 / 134.8 -> 537.5 / 194.9 (worse). Not the default (session 16): on
vtest.avi's 300 frames it loses the pedestrian at frame 26 against the default's 67, and neither the
gate (``sole_gate``: with ``follow_box`` the silhouette's bottom is looked for in his window only;
lost at 19) nor a
shadow-free silhouette (``ImageLikelihood(sole_shadow_free=True)``; lost at 13) nor a 6-px scale
(lost at 38) keeps him: the
default body there is larger than he is, its soles 0.6-10.2 px below his shoes on frames 0-21
(results/track/sole_shadow).

Units: px; log-likelihood in natural log units, up to a pose-independent constant.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

SOLE_NU = 4.0
"""Degrees of freedom of the Student-t on the row difference: a mask row lost to noise or an
occluder costs a bounded amount."""


def quad_bottom(q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lowest image row (largest y, px) of each quad and the column span of its corners:
    quads q (..., 2 ends, 2) px with half-widths w (..., 2) px across the axis. Returns
    (bottom, left, right), each (...,); NaN where the quad is not finite."""
    d = q[..., 1, :] - q[..., 0, :]
    n = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.maximum(np.linalg.norm(d, axis=-1), 1e-9)[..., None]
    corners = np.concatenate([q + w[..., None] * n[..., None, :], q - w[..., None] * n[..., None, :]], axis=-2)
    return corners[..., 1].max(axis=-1), corners[..., 0].min(axis=-1), corners[..., 0].max(axis=-1)


def column_bottoms(mask: np.ndarray) -> np.ndarray:
    """(w,) lowest foreground row of each column of a (h, w) bool mask; -1 where none."""
    h = mask.shape[0]
    any_fg = mask.any(axis=0)
    last = h - 1 - np.argmax(mask[::-1], axis=0)
    return np.where(any_fg, last, -1).astype(np.float64)


SOLE_BAND_PX = 24
"""Rows searched for the silhouette's bottom: within this of the particles' lowest foot rows
(another person far below or above in the same columns is not taken for the feet)."""


def sole_log_likelihood(q: np.ndarray, w: np.ndarray, feet: Sequence[int], mask: np.ndarray,
                        sd_px: float, nu: float = SOLE_NU, band_px: int = SOLE_BAND_PX) -> np.ndarray:
    """(N,) Student-t log-density (up to a constant) of the lowest observed foreground row over
    the columns the feet span, given each particle's lowest foot row: quads q (N, P, 2, 2) px,
    half-widths w (N, P, 2) px, ``feet`` the part indices of the feet, ``mask`` the (h, w)
    bool foreground of the frame (searched in rows within ``band_px`` of the particles'
    lowest foot rows), ``sd_px`` the scale. 0 for a particle whose feet span no column with
    foreground there (or project nowhere): no evidence."""
    out = np.zeros(len(q))
    if not len(feet):
        return out
    with np.errstate(invalid="ignore"):
        bottom, left, right = quad_bottom(q[:, feet], w[:, feet])
    ok = np.isfinite(bottom).any(axis=1)
    if not ok.any():
        return out
    v, lo, hi = np.full(len(q), np.nan), np.full(len(q), np.nan), np.full(len(q), np.nan)
    v[ok] = np.nanmax(bottom[ok], axis=1)
    lo[ok], hi[ok] = np.nanmin(left[ok], axis=1), np.nanmax(right[ok], axis=1)
    h = mask.shape[0]
    r0 = int(np.clip(np.floor(np.nanmin(v)) - band_px, 0, h))
    r1 = int(np.clip(np.ceil(np.nanmax(v)) + band_px + 1, 0, h))
    if r1 <= r0:
        return out
    bottoms = column_bottoms(mask[r0:r1])
    bottoms = np.where(bottoms >= 0, bottoms + r0, -1.0)
    width = len(bottoms)
    for k in np.flatnonzero(np.isfinite(v) & np.isfinite(lo) & np.isfinite(hi)):
        a, b = int(np.clip(np.floor(lo[k]), 0, width)), int(np.clip(np.ceil(hi[k]) + 1, 0, width))
        if b <= a:
            continue
        seen = bottoms[a:b].max()
        if seen < 0:
            continue
        r = (v[k] - seen) / sd_px
        out[k] = -0.5 * (nu + 1) * np.log1p(r * r / nu)
    return out
