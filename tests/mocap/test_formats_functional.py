"""Functional joint centres (problems.mocap.formats.functional): SCoRE, the bilateral SCoRE
and the sphere fit find a known ball-joint centre exactly, on random motion and on
walking2's own pelvis and thigh motion, and what marker noise does to them on that motion."""

from pathlib import Path

import numpy as np
import pytest

from problems.mocap.formats import functional as fn
from problems.mocap.formats.c3d import read_c3d
from problems.mocap.formats.joint_centres import pelvis_frame

F = Path(__file__).parents[1] / "data" / "formats"


def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _ball_joint(rng, c_parent, T=40):
    """A parent cluster moving at random and a child cluster turning about c_parent (in the
    parent's first-frame shape coordinates) about all three axes: (parent, child, centre)."""
    parent_shape, child_shape = rng.normal(size=(4, 3)) * 0.1, rng.normal(size=(3, 3)) * 0.1 + [0, -0.3, 0]
    parent, child, truth = [], [], []
    for k in range(T):
        Rp, tp = (_rotation(rng), rng.normal(size=3)) if k else (np.eye(3), np.zeros(3))
        centre = Rp @ c_parent + tp
        parent.append(parent_shape @ Rp.T + tp)
        child.append((child_shape - c_parent) @ (Rp @ _rotation(rng)).T + centre)
        truth.append(centre)
    return np.stack(parent), np.stack(child), np.array(truth)


def test_score_finds_a_ball_joint_centre_exactly():
    """SCoRE (Ehrig et al. 2006): the centre comes back exactly in both frames; an incomplete
    frame is NaN and left out."""
    c_parent = np.array([-0.07, -0.08, 0.09])
    parent, child, truth = _ball_joint(np.random.default_rng(11), c_parent)
    child[5, 0] = np.nan
    got, in_parent, _, condition = fn.score(fn.cluster_poses(parent)[:2], fn.cluster_poses(child)[:2])
    assert np.isnan(got[5]).all() and condition < 10
    keep = np.arange(len(truth)) != 5
    np.testing.assert_allclose(got[keep], truth[keep], atol=1e-10)
    np.testing.assert_allclose(in_parent, c_parent, atol=1e-10)


def test_sphere_fit_finds_a_ball_joint_centre_exactly():
    """The sphere fit of the child's markers in the parent's frame: same centre, exactly."""
    c_parent = np.array([0.05, -0.1, 0.08])
    parent, child, truth = _ball_joint(np.random.default_rng(12), c_parent)
    got, in_parent, condition = fn.sphere_centre(fn.cluster_poses(parent)[:2], child)
    np.testing.assert_allclose(in_parent, c_parent, atol=1e-10)
    np.testing.assert_allclose(got, truth, atol=1e-10)
    assert condition < 100


def test_bilateral_score_finds_mirror_hips_exactly():
    """Two thighs turning about mirror-image centres of an anatomical pelvis frame (x
    anterior, y superior, z right): the bilateral SCoRE returns both, exactly."""
    rng = np.random.default_rng(13)
    T, c = 30, np.array([-0.04, -0.11, 0.09])
    Rp = np.stack([_rotation(rng) for _ in range(T)])
    tp = rng.normal(size=(T, 3))
    shapes = {s: rng.normal(size=(3, 3)) * 0.05 + [0.0, -0.2, 0.0] for s in (1, -1)}
    poses, truth = {}, {}
    for s in (1, -1):
        truth[s] = np.einsum("tij,j->ti", Rp, c * [1, 1, s]) + tp
        Rj = Rp @ np.stack([_rotation(rng) for _ in range(T)])
        markers = np.einsum("tij,nj->tni", Rj, shapes[s]) + truth[s][:, None]
        poses[s] = fn.cluster_poses(markers)[:2]
    r_hip, l_hip, in_pelvis, condition = fn.score_bilateral((Rp, tp), poses[1], poses[-1])
    np.testing.assert_allclose(in_pelvis, c, atol=1e-10)
    np.testing.assert_allclose(r_hip, truth[1], atol=1e-10)
    np.testing.assert_allclose(l_hip, truth[-1], atol=1e-10)
    assert condition < 20


