"""The keypoint likelihood: a Student-t that peaks at the true pose, decreases with
displacement, ignores one gross outlier, and sums over cameras."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from problems.mocap.keypoints import Keypoints, write_keypoints
from problems.mocap.motion_file import read_motion
from problems.track.camera import write_camera
from problems.track.likelihood_keypoints import KeypointLikelihood
from problems.track.render import default_camera, render_keypoints, truth

WALK = Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5"


@pytest.fixture(scope="module")
def setup():
    m = read_motion(WALK)
    m = replace(m, positions=m.positions[:5], confidence=None)
    cams = [default_camera(m), default_camera(m, azimuth_deg=30.0)]
    kps = [render_keypoints(m, c, np.random.default_rng(i), noise_px=0.0, dropout=0.0) for i, c in enumerate(cams)]
    return m, cams, kps


def _shifted(X, shifts):
    """Poses (N, J, 3): X translated by each shift (N, 3)."""
    return X[None] + np.asarray(shifts)[:, None, :]


def test_value_is_the_bivariate_student_t(setup):
    m, cams, kps = setup
    lik = KeypointLikelihood([(kps[0], cams[0])], sigma_px=3.0, dof=2.0)
    X = truth(m)[2]
    shifted = _shifted(X, [[0.0, 0.0, 0.05]])
    d = cams[0].project(shifted[0]) - kps[0].positions[2]
    sigma = 3.0 / kps[0].confidence[2]
    expect = sum(stats.multivariate_t(loc=[0, 0], shape=s ** 2 * np.eye(2), df=2).logpdf(r) for r, s in zip(d, sigma))
    assert lik.log_likelihood(2, shifted, m.names)[0] == pytest.approx(expect, rel=1e-12)


def test_maximal_at_truth_and_decreasing_with_displacement(setup):
    m, cams, kps = setup
    lik = KeypointLikelihood([(kps[0], cams[0])])
    X = truth(m)[1]
    rng = np.random.default_rng(3)
    directions = rng.normal(size=(20, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radii = np.array([0.0, 0.01, 0.02, 0.05, 0.1, 0.2])
    ll = np.array([lik.log_likelihood(1, _shifted(X, r * directions), m.names) for r in radii])  # (radii, 20)
    assert np.all(np.diff(ll, axis=0) < 0), ll  # each ray: strictly decreasing outwards
    # per-joint perturbations also lose against the truth
    noisy = X[None] + rng.normal(0, 0.03, (200, len(m.names), 3))
    assert np.all(lik.log_likelihood(1, noisy, m.names) < lik.log_likelihood(1, X[None], m.names)[0])


def test_robust_to_one_outlier(setup):
    m, cams, kps = setup
    kp = kps[0]
    positions = np.array(kp.positions)
    j = m.names.index("l_wrist")
    positions[3, j] += [150.0, -90.0]  # one detection 175 px off
    bad = Keypoints(kp.fps, kp.image_size, kp.names, positions, kp.confidence, camera=kp.camera)
    X = truth(m)[3]
    offsets = np.linspace(-0.1, 0.1, 41)  # 5 mm steps along each world axis
    robust = KeypointLikelihood([(bad, cams[0])])
    for axis in range(3):
        shifts = np.zeros((41, 3))
        shifts[:, axis] = offsets
        best = offsets[np.argmax(robust.log_likelihood(3, _shifted(X, shifts), m.names))]
        assert abs(best) < 1e-12, (axis, best)  # the maximum stays exactly at the truth
    # a Gaussian on the same data (a Student-t with huge nu) is pulled off the truth
    gauss = KeypointLikelihood([(bad, cams[0])], dof=1e8)
    shifts = np.zeros((41, 3))
    shifts[:, 0] = offsets
    assert abs(offsets[np.argmax(gauss.log_likelihood(3, _shifted(X, shifts), m.names))]) >= 0.005


def test_sum_over_cameras_and_missing_keypoints(setup, tmp_path):
    m, cams, kps = setup
    both = KeypointLikelihood(list(zip(kps, cams)))
    X = _shifted(truth(m)[0], np.random.default_rng(0).normal(0, 0.05, (7, 3)))
    singles = [KeypointLikelihood([(k, c)]).log_likelihood(0, X, m.names) for k, c in zip(kps, cams)]
    np.testing.assert_allclose(both.log_likelihood(0, X, m.names), singles[0] + singles[1], rtol=1e-13)
    # a subset of tracked joints and a dropped keypoint: only shared, present keypoints count
    sub = [n for n in m.names if n not in ("l_toe", "r_toe")]
    Xs = X[:, [m.names.index(n) for n in sub]]
    positions = np.array(kps[0].positions)
    positions[0, m.names.index("head")] = np.nan
    kp = Keypoints(kps[0].fps, kps[0].image_size, kps[0].names, positions, kps[0].confidence, camera=kps[0].camera)
    ll = KeypointLikelihood([(kp, cams[0])]).per_camera(0, Xs, sub)[0]
    keep = [n for n in sub if n != "head"]
    kp_keep = Keypoints(kp.fps, kp.image_size, tuple(keep), positions[:, [m.names.index(n) for n in keep]],
                        kp.confidence[:, [m.names.index(n) for n in keep]], camera=kp.camera)
    np.testing.assert_allclose(ll, KeypointLikelihood([(kp_keep, cams[0])]).log_likelihood(0, Xs, sub), rtol=1e-13)
    # files: the camera from the keypoint file or from a camera file give the same values
    write_keypoints(tmp_path / "a.h5", kps[1])
    write_camera(tmp_path / "a.yml", cams[1])
    a = KeypointLikelihood.from_files([tmp_path / "a.h5"]).log_likelihood(0, X, m.names)
    b = KeypointLikelihood.from_files([tmp_path / "a.h5"], [tmp_path / "a.yml"]).log_likelihood(0, X, m.names)
    np.testing.assert_allclose(a, singles[1], rtol=1e-13)
    np.testing.assert_allclose(b, singles[1], rtol=1e-12)
    assert both.n_frames == 5 and math.isclose(both.fps, m.fps)


def test_behind_camera_is_penalised(setup):
    m, cams, kps = setup
    lik = KeypointLikelihood([(kps[0], cams[0])])
    X = truth(m)[0]
    behind = X + 2 * (cams[0].center - X.mean(axis=0))  # mirrored through the camera
    ll = lik.log_likelihood(0, np.stack([X, behind]), m.names)
    assert np.all(np.isfinite(ll)) and ll[1] < ll[0] - 100
