"""Joint-centre rules from skin markers: the published rules the marker sets refer to.

All functions take marker trajectories (T, 3) in metres in any right-handed frame and
return (T, 3); a frame where an input is NaN gives NaN.

* :func:`harrington_hips` - the hip regression of Harrington, Zavatsky, Lawson, Yuan and
  Theologis (2007), "Prediction of the hip joint centre in adults, children, and patients
  with cerebral palsy based on magnetic resonance imaging", J. Biomech. 40:595-602, eq. for
  adults with pelvic width and depth: in the pelvis frame with origin at the ASIS midpoint,
  x anterior (in the plane of the ASISs and the PSIS midpoint, perpendicular to the ASIS
  line), y superior, z to the right, the right hip is at
  x = -0.24 PD - 9.9 mm, y = -0.30 PW - 10.9 mm, z = 0.33 PW + 7.3 mm
  (the left hip mirrors z), PW the inter-ASIS distance, PD the distance from the ASIS
  midpoint to the PSIS midpoint along x. A single sacral marker stands for the PSIS midpoint.
  With the leg length LL (ASIS to medial malleolus) the paper's other equations are
  y = -0.16 PW - 0.04 LL - 7.1 mm, z = 0.28 PD + 0.16 PW + 7.9 mm (x as above).
* :func:`bell_hips` - Bell, Pedersen and Brand (1990), "A comparison of the accuracy of
  several hip center location prediction methods", J. Biomech. 23:617-621: in the same
  frame x = -0.19 PW, y = -0.30 PW, z = 0.36 PW.
* :func:`hara_hips` - Hara, McGinley, Briggs, Baker and Sangeux (2016), "Predicting the
  location of the hip joint centres, impact of age group and sex", Sci. Rep. 6:37707, from
  the leg length alone: x = 11 - 0.063 LL, y = -9 - 0.078 LL, z = 8 + 0.086 LL (mm).
* :func:`davis_hips` - the regression of Davis, Ounpuu, Tyburski and Gage (1991), "A gait
  analysis data collection and reduction technique", Hum. Mov. Sci. 10:575-587, as Vicon
  Plug-in Gait uses it: in the same pelvis frame, with leg length L (ASIS to medial
  malleolus), marker radius r, C = 0.115 L - 15.3 mm, ASIS-trochanter distance
  d = 0.1288 L - 48.56 mm, theta = 28.4 deg, beta = 18 deg:
  x = C cos(theta) sin(beta) - (d + r) cos(beta), y = -C cos(theta) cos(beta) - (d + r) sin(beta),
  lateral = PW / 2 - C sin(theta) (to the hip's side).
* :func:`midpoint` - knee = midpoint of the femoral epicondyles (lateral and medial knee
  markers), ankle = midpoint of the malleoli (ISB recommendation, Wu et al. 2002).
* :func:`rigid_transfer` - a landmark seen only in a static trial, carried into a moving
  trial by the rigid marker cluster of its segment (the calibrated anatomical landmark
  technique, CAST: Cappozzo, Catani, Croce and Leardini 1995): the cluster's pose in each
  frame is the least-squares rigid fit (Kabsch / Soederkvist and Wedin 1993) of its static
  shape, and the landmark moves with it.
* Functional centres (SCoRE, sphere fits) are in :mod:`~problems.mocap.formats.functional`.
* :func:`chord` - Plug-in Gait's "chord function" (Vicon Plug-in Gait reference guide,
  after Davis et al. 1991): the joint centre J lies in the plane of the proximal joint
  centre P, a wand marker W and the lateral marker L, at distance ``offset`` from L with
  (J - L) perpendicular to (J - P), on the side of the line P-L away from W.
"""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def pelvis_frame(r_asis: np.ndarray, l_asis: np.ndarray, mid_psis: np.ndarray):
    """Origin (T, 3) at the ASIS midpoint and unit axes x anterior, y superior, z right
    (each (T, 3)), as Harrington et al. (2007) define them."""
    origin = 0.5 * (r_asis + l_asis)
    z = _unit(r_asis - l_asis)
    back = origin - mid_psis
    x = _unit(back - np.sum(back * z, axis=-1, keepdims=True) * z)
    y = np.cross(z, x)
    return origin, x, y, z


def _symmetric(r_asis: np.ndarray, l_asis: np.ndarray, mid_psis: np.ndarray, offsets) -> tuple[np.ndarray, np.ndarray]:
    """(right hip, left hip) at the pelvis-frame offsets (anterior, superior, lateral) =
    ``offsets(pw, pd)`` (m; pw, pd (T, 1) as in the module docstring), the left mirrored."""
    origin, x, y, z = pelvis_frame(r_asis, l_asis, mid_psis)
    pw = np.linalg.norm(r_asis - l_asis, axis=-1, keepdims=True)
    pd = np.abs(np.sum((origin - mid_psis) * x, axis=-1, keepdims=True))
    ax, ay, az = offsets(pw, pd)
    base = origin + ax * x + ay * y
    return base + az * z, base - az * z


