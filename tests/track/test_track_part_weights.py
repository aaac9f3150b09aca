"""Per-part weighting by expected image size (3.22), issue 13 item 3b: w_i = part_weight / A_i
with A_i the part's projected area in grid points, so a part twice as far from the camera
(a quarter of the area) weighs each grid point four times as much and its summed
log-ratios count as much as a near part's. Hand-computed on two equal upper arms, fronto-
parallel at 2 m and 4 m from a pinhole camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.track.background import N_FEATURES, BackgroundModel, GaussianMixture, features
from problems.track.body_shape import BodyShape
from problems.track.camera import look_at
from problems.track.likelihood_image import ImageLikelihood, expected_part_weights

F_PX, SIZE = 800.0, (640, 480)
NAMES = ("l_shoulder", "l_elbow", "r_shoulder", "r_elbow")
LENGTH = 0.3  # m, both arms vertical
NEAR, FAR = 2.0, 4.0  # m along the optical axis (world x)


def _scene():
    cam = look_at([0.0, 0.0, 1.0], [10.0, 0.0, 1.0], [0.0, 0.0, 1.0], F_PX, SIZE)
    # both arms on the optical axis's vertical plane (rows 20-140 px and 20-80 px apart in the image)
    joints = np.array([[NEAR, 0.0, 1.35], [NEAR, 0.0, 1.35 - LENGTH],  # left arm, near
                       [FAR, 0.0, 0.9], [FAR, 0.0, 0.9 - LENGTH]])  # right arm, twice as far
    body = BodyShape(NAMES, 1.75)
    assert body.part_names == ("l_upper_arm", "r_upper_arm")
    return cam, body, joints


def _hand_area(body: BodyShape, depth: float, stride: int) -> float:
    """Quad area |q1 - q0| (w0 + w1) / stride^2 of an arm at ``depth`` seen side-on in the
    camera's vertical plane: both ends at depth d, so the projected length f L / d; the
    half-widths f a_k / d (the section's radius, aspect 1, offset horizontally: along
    the image rows) at both ends."""
    a = body.parts[0].semi_axes[:, 0]  # (2 ends,) m
    assert np.allclose(body.parts[0].semi_axes, body.parts[1].semi_axes) and np.allclose(a, body.parts[0].semi_axes[:, 1])
    half = F_PX * a / depth
    return F_PX * LENGTH / depth * half.sum() / stride ** 2


@pytest.mark.parametrize("stride", [1, 4])
def test_a_part_twice_as_far_gets_four_times_the_weight(stride):
    cam, body, joints = _scene()
    q, w, _ = body.quads(cam, joints[None], NAMES)
    weights = expected_part_weights(q, w, stride, part_weight=2.0)
    expected = 2.0 / np.array([_hand_area(body, NEAR, stride), _hand_area(body, FAR, stride)])
    # stride 1: the near arm 120 px x (29.1 + 21.5) px = 6074 px^2, the far one 60 x (14.6 + 10.8) = 1518
    np.testing.assert_allclose(weights, expected, rtol=1e-9)
    assert weights[1] / weights[0] == pytest.approx(4.0, rel=1e-9)  # (d_far / d_near)^2
    # the expected size is the mean area over the particles: the far arm brought to 2 m in a second particle
    closer = joints.copy()
    closer[2:, 0] = NEAR
    q2, w2, _ = body.quads(cam, np.stack([joints, closer]), NAMES)
    mean_far = (_hand_area(body, FAR, stride) + _hand_area(body, NEAR, stride)) / 2
    np.testing.assert_allclose(expected_part_weights(q2, w2, stride)[1], 1 / mean_far, rtol=1e-9)


def test_near_and_far_parts_count_alike_in_the_likelihood():
    """On a frame where every grid point has the same foreground/background log-ratio r (a
    uniform colour B, background colour A), each arm contributes ~ r whatever its distance:
    its covered grid points (its area, up to the outline's 1-px ramp) times its weight 1/area.
    Unweighted, the far arm would count a quarter of the near one."""
    cam, body, joints = _scene()
    w_px, h_px = SIZE
    background_colour, body_colour = (40, 60, 200), (200, 160, 30)  # BGR
    frame = np.empty((h_px, w_px, 3), np.uint8)
    frame[:] = body_colour
    cov = np.diag([0.02 ** 2] * 3 + [0.01 ** 2] * 2)
    bg_image = np.empty_like(frame)
    bg_image[:] = background_colour
    background = BackgroundModel(features(bg_image), cov)
    x_body = features(frame)[0, 0].astype(np.float64)
    foreground = GaussianMixture(np.ones(1), x_body[None], cov[None])
    lik = ImageLikelihood([frame, frame], cam, body, background, foreground, stride=1, flow_weight=0.0)
    # r by hand: the foreground density at its mean, the background far out (its outlier floor)
    eps = lik.outlier
    log_fg = -0.5 * (np.linalg.slogdet(cov)[1] + N_FEATURES * math.log(2 * math.pi))
    d = x_body - features(bg_image)[0, 0]
    log_bg = log_fg - 0.5 * d @ np.linalg.solve(cov, d)
    r = np.logaddexp(math.log1p(-eps) + log_fg, math.log(eps)) - np.logaddexp(math.log1p(-eps) + log_bg, math.log(eps))
    assert r > 20  # a strong, uniform foreground log-ratio
    off = joints.copy()
    off[:, 1] += 100.0  # out of the image sideways (finite projection, no grid point)
    near_only = np.concatenate([joints[:2], off[2:]])
    far_only = np.concatenate([off[:2], joints[2:]])
    both, near, far = (lik.log_likelihood(1, x[None], NAMES)[0] for x in (joints, near_only, far_only))
    # each alone: the mean area is its own (the other arm's quad is finite but off-image)
    # measured 1.000000 r each (r 20.95): the arms' edges run along the pixel grid, where the
    # 1-px outline ramp sums to the quad's area exactly
    assert near == pytest.approx(r, rel=1e-3) and far == pytest.approx(r, rel=1e-3), (near / r, far / r)
    assert both == pytest.approx(near + far, rel=1e-9)  # no overlap in the image: independent sums
