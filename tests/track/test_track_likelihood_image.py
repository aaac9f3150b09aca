"""The image likelihood on a synthetic render: it ranks the true pose above displaced ones,
its flow term prefers the true motion, and it looks only at pixels inside the body."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy import stats

from problems.mocap.motion_file import read_motion
from problems.track.background import (BackgroundModel, GaussianMixture, body_mask, features,
                                       foreground_overlap)
from problems.track.body_shape import BodyShape
from problems.track.flow import GridFlow, student_t_logpdf
from problems.track.likelihood_image import (ImageLikelihood, MultiCameraLikelihood, VideoFrames,
                                             fit_foreground)
from problems.track.render import background_texture, default_camera, render_frames, truth, write_video

WALK = Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5"
FIRST, COUNT = 40, 8


def _clip(m, frames):
    return replace(m, positions=m.positions[frames], confidence=None, reference_positions=None)


@pytest.fixture(scope="module")
def scene():
    m = read_motion(WALK)
    cam = default_camera(m)
    background = BackgroundModel.fit(list(render_frames(_clip(m, slice(None, None, 30)), cam,
                                                        np.random.default_rng(1))), max_samples=50_000)
    frames = list(render_frames(_clip(m, slice(FIRST, FIRST + COUNT)), cam, np.random.default_rng(2)))
    X = truth(m)[FIRST:FIRST + COUNT]
    body = BodyShape(m.names, m.subject.height_m)
    fg = fit_foreground(frames[:1], X[:1], m.names, cam, body, background)  # "hand labelled" first frame
    return dict(m=m, cam=cam, bg=background, frames=frames, X=X, body=body, fg=fg)


def _image_plane_shifts(cam, radius):
    angles = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    return np.array([radius * (np.cos(a) * cam.R[0] + np.sin(a) * cam.R[1]) for a in angles])


def test_flow_recovers_a_translation():
    texture = background_texture((320, 240), seed=3)
    shifted = np.roll(texture, (-1, 2), axis=(0, 1))  # content moves 2 px right, 1 px up
    flow = GridFlow.measure(shifted, texture, cell=8)
    inner = flow.flow[3:-3, 3:-3].reshape(-1, 2)  # away from the wrapped border
    np.testing.assert_allclose(np.median(inner, axis=0), [-2.0, 1.0], atol=0.05)  # backward flow
    assert np.mean(np.all(np.abs(inner - [-2.0, 1.0]) < 0.25, axis=1)) > 0.9
    # covariance: never below the floor, larger in flat cells
    assert np.all(flow.log_det >= 2 * math.log(0.5 ** 2) - 1e-9)
    flat = GridFlow.measure(np.full_like(texture, 128), np.full_like(texture, 128), cell=8)
    assert np.all(flat.log_det > flow.log_det.max())


def test_student_t_is_3_20():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(2, 2))
    cov = A @ A.T + 0.5 * np.eye(2)
    p, mu = rng.normal(size=(10, 2)), np.array([0.3, -0.2])
    ours = student_t_logpdf(p, mu, np.linalg.inv(cov), np.log(np.linalg.det(cov)))
    # (3.20)'s constant c for n = 2: log Gamma(2) - log Gamma(1) - log(2 pi)
    ref = stats.multivariate_t(loc=mu, shape=cov, df=2).logpdf(p) + math.log(2 * math.pi)
    np.testing.assert_allclose(ours, ref, rtol=1e-12)


def test_mixture_recovers_three_components():
    rng = np.random.default_rng(0)
    means = np.array([[0.2, 0.2, 0.2, 0, 0], [0.8, 0.3, 0.1, 0.05, 0], [0.4, 0.9, 0.6, 0, -0.05]])
    x = np.concatenate([mu + 0.02 * rng.normal(size=(n, 5)) for mu, n in zip(means, (300, 500, 200))])
    gmm = GaussianMixture.fit(x, seed=1)
    order = np.argsort(gmm.means[:, 0])
    np.testing.assert_allclose(gmm.means[order], means[[0, 2, 1]], atol=0.005)
    np.testing.assert_allclose(np.sort(gmm.weights), [0.2, 0.3, 0.5], atol=0.01)


def test_background_model_and_foreground_overlap(scene):
    bg, cam, frames, X, body, names = scene["bg"], scene["cam"], scene["frames"], scene["X"], scene["body"], scene["m"].names
    clean = features(background_texture(cam.image_size))
    mask0 = body_mask(cam, body, X[0], names)
    # the median of 7 frames with the person elsewhere is the clean background
    assert np.abs(bg.mean[..., :3] - clean[..., :3])[~mask0].max() < 0.03
    # sensor noise 3 grey levels, plus the error of a median of the other 6 frames
    # (variance pi / (2 * 6) of a sample's for a Gaussian); 8-bit rounding adds 1/12 level^2
    expected = math.sqrt((3 ** 2 + 1 / 12) * (1 + math.pi / 12)) / 255
    np.testing.assert_allclose(np.sqrt(np.diag(bg.cov)[:3]), expected, rtol=0.05)
    fg = bg.foreground_mask(frames[0])
    # false alarms away from the body
    near = cv2.dilate(mask0.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert fg[~near].mean() < 0.002
    overlap = foreground_overlap(fg, cam, body, X[0], names)
    moved = foreground_overlap(fg, cam, body, X[0] + 0.3 * cam.R[0], names)
    assert overlap > 0.95 and moved < 0.5, (overlap, moved)


def test_foreground_mask_is_the_silhouette_without_a_rim(scene):
    """The mask is the rendered body: no rim of blurred-gradient pixels around it (with the
    5 channels ~60 % of the body's area was rim, its bottom 3 px low), few pixels missed."""
    bg, cam, frames, X, body, names = scene["bg"], scene["cam"], scene["frames"], scene["X"], scene["body"], scene["m"].names
    for k in (0, 3, 6):
        fg, mask = bg.foreground_mask(frames[k]), body_mask(cam, body, X[k], names)
        area = mask.sum()
        assert (fg & ~mask).sum() < 0.01 * area and (mask & ~fg).sum() < 0.02 * area, ((fg & ~mask).sum(), area)
        assert np.nonzero(fg)[0].max() == np.nonzero(mask)[0].max()  # the blob's bottom: the feet's


def test_true_pose_ranks_above_displaced_poses(scene):
    cam, X, names = scene["cam"], scene["X"], scene["m"].names
    lik = ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"])
    for k in (3, 6):
        for radius in (0.05, 0.10):
            shifts = np.concatenate([np.zeros((1, 3)), _image_plane_shifts(cam, radius)])
            poses, before = X[k][None] + shifts[:, None], X[k - 1][None] + shifts[:, None]
            for previous in (None, before):
                ll = lik.log_likelihood(k, poses, names, previous=previous)
                assert ll[0] > ll[1:].max(), (k, radius, previous is None, ll[0] - ll[1:])
    # per-joint perturbations (5 cm per coordinate)
    rng = np.random.default_rng(0)
    noisy = X[6][None] + rng.normal(0, 0.05, (100, len(names), 3))
    ll = lik.log_likelihood(6, np.concatenate([X[6][None], noisy]), names)
    assert np.all(ll[1:] < ll[0])


def test_flow_term_prefers_the_true_motion(scene):
    cam, X, names = scene["cam"], scene["X"], scene["m"].names
    lik = ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"], flow_weight=1.0)
    k = 5
    shifts = np.concatenate([np.zeros((1, 3)), _image_plane_shifts(cam, 0.05)])
    current = np.repeat(X[k][None], len(shifts), axis=0)  # same pose now: same appearance term
    ll = lik.log_likelihood(k, current, names, previous=X[k - 1][None] + shifts[:, None])
    assert ll[0] > ll[1:].max()
    no_flow = ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"], flow_weight=0.0)
    flat = no_flow.log_likelihood(k, current, names, previous=X[k - 1][None] + shifts[:, None])
    np.testing.assert_allclose(flat, flat[0], rtol=1e-12)


def test_only_pixels_inside_the_body_are_evaluated(scene):
    cam, X, names, body = scene["cam"], scene["X"], scene["m"].names, scene["body"]
    rng = np.random.default_rng(4)
    k = 4
    poses = X[k][None] + rng.normal(0, 0.03, (20, 1, 3))
    lik = ImageLikelihood(scene["frames"], cam, body, scene["bg"], scene["fg"], flow_weight=0.0)
    ll = lik.log_likelihood(k, poses, names)
    points = lik.last_points
    union = np.zeros(cam.image_size[::-1], bool)
    for pose in poses:
        union |= body_mask(cam, body, pose, names)
    inside = union[points[:, 1].astype(int), points[:, 0].astype(int)]
    assert len(points) > 100 and inside.mean() > 0.98  # quads lie within the hulls up to sampling
    # scramble every pixel farther than 6 px (the reach of the blur + Sobel) from an evaluated point
    near = np.zeros(union.shape, np.uint8)
    near[points[:, 1].astype(int), points[:, 0].astype(int)] = 1
    near = cv2.dilate(near, np.ones((13, 13), np.uint8)).astype(bool)
    frames = [f.copy() for f in scene["frames"]]
    frames[k][~near] = rng.integers(0, 256, (int((~near).sum()), 3), dtype=np.uint8)
    scrambled = ImageLikelihood(frames, cam, body, scene["bg"], scene["fg"], flow_weight=0.0)
    np.testing.assert_array_equal(scrambled.log_likelihood(k, poses, names), ll)
    assert near.mean() < 0.1


def test_cameras_sum_and_video_reader(scene, tmp_path, capfd):
    cam, X, names = scene["cam"], scene["X"], scene["m"].names
    path = tmp_path / "clip.mp4"
    write_video(path, iter(scene["frames"]), 30.0, cam.image_size)
    video = VideoFrames(path)
    assert video.n_frames == COUNT and video.image_size == cam.image_size
    assert np.abs(video[2].astype(int) - scene["frames"][2]).mean() < 6  # lossy codec
    one = ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"])
    other = ImageLikelihood(video, cam, scene["body"], scene["bg"], scene["fg"])
    poses = X[2][None] + np.random.default_rng(0).normal(0, 0.03, (5, 1, 3))
    both = MultiCameraLikelihood([one, other]).log_likelihood(2, poses, names, previous=poses)
    np.testing.assert_allclose(both, one.log_likelihood(2, poses, names, previous=poses)
                               + other.log_likelihood(2, poses, names, previous=poses), rtol=1e-12)
    video.close()
    (tmp_path / "bad.mp4").write_bytes(b"not a video at all")
    (tmp_path / "cut.mp4").write_bytes(path.read_bytes()[:5000])  # no index: FFmpeg complains on fd 2
    capfd.readouterr()
    for bad in ("bad.mp4", "cut.mp4", "none.mp4"):
        with pytest.raises(ValueError, match="cannot read video") as info:
            VideoFrames(tmp_path / bad)
        assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""  # the C libraries' messages are silenced


def test_from_video_builds_the_same_kind_of_likelihood(scene):
    cam, X, names = scene["cam"], scene["X"], scene["m"].names
    lik = ImageLikelihood.from_video(scene["frames"], cam, scene["body"], X[0], names, background_frames=8)
    shifts = np.concatenate([np.zeros((1, 3)), _image_plane_shifts(cam, 0.10)])
    ll = lik.log_likelihood(0, X[0][None] + shifts[:, None], names)
    # a background from 8 frames of a 0.27 s clip still holds the person: weaker, but the truth wins
    assert ll[0] > ll[1:].max()


def test_outline_points_count_with_their_coverage(scene):
    """A grid point on a part's outline counts with the covered fraction of its pixel:
    clip(d / edge_px + 1/2, 0, 1) at signed distance d inside the side (and the same at the
    ends); the nearer part is the visible one; edge_px must be positive."""
    lik = ImageLikelihood(scene["frames"], scene["cam"], scene["body"], scene["bg"], scene["fg"], edge_px=1.0)
    q = np.zeros((1, 2, 2, 2))
    q[0, 0] = [[100.0, 100.0], [200.0, 100.0]]  # a horizontal part, half-width 10 px
    q[0, 1] = [[150.0, 60.0], [150.0, 140.0]]  # a vertical one behind it, half-width 5 px
    w = np.array([[[10.0, 10.0], [5.0, 5.0]]])
    z = np.array([[[4.0, 4.0], [5.0, 5.0]]])
    inside = np.array([1.0, 0.5, 0.0, -0.25, -0.6, -1.0])
    grid = np.concatenate([np.stack([np.full(6, 120.0), 110.0 - inside], 1),  # across the side
                           np.stack([200.0 - inside, np.full(6, 100.0)], 1),  # beyond the end
                           [[150.0, 100.0], [150.0, 130.0]]])  # both parts; the vertical one only
    vis, tau, lam, cover = lik._visibility(grid, q, w, z)
    expected = np.clip(inside + 0.5, 0, 1)
    np.testing.assert_allclose(cover[0, :12], np.concatenate([expected, expected]), atol=5e-5)  # float32
    np.testing.assert_array_equal(vis[0, :12], np.where(np.concatenate([expected, expected]) > 0, 0, -1))
    assert vis[0, 12] == 0 and vis[0, 13] == 1 and cover[0, 13] == 1.0
    np.testing.assert_allclose([tau[0, 13], lam[0, 0], lam[0, 3]], [70 / 80, 0.9, 1.0], atol=1e-6)  # clipped to the side
    with pytest.raises(ValueError, match="edge_px"):
        ImageLikelihood(scene["frames"], scene["cam"], scene["body"], scene["bg"], scene["fg"], edge_px=0.0)


def test_likelihood_profiles_peak_at_the_truth(scene):
    """likelihood_check.profiles on the exact render: the rigid moves of the true pose
    peak at it (lateral, vertical, heading within one grid step), joints no part uses are flat."""
    from problems.track.likelihood_check import profiles

    lik = ImageLikelihood(scene["frames"], scene["cam"], scene["body"], scene["bg"], scene["fg"])
    lines = profiles(lik, scene["cam"], scene["X"][:3], scene["m"].names, steps=5, joints=("lumbar",))
    by = {line.split(":")[0]: line for line in lines}
    for kind in ("lateral (m)", "vertical (m)", "heading (deg)"):
        assert "maximum at +0.000" in by[f"profile {kind}"], by[f"profile {kind}"]
    assert by["profile joint lumbar"].count("flat") == 3  # the torso runs pelvis-neck


def test_a_body_on_background_pays_the_background_log_ratio(scene):
    """Grid points are compared with the background model at their own pixel (the cell
    centre): a body moved off the person onto the background pays ~-20 per grid point and
    part (the 1 % outlier floor of the foreground density against the tight background),
    so the log-likelihood falls steadily as the body leaves the silhouette. (The background
    was once read at the grid index taken as a pixel, near the image's top-left corner: an
    off-person body then scored about 0, a plateau.)"""
    cam, X, names, body = scene["cam"], scene["X"], scene["m"].names, scene["body"]
    lik = ImageLikelihood(scene["frames"], cam, body, scene["bg"], scene["fg"], flow_weight=0.0)
    shifts = np.array([0.0, 0.1, 0.2, 0.3, 0.6])[:, None] * cam.R[0]  # along the image's x axis, m
    ll = lik.log_likelihood(3, X[3][None] + shifts[:, None], names)
    assert np.all(np.diff(ll) < -20), ll
    alone = lik.log_likelihood(3, X[3][None] + shifts[-1], names)[0]  # one particle: weights 1 / its own areas
    assert alone < -10 * len(body.parts), (alone, len(body.parts))


def test_sole_term_adds_the_silhouette_bottom_and_prefers_the_true_depth(scene):
    from problems.track.sole import sole_log_likelihood

    cam, names, X = scene["cam"], scene["m"].names, scene["X"]
    plain = ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"], flow_weight=0.0)
    sole = ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"], flow_weight=0.0,
                           sole_sd_px=2.0)
    depth = cam.R[2] * np.array([1.0, 1.0, 0.0])
    depth /= np.linalg.norm(depth)  # along the ground, away from the camera
    poses = np.stack([X[3] + d * depth for d in (0.0, -0.3, 0.3)])  # the truth, 0.3 m nearer, 0.3 m farther
    feet = [i for i, p in enumerate(scene["body"].parts) if p.group == "feet"]
    q, w, _ = scene["body"].quads(cam, poses, names)
    extra = sole_log_likelihood(q, w, feet, scene["bg"].foreground_mask(scene["frames"][3]), 2.0)
    np.testing.assert_allclose(sole.log_likelihood(3, poses, names) - plain.log_likelihood(3, poses, names), extra,
                               atol=1e-9)
    assert extra[0] > extra[1] + 1.0 and extra[0] > extra[2] + 1.0  # a 0.3 m depth error moves the soles > 2 px


