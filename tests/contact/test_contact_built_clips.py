"""Issue 15 item 5 on clips with a known ground reaction: the construction (Newtonian centre
of mass, ballistic flight, exact impulse), the plane of the resting support points, and the
estimate on small built clips (running with force plates; flight-heavy jumps on a tilted
ground; too few contact frames -> fall-back on up)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.ballistic import impulse_error, newtonian_path, stance_intervals
from problems.contact.data import ContactData
from problems.contact.support_plane import support_plane

DATA = Path(__file__).resolve().parents[1] / "data"  # copies of ../shared/data (tests/data/README.md)
G = np.array([0.0, 0.0, -STANDARD_GRAVITY])


def _bouncing_com(t: np.ndarray) -> np.ndarray:
    """A centre-of-mass track that is not Newtonian: a bobbing, drifting point."""
    return np.stack([1.5 * t + 0.02 * np.sin(9 * t), 0.01 * np.cos(4 * t), 0.95 + 0.04 * np.sin(2 * np.pi * 2.5 * t)], 1)


def test_newtonian_path_is_ballistic_in_flight_c2_and_impulse_exact():
    """Flights are parabolas under g (second differences exact), every join is C2 with the
    acceleration g at touch-down and take-off (the force m (a - g) starts and ends at 0),
    and the impulse over the clip equals the change of momentum to round-off."""
    fps = 60.0
    t = np.arange(0, 1.6, 1 / fps)
    contact = np.zeros(len(t), bool)
    for a, b in ((10, 26), (34, 50), (58, 74), (82, 90)):
        contact[a:b] = True
    stances = stance_intervals(contact, t)
    assert stances[0] == pytest.approx((t[10] - 0.5 / fps, t[25] + 0.5 / fps))
    path = newtonian_path(t, _bouncing_com(t), stances, G)
    for knot in path.knots[1:-1]:
        before, after = np.nextafter(knot, -np.inf), knot
        for order in range(3):
            assert np.allclose(path.derivative(before, order), path.derivative(after, order), atol=1e-8), (knot, order)
        assert np.allclose(path.derivative(after, 2), G, atol=1e-8)
    flight = ~path.in_stance(t)
    c = path.derivative(t)
    inside = flight[1:-1] & flight[2:] & flight[:-2]
    second = (c[2:] - 2 * c[1:-1] + c[:-2]) * fps ** 2
    assert np.max(np.abs(second[inside] - G)) < 1e-9
    assert impulse_error(path, 70.0, G) < 1e-9


def test_stance_at_the_clip_ends_keeps_the_clips_own_state():
    """A clip that starts and ends in contact: the stance quintics start and end at the
    original centre of mass's position (exactly) and the flight between stays ballistic."""
    t = np.arange(0, 1.0, 1 / 60)
    contact = np.ones(len(t), bool)
    contact[20:40] = False
    com = _bouncing_com(t)
    path = newtonian_path(t, com, stance_intervals(contact, t), G)
    assert np.allclose(path.derivative(t[0]), com[0]) and np.allclose(path.derivative(np.nextafter(t[-1], 0)), com[-1])
    assert np.allclose(path.derivative(t[30], 2), G)
    assert impulse_error(path, 50.0, G) < 1e-9


