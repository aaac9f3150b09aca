"""The Gauss-Newton (Laplace) independence move (``problems.track.laplace``) and the keypoint
residuals it linearises.

* Linear-Gaussian case (a 2-DOF transition N(b, s^2) times a Gaussian likelihood linear in
  the DOFs, one DOF held): the linearised target is exact, so every proposal is accepted
  (rate 1) and one move turns any start into draws of the conjugate posterior (mean and
  sd within 5 standard errors), the held DOF unchanged.
* Non-linear Student-t case (1 DOF, residual (v + sin v - 0.7) / 0.3, nu = 2, linearised
  at a fixed wrong point): started at exact draws of the target (inverse CDF on a grid),
  30 moves leave it invariant (mean and sd within 5 standard errors); the MH correction is
  what makes this hold.
* ``KeypointLikelihood.residuals``: d log p = -sum w e de, checked against central
  differences of ``log_likelihood`` along a random direction of the joints (rtol 1e-4).
"""

from __future__ import annotations

import numpy as np

from problems.track.laplace import laplace_move
from problems.track.likelihood_keypoints import KeypointLikelihood
from problems.mocap.keypoints import Keypoints
from problems.track.render import default_camera


def _gaussian_lp(base: np.ndarray, scale: np.ndarray):
    return lambda v: -0.5 * np.sum(((v - base) / scale) ** 2, axis=1)


def test_linear_gaussian_move_is_exact_and_always_accepted() -> None:
    rng = np.random.default_rng(0)
    n = 20000
    base, scale = np.tile([0.3, -1.0], (n, 1)), np.tile([1.0, 0.5], (n, 1))
    a, y, r = np.array([2.0, 0.0]), 1.0, 0.5  # likelihood N(y; a . v, r^2): only v_0 is seen

    def residuals(v: np.ndarray, rows: np.ndarray):
        e = ((v @ a - y) / r)[:, None]
        return e, np.ones_like(e)

    evaluate = lambda v, rows: -0.5 * residuals(v, rows)[0][:, 0] ** 2  # noqa: E731
    movable = np.tile([True, False], (n, 1))
    value = np.tile([5.0, 7.0], (n, 1))  # far from the posterior; v_1 held at 7
    log_g = evaluate(value, None)
    new, _, rate = laplace_move(value, base, scale, movable, _gaussian_lp(base, scale), log_g, 1.0, evaluate,
                                residuals, np.zeros((n, 2)), True, rng)
    assert rate == 1.0
    assert np.all(new[:, 1] == 7.0)
    precision = 1.0 / scale[0, 0] ** 2 + a[0] ** 2 / r ** 2
    mean, sd = (base[0, 0] / scale[0, 0] ** 2 + a[0] * y / r ** 2) / precision, precision ** -0.5
    assert abs(new[:, 0].mean() - mean) < 5 * sd / np.sqrt(n), (new[:, 0].mean(), mean)
    assert abs(new[:, 0].std() - sd) < 5 * sd / np.sqrt(2 * n), (new[:, 0].std(), sd)


def test_nonlinear_student_t_target_is_invariant() -> None:
    rng = np.random.default_rng(1)
    n, nu = 20000, 2.0
    e_of = lambda v: (v + np.sin(v) - 0.7) / 0.3  # noqa: E731
    log_t = lambda v: -(nu + 2) / 2 * np.log1p(e_of(v) ** 2 / nu)  # noqa: E731
    grid = np.linspace(-6, 6, 200001)
    density = np.exp(-0.5 * grid ** 2 + log_t(grid))
    cdf = np.cumsum(density)
    cdf /= cdf[-1]
    exact_mean = np.sum(grid * density) / density.sum()
    exact_sd = np.sqrt(np.sum((grid - exact_mean) ** 2 * density) / density.sum())
    value = np.interp(rng.random(n), cdf, grid)[:, None]

    def residuals(v: np.ndarray, rows: np.ndarray):
        e = e_of(v[:, 0])[:, None]
        return e, (nu + 2) / (nu + e ** 2)

    evaluate = lambda v, rows: log_t(v[:, 0])  # noqa: E731
    base, scale = np.zeros((n, 1)), np.ones((n, 1))
    log_g = evaluate(value, None)
    rates = []
    for _ in range(30):
        value, log_g, rate = laplace_move(value, base, scale, np.ones((n, 1), bool), _gaussian_lp(base, scale),
                                          log_g, 1.0, evaluate, residuals, np.full((n, 1), -0.3), True, rng)
        rates.append(rate)
    assert 0.2 < np.mean(rates) < 1.0, np.mean(rates)
    assert abs(value.mean() - exact_mean) < 5 * exact_sd / np.sqrt(n), (value.mean(), exact_mean)
    assert abs(value.std() - exact_sd) < 5 * exact_sd / np.sqrt(2 * n), (value.std(), exact_sd)


def test_keypoint_residuals_give_the_exact_gradient() -> None:
    rng = np.random.default_rng(2)
    from problems.mocap.motion_file import read_motion
    from problems.track.synthetic_clips import CLIPS

    motion = read_motion(CLIPS["walk"])
    camera = default_camera(motion)
    names = tuple(motion.names)
    truth = np.asarray(motion.positions)[:1]
    pixels = camera.project(truth) + rng.normal(0, 3.0, truth.shape[:2] + (2,))
    kp = Keypoints(fps=motion.fps, image_size=camera.image_size, names=names, positions=pixels,
                   confidence=rng.uniform(0.5, 1.0, truth.shape[:2]))
    lik = KeypointLikelihood([(kp, camera)], sigma_px=4.0)
    joints = truth + rng.normal(0, 0.02, (5,) + truth.shape[1:])
    direction = rng.standard_normal(joints.shape)
    h = 1e-6
    numeric = (lik.log_likelihood(0, joints + h * direction, names)
               - lik.log_likelihood(0, joints - h * direction, names)) / (2 * h)
    e, w = lik.residuals(0, joints, names)
    de = (lik.residuals(0, joints + h * direction, names)[0] - lik.residuals(0, joints - h * direction, names)[0]) / (2 * h)
    analytic = -np.sum(w * e * de, axis=1)
    assert np.allclose(analytic, numeric, rtol=1e-4, atol=1e-6), (analytic, numeric)