def test_group_weights_scale_their_parts_terms_linearly(scene):
    cam, names, X = scene["cam"], scene["m"].names, scene["X"]
    poses = np.stack([X[2], X[2] + 0.05 * cam.R[0]])
    lik = {g: ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"], flow_weight=0.0,
                              group_weights=None if g == 1 else {"torso": g}).log_likelihood(2, poses, names)
           for g in (1, 2, 3)}
    np.testing.assert_allclose(lik[3] - lik[1], 2 * (lik[2] - lik[1]), rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(lik[2] - lik[1]) > 1e-3)  # the torso contributes
    with pytest.raises(ValueError, match="group"):
        ImageLikelihood(scene["frames"], cam, scene["body"], scene["bg"], scene["fg"], group_weights={"wings": 2.0})


def _two_people(scene) -> tuple[list[np.ndarray], tuple[float, float, float, float], np.ndarray]:
    """Frames 0-3 with his pixels pasted 1 m to the side (d, m, world), and a box around him on frame 0."""
    cam, X, body, names, frames = scene["cam"], scene["X"], scene["body"], scene["m"].names, scene["frames"]
    d = 1.0 * cam.R[0]
    shift = np.round(cam.project(X[0][0] + d) - cam.project(X[0][0])).astype(int)
    two = []
    for k, frame in enumerate(frames[:4]):
        v, u = np.nonzero(body_mask(cam, body, X[k], names))
        copy = frame.copy()
        copy[v + shift[1], u + shift[0]] = frame[v, u]
        two.append(copy)
    v, u = np.nonzero(body_mask(cam, body, X[0], names))  # a box that holds him centred on his centroid
    du, dv = np.abs(u - u.mean()).max() + 6, np.abs(v - v.mean()).max() + 6
    return two, (u.mean() - du, v.mean() - dv, u.mean() + du, v.mean() + dv), d


