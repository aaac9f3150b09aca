"""Contact estimation (thesis 5.3): the root-wrench model and recovery of known truth."""

from __future__ import annotations

import numpy as np
import pytest

from problems.contact.data import Environment, plane_normal, theta_from_environment, tilt_angles
from problems.contact.fit import estimate, explained_fraction, root_wrenches
from problems.contact.objective import objective_value
from problems.contact.forces import forces
from problems.contact.kinematics import contact_data, kinematics
from problems.contact.synthetic import Drop, simulate_drop

UP = np.array([0.0, 0.0, 1.0])
TRUTH = Environment(plane_normal(np.radians(4.0), np.radians(-3.0), UP), 0.08, 15.0, 3.0, 2.0)


@pytest.fixture(scope="module")
def drop(body):  # ~7 s: every test using it is marked slow
    """A locked-joint body tumbling onto a tilted plane, sampled at 240 Hz."""
    t, q = simulate_drop(body, TRUTH, Drop(body.reference_q()), 240.0)
    kin = kinematics(body, q, 240.0)
    return kin, contact_data(body, kin, UP, near_ground=np.inf)


@pytest.fixture(scope="module")
def estimates(drop):
    """The drop's estimate by each solver (IPOPT, L-BFGS-B), shared by the tests below."""
    _, data = drop
    return {solver: estimate(data, solver) for solver in ("ipopt", "lbfgsb")}


def test_plane_normal_round_trip():
    rng = np.random.default_rng(0)
    for up in (UP, np.array([0.0, 1.0, 0.0]), rng.normal(size=3)):
        for a, b in rng.uniform(-0.5, 0.5, size=(5, 2)):
            n = plane_normal(a, b, up)
            assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-14)
            assert np.allclose(tilt_angles(n, up), (a, b), atol=1e-12)


def test_root_wrench_map_is_the_newton_euler_balance(body):
    """The map from contact forces to the root wrench, taken from the body's inverse
    dynamics, equals the rigid-body balance: a contact force f at p relieves the root of
    f and of (p - pelvis origin) x f."""
    rng = np.random.default_rng(1)
    q = np.tile(body.reference_q(), (6, 1))
    q[:, :3] += rng.normal(scale=0.05, size=(6, 3))
    q[:, 3:] += rng.normal(scale=0.05, size=(6, body.n_q - 3))
    kin = kinematics(body, q, 100.0)
    data = contact_data(body, kin, UP, near_ground=np.inf)
    f = rng.normal(size=(data.n_frames, data.n_points, 3)) * 50.0
    via_map = data.root0 + np.einsum("tij,tj->ti", data.maps, f.reshape(data.n_frames, -1))
    lever = data.points - kin.q[:, None, :3]
    balance = data.root0 - np.concatenate([f.sum(axis=1), np.cross(lever, f).sum(axis=1)], axis=1)
    assert np.max(np.abs(via_map - balance)) < 1e-9 * np.max(np.abs(f))


@pytest.mark.slow
def test_synthetic_drop_recovers_plane_and_contact_law(drop, estimates):
    """Motion simulated with the contact law and known parameters: plane within 0.5 deg
    and 5 mm, kN and dN within 5 %; the contact explains the root force; IPOPT and
    L-BFGS-B reach the same objective."""
    _, data = drop
    ipopt, lbfgsb = estimates["ipopt"], estimates["lbfgsb"]
    assert ipopt.success, ipopt.status
    env = ipopt.environment
    angle = np.degrees(np.arccos(np.clip(env.normal @ TRUTH.normal, -1.0, 1.0)))
    assert angle < 0.5
    assert abs(env.offset - TRUTH.offset) < 5e-3
    assert env.kN == pytest.approx(TRUTH.kN, rel=0.05)
    assert env.dN == pytest.approx(TRUTH.dN, rel=0.05)
    assert explained_fraction(data, ipopt.theta) > 0.99
    assert lbfgsb.objective == pytest.approx(ipopt.objective, rel=1e-6)
    # the truth itself leaves only a small residual, and the estimate is no worse
    truth = np.mean(np.sum(root_wrenches(data, theta_from_environment(TRUTH, UP)) ** 2, axis=1))
    assert ipopt.objective <= truth