def harrington_hips(r_asis: np.ndarray, l_asis: np.ndarray, mid_psis: np.ndarray,
                    leg_length: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(right hip, left hip) centres (T, 3) m by Harrington et al. (2007), see the module
    docstring: the pelvic width and depth equations, or with ``leg_length`` (m) given the
    equations that use it. ``mid_psis`` is the PSIS midpoint or a sacral marker."""
    if leg_length is None:
        return _symmetric(r_asis, l_asis, mid_psis, lambda pw, pd: (-0.24 * pd - 0.0099, -0.30 * pw - 0.0109,
                                                                    0.33 * pw + 0.0073))
    return _symmetric(r_asis, l_asis, mid_psis, lambda pw, pd: (-0.24 * pd - 0.0099,
                                                                -0.16 * pw - 0.04 * leg_length - 0.0071,
                                                                0.28 * pd + 0.16 * pw + 0.0079))


def bell_hips(r_asis: np.ndarray, l_asis: np.ndarray, mid_psis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(right hip, left hip) centres (T, 3) m by Bell et al. (1990), see the module docstring."""
    return _symmetric(r_asis, l_asis, mid_psis, lambda pw, pd: (-0.19 * pw, -0.30 * pw, 0.36 * pw))


def hara_hips(r_asis: np.ndarray, l_asis: np.ndarray, mid_psis: np.ndarray,
              leg_length: float) -> tuple[np.ndarray, np.ndarray]:
    """(right hip, left hip) centres (T, 3) m by Hara et al. (2016) from the leg length (m),
    see the module docstring; the pelvis markers give only the frame."""
    return _symmetric(r_asis, l_asis, mid_psis, lambda pw, pd: (0.011 - 0.063 * leg_length, -0.009 - 0.078 * leg_length,
                                                                0.008 + 0.086 * leg_length))


def davis_hips(r_asis: np.ndarray, l_asis: np.ndarray, mid_psis: np.ndarray, leg_length: float,
               marker_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(right hip, left hip) centres (T, 3) m by Davis et al. (1991) / Plug-in Gait, see the
    module docstring; ``leg_length`` and ``marker_radius`` in metres."""
    theta, beta = np.radians(28.4), np.radians(18.0)
    c = 0.115 * leg_length - 0.0153
    d = 0.1288 * leg_length - 0.04856
    return _symmetric(r_asis, l_asis, mid_psis, lambda pw, pd: (
        c * np.cos(theta) * np.sin(beta) - (d + marker_radius) * np.cos(beta),
        -c * np.cos(theta) * np.cos(beta) - (d + marker_radius) * np.sin(beta),
        0.5 * pw - c * np.sin(theta)))


def midpoint(*points: np.ndarray) -> np.ndarray:
    """Mean of the given trajectories (e.g. the two epicondyles or malleoli)."""
    return np.mean(np.stack(points), axis=0)


def rigid_fit(reference: np.ndarray, current: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R (3, 3) and translation t (3,) minimising sum |R a_i + t - b_i|^2 for the
    reference points a (n, 3) and current points b (n, 3), n >= 3 (Kabsch, proper rotation)."""
    ca, cb = reference.mean(axis=0), current.mean(axis=0)
    u, _, vt = np.linalg.svd((reference - ca).T @ (current - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    R = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return R, cb - R @ ca


def rigid_transfer(static_landmark: np.ndarray, static_cluster: np.ndarray, cluster: np.ndarray) -> np.ndarray:
    """A landmark (T, 3) in a moving trial from its static position.

    ``static_landmark`` (3,) and ``static_cluster`` (n, 3) are the landmark and its
    cluster's n >= 3 markers in the static trial (e.g. the mean over the still frames);
    ``cluster`` (T, n, 3) is the cluster in the moving trial. Frames with a missing
    cluster marker give NaN."""
    T = cluster.shape[0]
    out = np.full((T, 3), np.nan)
    ok = np.all(np.isfinite(cluster), axis=(1, 2))
    for k in np.flatnonzero(ok):
        R, t = rigid_fit(static_cluster, cluster[k])
        out[k] = R @ static_landmark + t
    return out


def chord(proximal: np.ndarray, wand: np.ndarray, lateral: np.ndarray, offset: float) -> np.ndarray:
    """Plug-in Gait's chord function (see the module docstring): (T, 3) joint centres.

    ``offset`` (m) is half the joint width plus the marker radius. The right triangle
    P-J-L has hypotenuse |P - L| and leg |J - L| = offset, so J = L + offset (cos a u + sin a m)
    with cos a = offset / |P - L|, u the unit vector from L to P and m the unit vector in the
    plane, perpendicular to u, pointing away from the wand."""
    d = proximal - lateral
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    u = d / length
    w = wand - lateral
    m = -_unit(w - np.sum(w * u, axis=-1, keepdims=True) * u)
    cos_a = offset / length
    sin_a = np.sqrt(np.clip(1.0 - cos_a ** 2, 0.0, None))
    return lateral + offset * (cos_a * u + sin_a * m)
