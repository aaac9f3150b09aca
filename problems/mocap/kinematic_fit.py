"""Kinematic fitting: a motion file's joint positions -> a pose sequence of the 12-part body.

``fit_motion(motion)`` finds the whole pose sequence ``q_{1:T}`` of
:class:`dynamics.body3d.Body3D` (35 coordinates per frame: root position, root and ball-joint
quaternions, hinge angles) whose landmarks best match the observed joint positions, in one
sparse NLP solved by IPOPT with exact first and second derivatives (:mod:`ocp.solve`)::

    E(q_{1:T}) = sum_t sum_j w_tj rho(|p_j(q_t) - y_tj|)                    data (robust)
               + 1/2 sum_t sum_k s_k (q_{t+1,k} - 2 q_{t,k} + q_{t-1,k})^2      smoothness
               + sum_t sum_quaternions a (|q|^2 - 1)^2                       norm gauge
               + 1/2 sum_t sum_k eps_k (q_{t,k} - qref_k)^2                  tiny prior

* **Data.** ``w_tj`` is the file's confidence (0 where a point is missing, so missing points
  and whole missing frames simply drop out). ``rho`` is the robust Student-t loss of the
  thesis (6.23), ``rho(r) = (n + 3)/2 log(1 + r^2 / (n sigma^2))`` with n = 150 and
  sigma = 5 mm: quadratic, ``r^2 / (2 sigma^2)``, for residuals below a few cm, logarithmic
  beyond ``sqrt(n) sigma`` = 6 cm, so an outlier's pull is bounded and decays like 1/r (a
  Cauchy loss of scale ``sqrt(n) sigma``; ``robust_scale`` changes that scale at the same
  quadratic part). It is not convex, so the fit runs in two IPOPT solves: first with a wide
  scale (``RELAXED_SCALE_M`` = 0.3 m, nearly least squares, which converges from the
  initial guess), then warm-started with the final scale.
* **Quaternions.** ``Body3D.landmarks`` renormalises its quaternions, so the data term does
  not depend on their norms; the penalty ``a (|q|^2 - 1)^2`` (the thesis' E_q, (6.21)) fixes
  that gauge direction, and the result is renormalised and made hemisphere-continuous
  over time (:func:`dynamics.quaternion.hemisphere_continuous`). The initial guess is
  hemisphere-continuous, and the smoothness term keeps it so during the solve.
* **Smoothness.** Second differences of every coordinate (raw quaternion components,
  metres, radians), weighted by ``s_k = (smoothness * fps)^4 h_k``, where ``h_k`` is the
  data term's stiffness for coordinate k when all the other coordinates adjust
  (``1 / [H^-1]_kk`` for the Gauss-Newton matrix H of all the file's landmarks at a
  generic pose, :func:`_stiffness`; a plain diagonal would over-smooth e.g. the pelvis
  rotation, which the hips and the lumbar joint can counter). For one coordinate this is a
  zero-phase low-pass of gain ``1 / (1 + 16 (smoothness fps)^4 sin^4(pi f / fps))``, about
  ``1 / (1 + (f / f_c)^4)`` with half power at ``f_c = 1 / (2 pi smoothness)``, so
  ``smoothness`` is a time constant in seconds that means the same at every frame rate.
  The default 0.01 s (f_c = 16 Hz) changes a 2 Hz component by 0.02 %, a 5 Hz one by 1 %:
  it does not visibly distort clean data (on the DeepMimic walk it changes the RMS error by
  < 0.1 mm; later stages differentiate q twice, so a stronger default would bias the
  inverse-dynamics forces), while it fills frames with too few observations by discrete
  cubic splines (the minimisers of summed squared second differences) and keeps
  directions the data do not fix (``SMOOTH_FLOOR``) continuous. ``smoothness=0`` turns it
  off. (Smoothing the landmark trajectories instead would make the filter exact for every
  coordinate at once, but its Hessian couples whole neighbouring frames and made each
  IPOPT iteration six times slower.)
* **Prior.** ``eps_k = 1e-8 x`` the mean stiffness, towards the reference pose (identity
  quaternions, zero hinges; not the root): negligible where data exist (< 0.001 mm on the
  synthetic tests), it keeps coordinates the file never observes (e.g. the arms of a file
  without elbows and wrists) at the reference pose instead of leaving the Hessian singular.
* **Outlier gate** (:mod:`problems.mocap.outliers`): observations that break the body's
  rigid links are dropped before the fit.
* **Bounds.** Elbow and knee flexion lie in ``HINGE_FLEX_BOUNDS`` (-20..170 degrees): an
  upper arm twisted by 180 degrees with the elbow bent backwards puts the wrist in the same
  place, and the bound removes that mirror solution (likewise the thigh and knee).
Why one whole-sequence NLP rather than warm-started frame-by-frame solves: missing points
and frames need no special handling (the smoothness term fills them from both sides, not
just from the past), and with exact Hessians the KKT matrix is block-banded (35 x 35 frame
blocks, coupled to two neighbours on each side only through the diagonal smoothness),
which MUMPS factorises in milliseconds: the 191-frame walk takes about 15 IPOPT iterations
and a few seconds.

Segment lengths: :mod:`problems.mocap.lengths`; initial guess: :mod:`problems.mocap.initial_guess`.

``python -m problems.kinematic_fit FILE... [--frames N] [--smoothness S]`` fits each file
and prints the per-joint RMS errors.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

from dynamics.body3d import Body3D
from dynamics.quaternion import hemisphere_continuous
from ocp.layout import Layout
from ocp.solve import NLP, Solution, Solver, SolverOptions
from problems.common.cli import BAD_INPUT, FAILED, Parser
from problems.mocap.initial_guess import HINGE_FLEX_BOUNDS, initial_guess
from problems.mocap.lengths import body_for, estimate_lengths
from problems.mocap.motion import Motion, MotionError
from problems.mocap.motion_file import read_motion
from problems.mocap.outliers import GATE_M, inconsistent_points, rigid_links, without_observations
from problems.mocap.plausibility import check_motion, fit_problem

DEFAULT_SMOOTHNESS_S = 0.01
"""Smoothing time constant (s): half-power frequency 1 / (2 pi 0.01) = 16 Hz."""
STUDENT_DOF = 150.0
"""n of the Student-t data term (thesis (6.23))."""
STUDENT_SIGMA_M = 0.005
"""sigma_e of the Student-t data term (thesis (6.23)), m."""
RELAXED_SCALE_M = 0.3
"""Cauchy scale sqrt(n) sigma (m) of the first, nearly least-squares solve."""
PRIOR_FRACTION = 1e-8
"""Weight of the pull to the reference pose, relative to the mean data curvature."""
MIN_OBSERVED_FRACTION = 0.5
"""A frame is ``observed`` (fitted on its own) when at least this fraction of the file's
joints, and at least 3, have a positive weight."""
SMOOTH_FLOOR = 1e-3
"""Smallest smoothness stiffness, relative to the mean: coordinates the data do not see
are still interpolated smoothly."""
GENERIC_FLEXION = 0.5
"""Elbow and knee angle (rad) of the pose at which the data term's stiffness is evaluated
(bent, so that the twist of the upper arms and thighs is seen)."""


@dataclass(frozen=True, eq=False)
class PoseFit:
    """A fitted pose sequence.

    ``q`` (T, n_q): unit quaternions, hemisphere-continuous over time; ``observed`` (T,):
    the frame had enough observed joints to be fitted on its own (``MIN_OBSERVED_FRACTION``;
    other frames are filled by the smoothness term); ``joint_rms``: for each joint of the
    file, the RMS distance (m) between model landmark and data over the frames where it is
    observed and not rejected; ``rms``: the same over all those points (outliers that pass
    the gate included); ``lengths``: the lengths the body was built with; ``rejected``
    (T, J) bool: observations the outlier gate dropped (:func:`inconsistent_points`);
    ``solutions``: the IPOPT solves (relaxed, final).
    """

    body: Body3D
    t: np.ndarray
    q: np.ndarray
    observed: np.ndarray
    joint_rms: dict[str, float]
    rms: float
    lengths: dict[str, float]
    rejected: np.ndarray | None = None
    solutions: tuple[Solution, ...] = ()

    def landmarks(self) -> np.ndarray:
        """(T, 22, 3) model landmark positions (``body.landmark_names`` order)."""
        P = np.asarray(self.body.landmarks.map(len(self.t))(self.q.T))
        return P.reshape(3, -1, len(self.t), order="F").transpose(2, 1, 0)


def _stiffness(body: Body3D, columns: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """Curvature of the quadratic part of the data term per coordinate of ``q``, with unit
    weights on the landmarks ``columns``, at the reference pose with elbows and knees bent by
    ``GENERIC_FLEXION``: ``(diagonal, effective)``. ``diagonal`` is the Gauss-Newton diagonal
    (coordinate k moved alone); ``effective`` is 1 / [H^-1]_kk for the Gauss-Newton matrix H
    in the body's local chart (rotation vectors, the ``v`` of ``Body3D``), i.e. the stiffness
    of coordinate k when all the others adjust (e.g. the pelvis rotation is weak once the
    hips and the lumbar joint can counter-rotate). Quaternion blocks take 4 x (the mean of
    their three rotation-vector stiffnesses), since a rotation by dtheta changes a unit
    quaternion by |dtheta| / 2; unobservable directions get ~0."""
    c = body.coordinates
    q, v = ca.SX.sym("q", body.n_q), ca.SX.sym("v", body.n_v)
    P = ca.vec(body.landmarks(q)[:, list(columns)])
    jac = ca.Function("landmark_jacobians", [q, v], [ca.jacobian(P, q), ca.jacobian(body.qdot_from_v(q, v), v)])
    q0 = body.reference_q()
    for joint in ("l_elbow", "r_elbow", "l_knee", "r_knee"):
        q0[c.q_index(joint)] = GENERIC_FLEXION
    J_q, G = (np.asarray(m) for m in jac(q0, np.zeros(body.n_v)))
    k = (STUDENT_DOF + 3) / (STUDENT_DOF * STUDENT_SIGMA_M**2)
    diagonal = k * np.sum(J_q**2, axis=0)
    J_v = J_q @ G
    H = k * J_v.T @ J_v
    eps = 1e-9 * np.trace(H) / len(H)
    h_v = 1.0 / np.diag(np.linalg.inv(H + eps * np.eye(len(H))))
    effective = np.zeros(body.n_q)
    effective[0:3] = h_v[0:3]
    effective[3:7] = 4 * np.mean(h_v[3:6])
    for joint in c.ball_joints:
        effective[c.q_index(joint)] = 4 * np.mean(h_v[c.v_index(joint)])
    for joint in c.hinges:
        effective[c.q_index(joint)] = h_v[c.v_index(joint)]
    for o in body.quaternion_offsets:
        diagonal[o : o + 4] = np.mean(diagonal[o + 1 : o + 4])  # the scalar part has none at q0
    return diagonal, effective


@dataclass(frozen=True)
class FitProblem:
    """The whole-sequence NLP of :func:`build` and what its parameters mean: ``p`` = the
    observations (3 J x T, column-major by frame), the weights (J x T) and the Cauchy scale
    (m); ``columns`` are the body landmark indices of the file's joints."""

    nlp: NLP
    columns: tuple[int, ...]
    n_frames: int
    targets: bool = False

    def parameters(self, y: np.ndarray, weights: np.ndarray, scale: float,
                   targets: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """``y`` (T, J, 3) with NaN allowed where ``weights`` (T, J) is 0; ``targets`` (a problem
        built with ``targets=True`` only): (weights (T, n_q), poses (T, n_q)) of the pose targets."""
        y = np.where(weights[:, :, None] > 0, np.nan_to_num(y), 0.0)
        p = [y.reshape(self.n_frames, -1).ravel(), weights.ravel(), [scale]]
        if self.targets:
            p += [np.asarray(targets[0], float).ravel(), np.asarray(targets[1], float).ravel()]
        return np.concatenate(p)


def build(body: Body3D, names: Sequence[str], n_frames: int, fps: float,
          smoothness: float = DEFAULT_SMOOTHNESS_S, targets: bool = False) -> FitProblem:
    """The fitting NLP (module docstring) for ``n_frames`` frames of the joints ``names``;
    ``targets``: plus 1/2 sum_tk u_tk h_k (q_tk - qt_tk)^2, per-frame pose targets ``qt`` with
    weights ``u`` (parameters, :meth:`FitProblem.parameters`) relative to the data's stiffness
    ``h_k`` of the coordinate (``_stiffness``'s effective one: u = 1 holds a coordinate the data do
    not see as firmly as data would)."""
    if not (math.isfinite(smoothness) and smoothness >= 0):
        raise ValueError(f"smoothness must be a finite time in seconds >= 0, got {smoothness!r}")
    T, J, n_q = n_frames, len(names), body.n_q
    columns = tuple(body.landmark_names.index(n) for n in names)
    c = body.coordinates

    qs, ys, ws, scale = ca.SX.sym("q", n_q), ca.SX.sym("y", 3 * J), ca.SX.sym("w", J), ca.SX.sym("c")
    P = body.landmarks(qs)[:, list(columns)]
    r2 = ca.sum1((P - ca.reshape(ys, 3, J)) ** 2).T
    n, sigma2 = STUDENT_DOF, STUDENT_SIGMA_M**2
    # (n+3)/2 log(1 + r^2/(c^2)) scaled so that its quadratic part is r^2 / (2 sigma^2) * (n+3)/n
    # for every scale c (at c = sqrt(n) sigma it is exactly the thesis' (6.23))
    data = ca.dot(ws, (n + 3) / 2 * (scale**2 / (n * sigma2)) * ca.log1p(r2 / scale**2))
    h, h_eff = _stiffness(body, columns)
    h_mean = float(np.mean(h[h > 0]))
    gauge = 0
    for o in body.quaternion_offsets:
        gauge += max(h[o + 1], SMOOTH_FLOOR * h_mean) * (ca.sumsqr(qs[o : o + 4]) - 1) ** 2
    q_ref = body.reference_q()
    prior_w = np.full(n_q, PRIOR_FRACTION * h_mean)
    prior_w[0:7] = 0.0
    prior = 0.5 * ca.dot(ca.DM(prior_w), (qs - ca.DM(q_ref)) ** 2)
    frame = ca.Function("frame_cost", [qs, ys, ws, scale], [data + gauge + prior])

    layout = Layout()
    lower = np.full(n_q, -np.inf)
    upper = np.full(n_q, np.inf)
    for joint in ("l_elbow", "r_elbow", "l_knee", "r_knee"):
        lower[c.q_index(joint)], upper[c.q_index(joint)] = HINGE_FLEX_BOUNDS
    layout.add("q", (T, n_q), np.tile(lower, (T, 1)), np.tile(upper, (T, 1)))
    w, _ = layout.symbols()
    n_base = 3 * J * T + J * T + 1
    p = ca.MX.sym("p", n_base + (2 * n_q * T if targets else 0))
    Q = ca.reshape(w, n_q, T)
    Y = ca.reshape(p[: 3 * J * T], 3 * J, T)
    W = ca.reshape(p[3 * J * T : 3 * J * T + J * T], J, T)
    f = ca.sum2(frame.map(T)(Q, Y, W, p[n_base - 1]))
    if targets:
        U = ca.reshape(p[n_base : n_base + n_q * T], n_q, T)
        QT = ca.reshape(p[n_base + n_q * T :], n_q, T)
        f = f + 0.5 * ca.dot(ca.repmat(ca.DM(np.maximum(h_eff, SMOOTH_FLOOR * np.mean(h_eff))), 1, T) * U, (Q - QT) ** 2)
    if T >= 3 and smoothness > 0:
        s = ca.DM((smoothness * fps) ** 4 * np.maximum(h_eff, SMOOTH_FLOOR * np.mean(h_eff)))
        D2 = Q[:, 2:] - 2 * Q[:, 1:-1] + Q[:, :-2]
        f = f + 0.5 * ca.dot(s, ca.sum2(D2**2))
    nlp = NLP.unconstrained(layout, w, p, f)
    return FitProblem(nlp, columns, T, targets)


def fit_motion(motion: Motion, lengths: Mapping[str, float] | None = None, *,
               smoothness: float = DEFAULT_SMOOTHNESS_S, robust_scale: float | None = None,
               gate: float | None = GATE_M, guess: np.ndarray | None = None,
               options: SolverOptions | None = None, progress: bool = False,
               targets: tuple[np.ndarray, np.ndarray] | None = None) -> PoseFit:
    """Fit the body to every frame of ``motion`` (module docstring).

    Args:
        lengths: body lengths (``BodyParams.lengths`` keys); default :func:`estimate_lengths`.
        smoothness: time constant (s) of the second-difference term; 0 turns it off.
        robust_scale: Cauchy scale (m) of the final solve; default ``sqrt(n) sigma`` of the
            thesis' Student-t (6.1 cm). ``math.inf`` gives plain weighted least squares.
        gate: outlier gate (m) of :func:`inconsistent_points`: observations that break the
            body's rigid links are dropped before the fit; None keeps every observation.
        guess: (T, n_q) starting poses (default :func:`initial_guess`), e.g. a previous fit.
        options: IPOPT settings (default: tol 1e-8, at most 200 iterations per solve).
        progress: print each solve's iterations, time and RMS to stderr.
        targets: (weights (T, n_q), poses (T, n_q)) of per-frame pose targets (:func:`build`'s
            ``targets``; e.g. :mod:`problems.mocap.gap_fill`); None (default): no such term.
    """
    start = time.perf_counter()
    lengths = estimate_lengths(motion) if lengths is None else dict(lengths)
    body = body_for(motion, lengths)
    scale = math.sqrt(STUDENT_DOF) * STUDENT_SIGMA_M if robust_scale is None else float(robust_scale)
    if not scale > 0:
        raise ValueError(f"robust_scale must be positive, got {robust_scale!r}")
    options = options or SolverOptions(tol=1e-8, constraint_tol=1e-8, max_iter=200)
    T = motion.n_frames
    rejected = (np.zeros((T, len(motion.names)), bool) if gate is None
                else inconsistent_points(motion, rigid_links(body), gate))
    motion = without_observations(motion, rejected)
    weights = np.where(motion.present, motion.confidence, 0.0)
    problem = build(body, motion.names, T, motion.fps, smoothness, targets is not None)
    if targets is not None and not all(np.shape(a) == (T, body.n_q) and np.all(np.isfinite(a)) for a in targets):
        raise ValueError(f"targets must be two finite ({T}, {body.n_q}) arrays")
    solver = Solver(problem.nlp, options)
    if guess is None:
        guess = initial_guess(body, motion)
    elif np.shape(guess) != (T, body.n_q) or not np.all(np.isfinite(guess)):
        raise ValueError(f"guess must be a finite ({T}, {body.n_q}) array, got shape {np.shape(guess)}")
    if progress:
        print(f"kinematic fit: {T} frames x {body.n_q} unknowns, {int(rejected.sum())} observations "
              f"rejected by the gate, built in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    solutions = []
    w = np.asarray(guess, float).ravel()
    stages = [min(RELAXED_SCALE_M, 1e6)] if scale < RELAXED_SCALE_M else []
    for c_stage in stages + [min(scale, 1e6)]:
        sol = solver.solve(w, problem.parameters(motion.positions, weights, c_stage, targets))
        solutions.append(sol)
        w = sol.w
        if progress:
            rms = _residuals(body, problem.columns, w.reshape(T, body.n_q), motion.positions, weights)[1]
            print(f"  scale {c_stage:.3f} m: {sol.status}, {sol.iterations} iterations, "
                  f"{sol.wall_time:.1f} s, RMS {1000 * rms:.1f} mm", file=sys.stderr)
    q = body.normalize_q(w.reshape(T, body.n_q))
    for o in body.quaternion_offsets:
        q[:, o : o + 4] = hemisphere_continuous(q[:, o : o + 4])
    joint_rms, rms = _residuals(body, problem.columns, q, motion.positions, weights)
    counts = np.sum(weights > 0, axis=1)
    observed = (counts >= max(3, MIN_OBSERVED_FRACTION * len(motion.names)))
    if progress:
        print(f"  total {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return PoseFit(body, motion.t, q, observed, dict(zip(motion.names, joint_rms)), rms,
                   dict(lengths), rejected, tuple(solutions))


def _residuals(body: Body3D, columns: Sequence[int], q: np.ndarray, y: np.ndarray,
               weights: np.ndarray) -> tuple[list[float], float]:
    T = len(q)
    P = np.asarray(body.landmarks.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    d2 = np.sum((P[:, list(columns)] - y) ** 2, axis=2)
    seen = weights > 0
    per_joint = [float(np.sqrt(np.mean(d2[seen[:, j], j]))) if seen[:, j].any() else math.nan
                 for j in range(len(columns))]
    return per_joint, float(np.sqrt(np.mean(d2[seen])))


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.kinematic_fit",
                    description="Fit the 12-part body to motion files; print per-joint RMS errors.")
    parser.add_argument("files", nargs="+")
    parser.add_argument("--frames", type=int, default=None, help="fit only the first N frames")
    parser.add_argument("--smoothness", type=float, default=DEFAULT_SMOOTHNESS_S,
                        help="smoothing time constant in s (default %(default)s)")
    args = parser.parse_args(argv)
    for path in args.files:
        try:
            motion = read_motion(path)
            if args.frames is not None:
                motion = _first_frames(motion, args.frames)
            check_motion(motion, "fit", path)
            fit = fit_motion(motion, smoothness=args.smoothness, progress=True)
        except (MotionError, ValueError) as error:
            print(f"error: {error}", file=sys.stderr)
            return BAD_INPUT
        problem = fit_problem(fit.rms)
        if problem:
            print(f"{path}: failed: {problem}", file=sys.stderr)
            return FAILED
        joints = ", ".join(f"{n} {1000 * v:.1f}" for n, v in fit.joint_rms.items())
        print(f"{path}: {len(fit.t)} frames, RMS {1000 * fit.rms:.1f} mm; per joint (mm): {joints}")
    return 0


def _first_frames(motion: Motion, n: int) -> Motion:
    if n < 1:
        raise ValueError(f"--frames must be >= 1, got {n}")
    return Motion(motion.fps, motion.up, motion.source, motion.names, motion.positions[:n],
                  motion.confidence[:n], motion.subject, root_relative=motion.root_relative)


if __name__ == "__main__":
    raise SystemExit(main())