@pytest.mark.slow
def test_vectorised_objective_equals_the_numpy_root_wrenches(drop):
    """The casadi objective graph (the law applied to all pairs at once) equals the mean
    squared root wrench computed frame by frame with the numpy contact law."""
    _, data = drop
    value = objective_value(data)
    rng = np.random.default_rng(3)
    truth = theta_from_environment(TRUTH, UP)
    for point in [truth, *(truth + rng.normal(scale=[0.05, 0.05, 0.01, 2.0, 1.0, 1.0]) for _ in range(4))]:
        by_frame = np.mean(np.sum(root_wrenches(data, point) ** 2, axis=1))
        assert float(value(point)) == pytest.approx(by_frame, rel=1e-12)


@pytest.mark.slow
def test_both_solvers_trace_their_iterates(estimates):
    """Each estimate records (seconds, objective) per iteration: times increase, the last
    objective is the reported one, and IPOPT's first row is its starting point."""
    for est in estimates.values():
        assert len(est.trace) >= 2 and np.all(np.diff(est.trace[:, 0]) > 0)
        assert 0 < est.trace[-1, 0] <= est.wall_time
        assert est.trace[-1, 1] == pytest.approx(est.objective, rel=1e-12)
        assert np.all(est.trace[:, 1] >= est.objective * (1 - 1e-9))


@pytest.mark.slow
def test_centred_pairing_converges_at_second_order(body, drop):
    """The stiffness error falls about 4x when the frame rate doubles (the 240 Hz
    kinematics are the drop fixture's)."""
    _, q = simulate_drop(body, TRUTH, Drop(body.reference_q()), 120.0)
    errors = []
    for kin in (kinematics(body, q, 120.0), drop[0]):
        data = contact_data(body, kin, UP)
        errors.append(abs(estimate(data).environment.kN / TRUTH.kN - 1))
    assert 3.0 < errors[0] / errors[1] < 5.0


@pytest.mark.slow
def test_forces_balance_the_motion_with_the_true_law(body, drop):
    """With the true environment the per-foot and per-point forces, the root wrench and
    the joint torques are consistent: total contact force + root force = m (a - g)."""
    kin, data = drop
    out = forces(body, kin, data, TRUTH)
    without = out.root_force_no_contact
    total = out.contact.sum(axis=1)
    assert np.allclose(out.root_force, without - total, atol=1e-9 * np.abs(without).max())
    assert out.joint_torques.shape == (len(kin.t), 23)
    assert np.all(np.isfinite(out.joint_torques))


@pytest.mark.slow
@pytest.mark.parametrize("surface_name", ["hard", "soft"])
def test_two_independent_estimators_agree_on_the_bouncing_ball(surface_name):
    """problems.contact.fit (the body's estimator: root wrenches from ContactData, the
    law's parameters scaled to the unit box) and problems.contact.bouncing_ball.estimate
    (its own point-mass objective for thesis 5.2) reach the same plane and law on the same
    samples."""
    from problems.contact import bouncing_ball as bb
    from problems.contact.data import ContactData

    surface = {"hard": bb.HARD, "soft": bb.SOFT}[surface_name]
    scene = bb.TILTED
    t, centres = bb.sample(bb.simulate(scene, surface), 200.0)
    theirs = bb.estimate(centres, 200.0, scene, estimate_plane=True)
    _, p, v, a = bb.model_samples(centres - scene.radius_m * scene.plane.n, 1 / 200.0)
    m, n = scene.mass_kg, len(a)
    root0 = np.zeros((n, 6))
    root0[:, :3] = m * (a - scene.g)
    maps = np.zeros((n, 6, 3))
    maps[:, :3, :] = -np.eye(3)
    ours = estimate(ContactData(t[1:-1], root0, maps, p[:, None], v[:, None], m, UP, np.array([0]))).environment
    assert (ours.kN, ours.dN, ours.dT) == pytest.approx((theirs.kN, theirs.dN, theirs.dT), rel=1e-5)
    assert ours.offset == pytest.approx(theirs.plane.offset, abs=1e-6)
    assert np.allclose(ours.normal, theirs.plane.n, atol=1e-6)