def test_identity_gate_keeps_the_sole_term_in_his_window(scene):
    """With ``follow_box`` and ``sole_gate`` the sole term looks for the silhouette's bottom in his window only: on
    the two-person frames a body 0.3 m too far on the other person gets no sole evidence (0),
    ungated the same as 0.3 m too far on him; on him the term is the same gated or not."""
    cam, X, body, names = scene["cam"], scene["X"], scene["body"], scene["m"].names
    two, box, d = _two_people(scene)
    far = 0.3 * cam.R[2] * np.array([1.0, 1.0, 0.0]) / np.linalg.norm(cam.R[2][:2])  # along the ground
    poses = np.stack([X[2] + far, X[2] + d + far])
    sole = {}
    for gate in (None, box):
        with_sole, without = (ImageLikelihood(two, cam, body, scene["bg"], scene["fg"], flow_weight=0.0,
                                              follow_box=gate, sole_sd_px=px, sole_gate=True) for px in (2.0, 0.0))
        sole[gate is None] = with_sole.log_likelihood(2, poses, names) - without.log_likelihood(2, poses, names)
    assert sole[True][0] < -1.0  # 0.3 m too far: the soles > 2 px above the silhouette's bottom
    assert sole[True][1] == pytest.approx(sole[True][0], abs=0.05)  # ungated: the copy's soles as his
    assert sole[False][1] == 0.0  # gated: the other one has no evidence
    assert sole[False][0] == pytest.approx(sole[True][0], abs=1e-9)  # on him: unchanged


def test_identity_gate_gives_another_person_no_reward(scene):
    """Two people of the same appearance, 1 m apart (the body's pixels pasted 1 m to the
    side): without ``follow_box`` the pose on the other one scores like the truth; with the
    gate following the person's window from a box around him on frame 0, the truth's score is
    unchanged and the other one's falls to about 0 (no reward, no penalty)."""
    cam, X, body, names = scene["cam"], scene["X"], scene["body"], scene["m"].names
    two, box, d = _two_people(scene)
    free = ImageLikelihood(two, cam, body, scene["bg"], scene["fg"])
    gated = ImageLikelihood(two, cam, body, scene["bg"], scene["fg"], follow_box=box)
    for k in (1, 3):
        poses, before = np.stack([X[k], X[k] + d]), np.stack([X[k - 1], X[k - 1] + d])
        a, b = free.log_likelihood(k, poses, names, before), gated.log_likelihood(k, poses, names, before)
        assert a[0] > 100 and abs(a[1] - a[0]) < 0.05 * a[0], a  # the copy is as good as him
        assert b[0] == a[0] and abs(b[1]) < 0.02 * a[0], b