@pytest.fixture(scope="module")
def walking2_motion():
    """walking2's anatomical pelvis poses and thigh-cluster poses, and the lab's hips in the
    pelvis frame at the first frame where everything is seen."""
    markers = read_c3d(F / "walking2.c3d", plates=False)[0]
    g = markers.marker
    o, x, y, z = pelvis_frame(g("RASI"), g("LASI"), 0.5 * (g("RPSI") + g("LPSI")))
    pelvis = (np.stack([x, y, z], axis=2), o)
    out = {}
    for s in "RL":
        cluster = np.stack([g(f"{s}TH{i}") for i in (1, 2, 3)], axis=1)
        R, t, ok = fn.cluster_poses(cluster)
        k0 = np.flatnonzero(ok & np.isfinite(g(f"{s}HJC")).all(axis=1))[0]
        c_pelvis = pelvis[0][k0].T @ (g(f"{s}HJC")[k0] - o[k0])
        c_thigh = R[k0].T @ (g(f"{s}HJC")[k0] - t[k0])
        out[s] = (R, t, ok, cluster[np.flatnonzero(ok)[0]], c_pelvis, c_thigh)
    return pelvis, out


def _synthetic_thigh(pelvis, R, ok, shape, c_pelvis, c_thigh, noise, rng):
    """Thigh markers with walking2's own thigh rotations, rigidly about c_pelvis (pelvis
    frame) = c_thigh (thigh frame), plus white noise of std ``noise`` m per coordinate."""
    centre = np.einsum("tij,j->ti", pelvis[0], c_pelvis) + pelvis[1]
    t = centre - np.einsum("tij,j->ti", R, c_thigh)
    markers = np.full((len(R), 3, 3), np.nan)
    markers[ok] = np.einsum("tij,nj->tni", R[ok], shape) + t[ok][:, None]
    markers[ok] += rng.normal(scale=noise, size=markers[ok].shape)
    return markers


def test_walking2_motion_with_a_known_centre(walking2_motion):
    """walking2's pelvis and thigh motion (495 frames), thigh markers moved rigidly about the
    lab's hip centre: SCoRE and the sphere fit return it to 1e-9 m and the bilateral SCoRE
    the mirror pair of its mean. With 1 mm white noise on the thigh markers (the real
    clusters' inter-marker distances vary by 0.9-3.1 mm std) the error is largest along
    the pelvis's lateral axis, about which the hip mostly turns in walking (RMS over 10
    draws: 1.23 / 2.27 mm lateral, 0.25-0.50 mm in the other directions, right / left)."""
    pelvis, sides = walking2_motion
    rng = np.random.default_rng(0)
    poses = {}
    for s, (R, t, ok, shape, c_pelvis, c_thigh) in sides.items():
        markers = _synthetic_thigh(pelvis, R, ok, shape, c_pelvis, c_thigh, 0.0, rng)
        poses[s] = fn.cluster_poses(markers)[:2]
        _, got, _, condition = fn.score(pelvis, poses[s])
        assert np.abs(got - c_pelvis).max() < 1e-9 and 20 < condition < 30
        _, got, condition = fn.sphere_centre(pelvis, markers)
        assert np.abs(got - c_pelvis).max() < 1e-9 and 30 < condition < 60
    mean = 0.5 * (sides["R"][4] + sides["L"][4] * [1, 1, -1])
    # the lab's hips are not mirror images (below), so the bilateral fit lands on their mean
    _, _, got, _ = fn.score_bilateral(pelvis, poses["R"], poses["L"])
    assert np.abs(got - mean).max() < 0.006
    for s, lateral in (("R", 1.23e-3), ("L", 2.27e-3)):
        R, t, ok, shape, c_pelvis, c_thigh = sides[s]
        errors = []
        for seed in range(10):
            markers = _synthetic_thigh(pelvis, R, ok, shape, c_pelvis, c_thigh, 0.001, np.random.default_rng(seed))
            errors.append(fn.score(pelvis, fn.cluster_poses(markers)[:2])[1] - c_pelvis)
        e = np.sqrt(np.mean(np.square(errors), axis=0))  # RMS over 10 noise draws: anterior, superior, lateral
        assert e[2] == pytest.approx(lateral, abs=1e-4) and e[2] > 3.5 * max(e[0], e[1]), (s, e)
