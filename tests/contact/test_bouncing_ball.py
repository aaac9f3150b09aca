"""The bouncing ball of thesis 5.2: stiffness and damping recovered from sampled positions.

Truth (problems.contact.bouncing_ball): hard kN 18, dN 1.5, dT 2; soft kN 12, dN 2, dT 2, inside
the SPEC bounds. Sampled at 200 Hz: the contact force changes fastest while the ball
crosses the distance sigmoid's 3.3 cm band, ~24 ms at the 1.4 m/s impact speed, i.e. about
5 frame intervals, so the (second-order) differences are accurate to ~0.2 %.
"""

import json
import math

import numpy as np
import pytest

from ocp.differences import ALIGNMENTS
from problems.contact import ball_study
from problems.contact import bouncing_ball as bb

FPS = 200.0


@pytest.fixture(scope="module")
def trajectories():
    return {(plane, s.name): bb.simulate(bb.SCENES[plane], s)
            for plane in ("tilted", "level") for s in (bb.HARD, bb.SOFT)}


@pytest.fixture(scope="module")
def fits(trajectories):
    """``fit(plane, surface, fps, estimate_plane, alignment)``: sampled centres and their estimate, solved
    once in this module (several tests check the same 200 Hz fits)."""
    done = {}

    def fit(plane, surface, fps=FPS, estimate_plane=False, alignment="centred"):
        key = (plane, surface.name, fps, estimate_plane, alignment)
        if key not in done:
            t, centres = bb.sample(trajectories[(plane, surface.name)], fps)
            done[key] = centres, bb.estimate(centres, fps, bb.SCENES[plane], estimate_plane=estimate_plane,
                                             alignment=alignment)
        return done[key]
    return fit


@pytest.mark.slow
@pytest.mark.parametrize("plane", ["tilted", "level"])
def test_hard_and_soft_recovered_within_5_percent(fits, plane):
    estimates = {}
    for surface in (bb.HARD, bb.SOFT):
        _, est = fits(plane, surface)
        assert est.converged, est.status
        rel = est.theta / surface.theta - 1
        print(plane, surface.name, "true", surface.theta, "estimated", est.theta, "rel", rel)
        assert abs(rel[0]) < 0.05 and abs(rel[1]) < 0.05, (surface.name, rel)
        assert abs(rel[2]) < 0.05, (surface.name, rel)
        # noiseless data at 200 Hz: the centred differences are much better than 5 %
        assert np.all(np.abs(rel) < 0.005), rel
        estimates[surface.name] = est
    assert estimates["hard"].kN > estimates["soft"].kN + 4.0
    assert estimates["soft"].dN > estimates["hard"].dN  # the softer surface is more damped


@pytest.mark.slow
def test_plane_estimated_too(fits):
    scene = bb.SCENES["tilted"]
    for surface in (bb.HARD, bb.SOFT):
        _, est = fits("tilted", surface, estimate_plane=True)
        assert est.converged and est.plane_estimated
        rel = est.theta / surface.theta - 1
        assert np.all(np.abs(rel) < 0.05), rel
        angle = math.degrees(math.acos(min(1.0, float(est.plane.n @ scene.plane.n))))
        assert angle < 0.01, angle                              # true tilt is 10 degrees
        assert abs(est.plane.offset - scene.plane.offset) < 1e-3


def test_decomposition_gravity_plus_contact_explains_acceleration(fits):
    for surface in (bb.HARD, bb.SOFT):
        centres, est = fits("tilted", surface)
        dec = bb.decompose(centres, FPS, bb.SCENES["tilted"], est)
        m = bb.SCENES["tilted"].mass_kg
        np.testing.assert_allclose(dec.gravity, np.tile([0, 0, -9.81 * m], (len(dec.t), 1)))
        np.testing.assert_allclose(dec.net, dec.gravity + dec.model_contact + dec.root, atol=1e-12)
        assert dec.explained > 0.9999, dec.explained
        # the contact force is a real part of the story: peaks above the weight ...
        peak = np.max(dec.measured_contact @ bb.SCENES["tilted"].plane.n)
        assert peak > 1.5 * 9.81 * m
        # ... and the root force that nothing explains is tiny next to it
        assert np.max(np.linalg.norm(dec.root, axis=1)) < 0.01 * peak


