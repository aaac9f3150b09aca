"""Functional joint centres: a ball joint's centre from the motion of the two segments it joins.

Segment poses come from rigid marker clusters (:func:`cluster_poses`) or from an
anatomical frame (e.g. :func:`~problems.mocap.formats.joint_centres.pelvis_frame`, as
R = [x y z] columns and t = origin). All positions are metres in any right-handed world
frame; a pose with a NaN gives NaN there and is left out of the fits.

* :func:`score` - the symmetrical centre of rotation estimation (SCoRE) of Ehrig, Taylor,
  Duda and Heller (2006), "A survey of formal methods for determining the centre of rotation
  of ball joints", J. Biomech. 39:2798-2809: the joint centre is a point fixed in both
  segments, c_p in the parent's frame and c_c in the child's, found by linear least squares
  min sum_k |R_p,k c_p + t_p,k - (R_c,k c_c + t_c,k)|^2 over the frames k; the centre in
  frame k is the mean of the two images. ("Symmetrical": both segments move, neither is
  taken as fixed.)
* :func:`score_bilateral` - SCoRE for both hips at once with the hip centres mirror images
  of each other in an anatomical pelvis frame (x anterior, y superior, z right): right
  (a, b, c), left (a, b, -c); the thigh-frame points stay free.
* :func:`sphere_centre` - the classic sphere fit (pivoting; e.g. Gamage and Lasenby 2002,
  "New least squares solutions for estimating the average centre of rotation and the axis
  of rotation", J. Biomech. 35:87-93, here their algebraic form without the bias
  correction): the child's markers expressed in the parent's frame move on spheres about
  the centre, c and the squared radii from the linear least squares of
  |p_ik|^2 = 2 p_ik . c + (r_i^2 - |c|^2).

All need rotation about more than one axis: along an axis the segments only rotate about,
the centre is not determined. Each returns the condition number of its least-squares
matrix, which says how well (walking, mostly flexion, gives ~25-45 for the hip).
"""

from __future__ import annotations

import numpy as np

from problems.mocap.formats.joint_centres import rigid_fit

Pose = tuple[np.ndarray, np.ndarray]
"""(R (T, 3, 3) local-to-world rotations, t (T, 3) origins)."""


def cluster_poses(cluster: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rigid poses (R (T, 3, 3), t (T, 3)) of a marker cluster (T, n, 3), n >= 3, relative to
    its shape in its first complete frame (the cluster's own frame), and the (T,) mask of
    complete frames (R, t are NaN elsewhere)."""
    ok = np.all(np.isfinite(cluster), axis=(1, 2))
    if not ok.any():
        raise ValueError("the cluster is never complete")
    reference = cluster[np.flatnonzero(ok)[0]]
    R = np.full((len(cluster), 3, 3), np.nan)
    t = np.full((len(cluster), 3), np.nan)
    for k in np.flatnonzero(ok):
        R[k], t[k] = rigid_fit(reference, cluster[k])
    return R, t, ok


def _finite(R: np.ndarray) -> np.ndarray:
    return np.all(np.isfinite(R), axis=(1, 2))


def _condition(A: np.ndarray) -> float:
    singular = np.linalg.svd(A, compute_uv=False)
    return float(singular[0] / singular[-1])


def _at(pose: Pose, local: np.ndarray) -> np.ndarray:
    R, t = pose
    return np.einsum("tij,j->ti", R, local) + t


def score(parent: Pose, child: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """SCoRE (see the module docstring) from the parent's and child's poses over the frames
    where both are finite. Returns the centre's trajectory (T, 3) (NaN where a pose is), its
    coordinates in the parent's and the child's frame (3,) each, and the condition number."""
    (Rp, tp), (Rc, tc) = parent, child
    ok = _finite(Rp) & _finite(Rc)
    A = np.concatenate([Rp[ok], -Rc[ok]], axis=2).reshape(-1, 6)
    b = (tc[ok] - tp[ok]).reshape(-1)
    x = np.linalg.lstsq(A, b, rcond=None)[0]
    centre = 0.5 * (_at(parent, x[:3]) + _at(child, x[3:]))
    return centre, x[:3], x[3:], _condition(A)


def score_bilateral(pelvis: Pose, right: Pose, left: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """SCoRE of both hips with mirror-symmetric centres in the anatomical ``pelvis`` frame
    (x anterior, y superior, z right; see the module docstring), over the frames where all
    three poses are finite. Returns the right and left centres (T, 3), the right centre's
    pelvis-frame coordinates (3,) (the left's is it with z negated) and the condition number."""
    (Rp, tp), (Rr, tr), (Rl, tl) = pelvis, right, left
    ok = _finite(Rp) & _finite(Rr) & _finite(Rl)
    n = 3 * int(ok.sum())
    mirror = np.diag([1.0, 1.0, -1.0])
    A = np.zeros((2 * n, 9))
    A[:n, :3] = Rp[ok].reshape(-1, 3)
    A[:n, 3:6] = -Rr[ok].reshape(-1, 3)
    A[n:, :3] = (Rp[ok] @ mirror).reshape(-1, 3)
    A[n:, 6:9] = -Rl[ok].reshape(-1, 3)
    b = np.concatenate([(tr[ok] - tp[ok]).reshape(-1), (tl[ok] - tp[ok]).reshape(-1)])
    x = np.linalg.lstsq(A, b, rcond=None)[0]
    r_hip = 0.5 * (_at(pelvis, x[:3]) + _at(right, x[3:6]))
    l_hip = 0.5 * (_at(pelvis, mirror @ x[:3]) + _at(left, x[6:9]))
    return r_hip, l_hip, x[:3], _condition(A)


def sphere_centre(parent: Pose, markers: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The sphere fit of the module docstring: the child's ``markers`` (T, n, 3) in the
    world, the ``parent``'s poses. Uses the frames where the pose and every marker are
    finite. Returns the centre's trajectory (T, 3), its parent-frame coordinates (3,) and
    the condition number."""
    R, t = parent
    ok = _finite(R) & np.all(np.isfinite(markers), axis=(1, 2))
    local = np.einsum("tji,tnj->tni", R[ok], markers[ok] - t[ok][:, None])  # R^T (p - t)
    K, n, _ = local.shape
    A = np.zeros((K, n, 3 + n))
    A[:, :, :3] = 2.0 * local
    A[:, np.arange(n), 3 + np.arange(n)] = 1.0
    A = A.reshape(-1, 3 + n)
    b = np.sum(local ** 2, axis=2).reshape(-1)
    c = np.linalg.lstsq(A, b, rcond=None)[0][:3]
    return _at(parent, c), c, _condition(A)
