"""The real video (OpenCV's vtest.avi): the camera from six people, the background model,
the foreground overlap and the image likelihood at a pedestrian's true place."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from problems.mocap.motion import JOINT_NAMES
from problems.track.background import foreground_overlap
from problems.track.body_shape import BodyShape
from problems.track.calibrate import Person, camera_from_people
from problems.track.likelihood_image import ImageLikelihood, VideoFrames
from test_track_body_shape import _standing as upright  # tests/track is on sys.path (pytest rootdir)

VTEST = Path(__file__).resolve().parents[3] / "shared" / "data" / "video" / "vtest.avi"
PEOPLE = [(268, 307, 267, 220), (516, 231, 515, 157), (660, 318, 661, 241),  # frame 0
          (231, 93, 229, 61), (394, 254, 393, 178), (600, 232, 601, 155)]    # frame 100 (README)

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not VTEST.exists(), reason=f"{VTEST} not present")]


def _standing(ground_xy, h=1.75):
    """An upright pose (z up, facing +x) of height h standing at ground_xy."""
    X = upright(h)
    X[:, :2] += ground_xy
    return X


def test_vtest_camera_overlap_and_likelihood():
    camera, report = camera_from_people((768, 576), [Person(p[:2], p[2:], 1.75) for p in PEOPLE], fit_focal=True)
    assert report["rms_px"] < 3.0
    video = VideoFrames(VTEST)
    assert video.n_frames == 795 and video.image_size == (768, 576)
    body = BodyShape(JOINT_NAMES, 1.75)

    def ground(px):
        d = camera.ray(np.array(px, float))
        return (camera.center + (-camera.center[2] / d[2]) * d)[:2]

    X = _standing(ground((516, 231)))  # the pedestrian in the middle of frame 0
    head = camera.project(X[JOINT_NAMES.index("head")])
    assert np.hypot(*(head - (515, 157))) < 6  # the fitted camera puts his head where it is
    lik = ImageLikelihood.from_video(video, camera, body, X, JOINT_NAMES, flow_weight=0.0)
    mask = lik.background.foreground_mask(video[0])
    assert foreground_overlap(mask, camera, body, X, JOINT_NAMES) > 0.9
    assert foreground_overlap(mask, camera, body, X + [1.0, 0, 0], JOINT_NAMES) < 0.3
    shifts = np.array([[0, 0, 0], [0.5, 0, 0], [-0.5, 0, 0], [0, 0.5, 0], [0, -0.5, 0], [0.3, 0, 0], [-0.3, 0, 0]])
    ll = lik.log_likelihood(0, X[None] + shifts[:, None], JOINT_NAMES)
    assert ll[0] > ll[1:].max(), ll
    video.close()