def test_simulation_is_free_fall_away_from_the_ground(trajectories):
    """Where the lowest point is > 10 cm above the plane (h(-60 d) < 6e-6), the sampled
    acceleration is g: checks the integrator and the scene set-up."""
    tr = trajectories[("level", "hard")]
    t = np.arange(0, 0.03, 1e-3)                         # release: lowest point 10 cm up
    c = tr.centres(t)
    _, _, _, a = bb.model_samples(c, 1e-3, alignment="euler")
    assert np.all(c[:, 2] - bb.LEVEL.radius_m > 0.095)
    np.testing.assert_allclose(a, np.tile([0, 0, -9.81], (len(a), 1)), atol=2e-3)
    np.testing.assert_allclose(c[0], [0, 0, 0.1 + bb.LEVEL.radius_m])
    np.testing.assert_allclose((c[1] - c[0]) / 1e-3, [0.3, 0.2, 0.0], atol=1e-2)


@pytest.mark.slow
def test_thesis_alignment_is_first_order_centred_is_second_order(fits):
    """The thesis pairs a_k with the model at (p_k, v_k): dN is biased by O(dt) (halves
    when the rate doubles); evaluated at the frame the differences belong to, the error is
    O(dt^2) (quarters)."""
    err = {}
    for fps in (100.0, 200.0, 400.0):
        for alignment in ALIGNMENTS:
            _, est = fits("tilted", bb.HARD, fps, alignment=alignment)
            err[fps, alignment] = est.dN / bb.HARD.dN - 1
    print(err)
    assert err[200.0, "euler"] > 0.5                       # +85 % at 200 Hz
    for lo, hi in ((100.0, 200.0), (200.0, 400.0)):
        assert 1.8 < err[lo, "euler"] / err[hi, "euler"] < 2.2
        assert 3.5 < err[lo, "centred"] / err[hi, "centred"] < 4.5


def test_surface_outside_spec_bounds_rejected():
    with pytest.raises(ValueError, match="kN must lie in"):
        bb.Surface("table", kN=24.0, dN=1.0, dT=1.0)   # the thesis's table value
    with pytest.raises(ValueError, match="dN must lie in"):
        bb.Surface("x", kN=10.0, dN=0.0, dT=1.0)


@pytest.mark.slow
def test_cli_writes_summary_and_figure(tmp_path, capsys):
    assert ball_study.main(["--out", str(tmp_path), "--plane", "level", "--fps", "150"]) == 0
    out = capsys.readouterr().out
    assert "hard" in out and "soft" in out
    report = json.loads((tmp_path / "bouncing_ball.json").read_text())
    assert [r["plane"] for r in report] == ["level"]
    rows = {r["surface"]: r for r in report[0]["surfaces"]}
    for name, surface in (("hard", bb.HARD), ("soft", bb.SOFT)):
        assert rows[name]["true"]["kN"] == surface.kN
        assert abs(rows[name]["relative_error"]["kN"]) < 0.05
        assert abs(rows[name]["relative_error"]["dN"]) < 0.05
    png = (tmp_path / "bouncing_ball_level.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize("argv, message", [
    (["--out", "X", "--fps", "0"], "--fps must be positive"),
    (["--out", "X", "--fps", "abc"], "is not a number"),
    (["--out", "X", "--fps", "5"], "at least 10 Hz"),
    (["--out", "X", "--plane", "steep"], "invalid choice"),
    ([], "--out"),
])
def test_cli_bad_input_exits_2_with_one_line(argv, message, capsys, tmp_path):
    argv = [str(tmp_path / a) if a == "X" else a for a in argv]
    with pytest.raises(SystemExit) as info:
        ball_study.main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and message in err
