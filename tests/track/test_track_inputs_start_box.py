"""The CLI's --start-box reaches the image likelihood as its identity gate
(problems.track.inputs.video_observations / with_part_models): with the same appearance
models, a body placed on another person earns that person's pixels without the gate and not
with it, a body on the followed person scores the same either way; without a start box
there is no gate."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.body_shape import BodyShape
from problems.track.camera import look_at
from problems.track.inputs import video_observations, with_part_models
from problems.track.likelihood_image import ImageLikelihood, part_pixels
from problems.track.video_frames import VideoFrames

NAMES = ("pelvis", "lumbar", "neck", "head", "l_shoulder", "r_shoulder", "l_hip", "r_hip", "l_knee", "r_knee",
         "l_ankle", "r_ankle", "l_heel", "r_heel", "l_mtp", "r_mtp", "l_toe", "r_toe")
HEIGHT_M = 1.75
FPS = 5.0
CAMERA = look_at([0.0, -6.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], 150.0, (160, 120))


def _standing(x: float) -> np.ndarray:
    """(J, 3) m: a person standing at world x = ``x`` (m), facing the camera (-y)."""
    z = {"pelvis": 0.95, "lumbar": 1.15, "neck": 1.5, "head": 1.68, "shoulder": 1.45, "hip": 0.92, "knee": 0.5,
         "ankle": 0.08, "heel": 0.03, "mtp": 0.02, "toe": 0.02}
    side = {"shoulder": 0.19, "hip": 0.09, "knee": 0.09, "ankle": 0.09, "heel": 0.09, "mtp": 0.09, "toe": 0.09}
    ahead = {"heel": 0.05, "mtp": -0.12, "toe": -0.17}  # feet point at the camera (-y)
    out = []
    for name in NAMES:
        if name[:2] in ("l_", "r_"):
            key, sign = name[2:], (-1.0 if name[0] == "l" else 1.0)
            out.append([x + sign * side[key], ahead.get(key, 0.0), z[key]])
        else:
            out.append([x, 0.0, z[name]])
    return np.array(out)


@pytest.fixture(scope="module")
def clip():
    """16 frames: him walking right from x = -1.5 m (10 cm a frame), another person walking left
    from x = +1.5 m, both red on a noisy grey background; his start box on frame 0."""
    rng = np.random.default_rng(0)
    body = BodyShape(NAMES, height_m=HEIGHT_M)
    w, h = CAMERA.image_size
    background = np.clip(120 + 25 * rng.standard_normal((h, w, 3)), 0, 255)
    frames = []
    for k in range(16):
        image = background + 3 * rng.standard_normal((h, w, 3))
        for x in (-1.5 + 0.1 * k, 1.5 - 0.1 * k):
            image[part_pixels(CAMERA, body, _standing(x), NAMES) >= 0] = (40, 40, 200)
        frames.append(np.clip(image, 0, 255).astype(np.uint8))
    uv = CAMERA.project(_standing(-1.5))
    box = (*(uv.min(axis=0) - 15), *(uv.max(axis=0) + 15))
    return VideoFrames(frames), box


def _score(likelihood, x: float) -> float:
    return float(likelihood.log_likelihood(0, _standing(x)[None], NAMES)[0])


def _ungated(likelihood: ImageLikelihood) -> ImageLikelihood:
    """The same frames, camera, body and appearance models without the identity gate."""
    return ImageLikelihood(likelihood.frames, likelihood.camera, likelihood.body, likelihood.background,
                           dict(zip(likelihood.body.part_names, likelihood.foreground)))


def test_start_box_gates_both_image_likelihoods(clip):
    frames, box = clip
    gated = video_observations(frames, CAMERA, NAMES, HEIGHT_M, FPS, start_box=box)
    plain = video_observations(frames, CAMERA, NAMES, HEIGHT_M, FPS)
    assert gated.start_box == box and plain.start_box is None
    assert gated.likelihood.follow_box == tuple(int(round(v)) for v in box) and plain.likelihood.follow_box is None
    assert with_part_models(plain, _standing(-1.5), NAMES, HEIGHT_M).likelihood.follow_box is None
    for obs in (gated, with_part_models(gated, _standing(-1.5), NAMES, HEIGHT_M)):
        a, b = obs.likelihood, _ungated(obs.likelihood)
        assert obs.start_box == box and a.follow_box == gated.likelihood.follow_box
        him, other = _score(a, -1.5), _score(a, 1.5)
        assert him == pytest.approx(_score(b, -1.5), abs=1e-9)  # inside his window: no change
        assert _score(b, 1.5) > 0.5 * him > 0  # ungated: the other person explains as well as he does
        assert abs(other) < 0.05 * him, (him, other)  # gated: his pixels give log-ratios of about 0
