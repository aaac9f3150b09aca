"""The camera from people of known height: exact recovery on synthetic views."""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.track.calibrate import Person, camera_from_people, ground_camera, horizon_line, main
from problems.track.camera import read_camera

SIZE = (768, 576)


def _people(camera, rng, n, heights=None):
    out = []
    for i in range(n):
        ground = np.array([rng.uniform(-4, 4), rng.uniform(8, 30), 0.0])
        h = 1.75 if heights is None else heights[i]
        foot, head = camera.project(np.stack([ground, ground + [0.0, 0.0, h]]))
        out.append(Person(tuple(foot), tuple(head), h))
    return out


@pytest.mark.parametrize("fit_focal", [False, True])
def test_recovers_pitch_roll_height(fit_focal):
    truth = ground_camera(SIZE, 900.0, math.radians(18.0), math.radians(2.0), 6.5)
    people = _people(truth, np.random.default_rng(0), 4)
    cam, report = camera_from_people(SIZE, people, focal_px=None if fit_focal else 900.0, fit_focal=fit_focal)
    assert report["rms_px"] < 1e-6
    assert report["pitch_deg"] == pytest.approx(18.0, abs=1e-6)
    assert report["roll_deg"] == pytest.approx(2.0, abs=1e-6)
    assert report["height_m"] == pytest.approx(6.5, rel=1e-6)
    assert report["focal_px"] == pytest.approx(900.0, rel=1e-6)
    np.testing.assert_allclose(cam.R, truth.R, atol=1e-7)


def test_horizon_pixels_constrain_the_fit():
    truth = ground_camera(SIZE, 700.0, math.radians(10.0), math.radians(-1.5), 4.0)
    line = horizon_line(truth)
    xs = np.array([0.0, 767.0])
    horizon = np.stack([xs, -(line[0] * xs + line[2]) / line[1]], axis=1)
    # the horizon really is where far ground points go
    far = truth.project(np.array([[50.0, 1e8, 0.0]]))[0]  # 4 m below the eye at 1e8 m: 3e-5 px
    assert abs(line[:2] @ far + line[2]) < 1e-3
    people = _people(truth, np.random.default_rng(1), 2)
    _, report = camera_from_people(SIZE, people, horizon, focal_px=700.0)
    assert report["rms_px"] < 1e-6 and report["pitch_deg"] == pytest.approx(10.0, abs=1e-6)


def test_height_scales_the_world():
    truth = ground_camera(SIZE, 800.0, math.radians(25.0), 0.0, 6.0)
    people = _people(truth, np.random.default_rng(2), 3)
    taller = [Person(p.foot_px, p.head_px, 1.1 * p.height_m) for p in people]
    _, report = camera_from_people(SIZE, taller, focal_px=800.0)
    assert report["height_m"] == pytest.approx(6.6, rel=1e-6) and report["pitch_deg"] == pytest.approx(25.0, abs=1e-6)


def test_cli(tmp_path, capsys):
    truth = ground_camera(SIZE, 800.0, math.radians(20.0), 0.0, 5.0)
    args = ["--image-size", "768", "576", "--focal", "800", "--out", str(tmp_path / "cam.yml")]
    for p in _people(truth, np.random.default_rng(3), 2):
        args += ["--person", *map(str, (*p.foot_px, *p.head_px))]
    assert main(args) == 0
    np.testing.assert_allclose(read_camera(tmp_path / "cam.yml").R, truth.R, atol=1e-7)
    assert "5.00 m above the ground" in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:
        main(["--image-size", "768", "576", "--person", "1", "2", "3", "4", "--out", str(tmp_path / "x.yml")])
    assert info.value.code == 2 and "at least 2 people" in capsys.readouterr().err
    assert not (tmp_path / "x.yml").exists()


def test_fit_residual_projection_is_camera_project_bit_for_bit():
    from problems.track.calibrate import _ground_arrays, _pinhole

    cam = ground_camera(SIZE, 812.5, math.radians(17.0), math.radians(1.3), 6.1)
    pts = np.random.default_rng(4).uniform([-5, -3, -1], [5, 30, 3], (200, 3))  # some behind the camera
    got, want = _pinhole(*_ground_arrays(SIZE, 812.5, math.radians(17.0), math.radians(1.3), 6.1), pts), cam.project(pts)
    assert np.isnan(want).any() and np.array_equal(np.isnan(got), np.isnan(want))
    assert np.array_equal(got[~np.isnan(got)], want[~np.isnan(want)])