def _resting_feet(normal: np.ndarray, offset: float, frames: int, rng) -> ContactData:
    """Two resting 'feet' (4 points each, 20 cm apart, 25 cm long) on the plane, plus a
    swinging point far above; the motion needs a push of m g on every frame."""
    e1 = np.cross(normal, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    corners = [(x, y) for y in (-0.1, 0.1) for x in (-0.12, 0.13, -0.1, 0.11)]
    feet = np.array([offset * normal + x * e1 + (y + 0.04 * (i % 2)) * e2 for i, (x, y) in enumerate(corners)])
    points = np.repeat(feet[None], frames, 0) + 0.002 * rng.standard_normal((frames, len(feet), 3))
    points = np.concatenate([points, np.repeat((offset + 0.4) * normal[None, None], frames, 0)], axis=1)
    velocities = 0.01 * rng.standard_normal(points.shape)
    velocities[:, -1] = [2.0, 0.0, 0.0]
    mass = 60.0
    root0 = np.zeros((frames, 6))
    root0[:, 2] = mass * STANDARD_GRAVITY
    return ContactData(np.arange(frames) / 60.0, root0, np.zeros((frames, 6, 3 * points.shape[1])), points,
                       velocities, mass, np.array([0.0, 0.0, 1.0]), np.arange(points.shape[1]))


def test_support_plane_recovers_a_tilted_ground_and_says_when_it_cannot():
    """Resting feet on a 10 deg slope over 20 frames: the plane within 0.5 deg and
    determined; over 2 frames it is not determined (too few support frames)."""
    rng = np.random.default_rng(3)
    normal = np.array([np.sin(np.radians(10.0)), 0.0, np.cos(np.radians(10.0))])
    plane = support_plane(_resting_feet(normal, 0.05, 20, rng))
    assert plane.determined, plane
    assert np.degrees(np.arccos(plane.normal @ normal)) < 0.5
    assert plane.offset == pytest.approx(0.05, abs=0.005)
    few = support_plane(_resting_feet(normal, 0.05, 2, rng))
    assert not few.determined


def test_support_plane_ignores_frames_without_push():
    """In flight (no push needed) nothing is a support point."""
    rng = np.random.default_rng(4)
    data = _resting_feet(np.array([0.0, 0.0, 1.0]), 0.0, 10, rng)
    flying = dataclasses.replace(data, root0=np.zeros_like(data.root0))
    assert not support_plane(flying).determined and support_plane(flying).frames == 0


@pytest.fixture(scope="module")
def jump():
    """The shared jump and its fitted poses (one fit for the flight tests)."""
    from problems.contact.newtonian_clip import source_poses
    from problems.mocap.motion_file import read_motion

    source = read_motion(DATA / "deepmimic_jump.h5")
    return source, source_poses(source)


@pytest.mark.slow
def test_running_with_plates_meets_the_running_targets():
    """Three stances of the DeepMimic run made Newtonian at 60 Hz: the construction is exact
    (impulse to 1e-9 N s, flight acceleration = g to 1e-8 m/s^2, feet within 1.5 cm of their
    source paths put on the ground, the lowest sole point on the ground within 1 mm on every
    contact frame) and the estimate meets issue 15's running targets: mean
    vertical force within 5 % of the plates', per-foot r >= 0.85, stance peaks within 15 %."""
    from problems.contact.estimation import run
    from problems.contact.synthetic_running import build_running
    from problems.contact.validation import force_plate_scores
    from problems.mocap.motion_file import read_motion

    motion, built = build_running(read_motion(DATA / "deepmimic_run.h5"), stances=3)
    assert built.impulse_error_ns < 1e-9 and built.flight_acceleration_error < 1e-8 and built.foot_drift_m < 0.015
    assert built.sole_height_max_m <= 0.001
    assert 0.25 < built.flight_fraction < 0.5
    plates = force_plate_scores(run(motion, progress=False))
    assert abs(plates["mean_vertical_ratio"] - 1) <= 0.05, plates
    for side in ("left", "right"):
        assert plates[side]["correlation"] >= 0.85, plates[side]
        assert abs(plates[side]["peak_ratio"] - 1) <= 0.15, plates[side]


@pytest.mark.slow
def test_built_jump_has_its_feet_on_its_own_ground(jump):
    """The source jump's soles hover up to 3 cm above its ground before the take-off; the
    built clip (-5 deg, 8 contact frames) moves them onto its own ground: on every contact
    frame the lowest sole point of a foot in contact is on the reference ground within 1 mm,
    and the construction stays exact (impulse, ballistic flight)."""
    from problems.contact.newtonian_clip import sole_heights
    from problems.contact.synthetic_flight import build_flight

    source, poses = jump
    motion, built = build_flight(source, contact_frames=8, tilt_deg=-5.0, poses=poses)
    assert built.grounding_max_m > 0.02 and built.sole_height_max_m <= 0.001
    heights = sole_heights(built.body, built.q, *motion.reference_ground)
    for side, mask in built.contact.items():
        assert mask.sum() >= 10 and np.max(np.abs(heights[side][mask])) <= 0.001, side
    assert built.impulse_error_ns < 1e-9 and built.flight_acceleration_error < 1e-8 and built.foot_drift_m < 0.001


@pytest.mark.slow
def test_flight_heavy_tilted_jump_plane_and_mean_force(jump):
    """The jump on an 8 deg slope with 12 contact frames each side (flight 58 %): the
    law's fit alone does not determine the plane, the support points do: plane within 3 deg
    of the truth, mean vertical force within 10 % of m g and of the truth's mean."""
    from problems.contact.built_clips import truth_scores
    from problems.contact.estimation import run
    from problems.contact.synthetic_flight import build_flight

    source, poses = jump
    motion, built = build_flight(source, contact_frames=12, tilt_deg=8.0, poses=poses)
    assert built.flight_fraction >= 0.5 and built.impulse_error_ns < 1e-9 and built.flight_acceleration_error < 1e-8
    result = run(motion, progress=False)
    normal = motion.reference_ground[0]
    assert np.degrees(np.arccos(result.estimate.environment.normal @ normal)) <= 3.0
    assert result.uncertainty.prior_centre == "support"
    truth = truth_scores(result)
    assert abs(truth["estimated_mean_vertical_bw"] - 1) <= 0.10, truth
    assert abs(truth["estimated_mean_vertical_bw"] - truth["mean_vertical_bw"]) <= 0.10, truth


@pytest.mark.slow
def test_too_few_contact_frames_fall_back_on_up(jump):
    """Three contact frames each side of the flight: neither the law's fit nor the resting
    support points determine the ground, and the estimate says so and uses the prior on up
    (tilted less than 3 prior standard deviations from up), rather than tilting."""
    from problems.contact.estimation import run
    from problems.contact.synthetic_flight import build_flight
    from problems.contact.uncertainty import TILT_PRIOR_DEG

    source, poses = jump
    motion, _ = build_flight(source, contact_frames=3, tilt_deg=8.0, poses=poses)
    result = run(motion, progress=False)
    assert result.uncertainty.plane_prior and result.uncertainty.prior_centre == "up"
    assert not result.uncertainty.support["determined"]
    assert np.degrees(np.arccos(result.estimate.environment.normal @ motion.up)) < 3 * TILT_PRIOR_DEG


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2])
def test_flight_heavy_jump_on_a_5_degree_slope_with_8_contact_frames(jump, seed):
    """The second flight-heavy clip (-5 deg, flight 66 %): the law's fit leaves the roll
    undetermined; the body refitted with its feet's rest geometry against the plane of the
    resting support points (problems.contact.rest_ground) makes that plane tilted beyond
    the level floor's systematic error, and the estimate centred on it meets the targets:
    plane within 3 deg of the truth (measured 1.36 / 2.08 deg with noise seeds 0 / 2; 4.76
    deg before the builder put the feet on the ground and the rest refit, then falling back
    on up; seed 2's first support plane has std 1.03 deg, undetermined, until the refit),
    mean vertical force within 10 % of m g of the truth's (0.686 / 0.691 vs 0.758 m g)."""
    from problems.contact.built_clips import truth_scores
    from problems.contact.estimation import run
    from problems.contact.synthetic_flight import build_flight

    source, poses = jump
    motion, built = build_flight(source, contact_frames=8, tilt_deg=-5.0, seed=seed, poses=poses)
    assert built.flight_fraction >= 0.5
    result = run(motion, progress=False)
    assert result.feet_rest_normal is not None and result.uncertainty.prior_centre == "support"
    assert np.degrees(np.arccos(result.estimate.environment.normal @ motion.reference_ground[0])) <= 3.0
    truth = truth_scores(result)
    assert abs(truth["estimated_mean_vertical_bw"] - truth["mean_vertical_bw"]) <= 0.10, truth


@pytest.mark.parametrize("module, args", [
    ("synthetic_running", ["--source", "missing.h5"]), ("synthetic_running", ["--noise-mm", "-1"]),
    ("synthetic_running", ["--stances", "0"]), ("synthetic_flight", ["--contact-frames", "0"]),
    ("synthetic_flight", ["--tilt-deg", "45"]), ("synthetic_flight", ["--source", "missing.h5"])])
def test_builders_refuse_bad_input_in_one_line(module, args, tmp_path, capsys):
    """Bad input: exit 2, one line on stderr, nothing written."""
    import importlib

    out = tmp_path / "clip.h5"
    with pytest.raises(SystemExit) as exit_:
        importlib.import_module(f"problems.contact.{module}").main(["--out", str(out), *args])
    assert exit_.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()
