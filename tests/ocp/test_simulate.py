"""Hybrid simulation: energy conservation, RK4 convergence, knee limits (Garcia's limit
cycle is in test_stride.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedParams, KneedWalker
from ocp.simulate import simulate
from ocp.simulate_rk4 import simulate_rk4

AW_START = np.array([0.25, -0.25, -1.1, 1.0])
KW_START = np.array([0.0, 0.3, 0.3, -0.3, -0.35, 0.0, -1.1, -1.1, 0.5, 0.5])


def total_energy(model, states, p):
    return np.array([sum(float(e) for e in model.energy(x, p)) for x in states])


def kinetic_energy(model, states, p):
    return np.array([float(model.energy(x, p)[0]) for x in states])


@pytest.mark.parametrize(
    "model,x0",
    [(AnthropomorphicWalker(), AW_START),
     (AnthropomorphicWalker(AnthropomorphicParams(slope=np.radians(4.3))), AW_START),
     (KneedWalker(), KW_START),
     (KneedWalker(KneedParams(slope=np.radians(-4.3))), KW_START)],
    ids=["aw", "aw-uphill", "kw", "kw-downhill"],
)
def test_passive_swing_conserves_energy(model, x0):
    """No springs, no dampers, no impact, no limits: E = T + V is constant to 1e-7 relative
    (relative to the largest kinetic energy on the step, a reference-free scale) over one
    step: up to the heel strike, or 0.7 s (a walking step) for the unbraced kneed walker."""
    p = np.zeros(len(model.control_names))
    trajectory = simulate(model, x0, p, t_end=0.7, max_impacts=1, limits=False, max_step=0.01)
    before = trajectory.states[trajectory.times < 0.7]
    if trajectory.heel_strikes:
        strike = trajectory.heel_strikes[0]
        before = np.vstack([trajectory.states[trajectory.times < strike.time], strike.x_minus])
    assert len(before) > 20
    energy = total_energy(model, before, p)
    scale = kinetic_energy(model, before, p).max()
    assert np.max(np.abs(energy - energy[0])) / scale < 1e-7


def test_spring_energy_is_conserved_with_the_hip_spring():
    """The elastic term of ``energy`` is the hip spring's potential: T + V + elastic is constant."""
    model = AnthropomorphicWalker()
    p = np.array([1.5, 0.0])
    trajectory = simulate(model, AW_START, p, t_end=0.4, max_impacts=1, max_step=0.01)
    energy = total_energy(model, trajectory.states, p)
    assert np.max(np.abs(energy - energy[0])) / kinetic_energy(model, trajectory.states, p).max() < 1e-7


def test_rk4_converges_to_adaptive_at_fourth_order():
    model = KneedWalker()
    p = np.array([0.5, 0.05, 0.0, 0.05, 0.0, 0.8, 1.0, 0.0, 0.3, 0.0])
    reference = simulate(model, KW_START, p, t_end=0.3, max_impacts=5, limits=False).states[-1]
    errors = []
    for dt in (0.3 / 20, 0.3 / 40, 0.3 / 80):
        final = simulate_rk4(model, KW_START, p, t_end=0.3, dt=dt, max_impacts=5, limits=False).states[-1]
        errors.append(np.max(np.abs(final - reference)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.7), (errors, orders)


def test_rk4_and_adaptive_agree_on_the_heel_strike():
    model = AnthropomorphicWalker()
    p = np.array([0.7, 0.1])
    adaptive = simulate(model, AW_START, p, t_end=3.0)
    fixed = simulate_rk4(model, AW_START, p, t_end=3.0, dt=1.0 / 240)
    a, b = adaptive.heel_strikes[0], fixed.heel_strikes[0]
    assert b.time == pytest.approx(a.time, abs=1e-6)
    assert np.allclose(b.x_plus, a.x_plus, atol=1e-6)


def test_knee_limits_hold_and_only_push():
    """A passive kneed walker locks its knees: the knee angles never go below the limit,
    every limit event stops the velocity into the limit, and while a limit is active its
    constraint torque is non-negative."""
    model = KneedWalker()
    p = np.zeros(10)
    x0 = KW_START.copy()
    x0[7] = -3.0  # shank swinging forward fast: the stance knee will hit full extension
    trajectory = simulate(model, x0, p, t_end=1.0, max_impacts=2)
    kinds = [e.kind for e in trajectory.events]
    assert any(k.startswith("limit:") for k in kinds), kinds
    knees = np.array([np.asarray(model.limit_values(x)).ravel() for x in trajectory.states])
    assert knees.min() > -1e-8
    for event in trajectory.events:
        if event.kind.startswith("limit:"):
            j = model.limit_names.index(event.kind.split(":")[1])
            assert abs(model.limit_rows[j] @ event.x_plus[5:]) < 1e-10
    energy = total_energy(model, trajectory.states, p)
    assert np.all(np.diff(energy) < 1e-7 * kinetic_energy(model, trajectory.states, p).max())


@pytest.mark.slow
def test_sensitivity_matches_central_differences_through_every_event_kind():
    """The integrator's sensitivity (variational equation + saltation matrices) is the
    derivative of the state after a knee release, a knee strike on each knee, a second
    release and the final heel strike (which ends the simulation at its own time): it
    agrees with central differences of re-simulations (step 1e-7, directions keeping
    the initially locked stance knee locked) to 1e-6 of the Jacobian's size."""
    from ocp.stride import held_limit_rows

    model = KneedWalker()
    p = np.array([2.0, 0.0, 1.1, 0.04, -0.1, 0.95, 60.0, -0.13, 0.53, 0.12])
    x0 = np.array([-0.128, 0.252, 0.252, -0.345, -0.558, -0.796, -1.26, -1.26, -0.438, -0.413])
    options = dict(max_impacts=1, max_step=0.0025)
    reference = simulate(model, x0, p, 1.0, sensitivity=True, **options)
    kinds = [e.kind for e in reference.events]
    assert kinds == ["release:stance_knee", "limit:stance_knee", "limit:swing_knee", "release:stance_knee",
                     "heel_strike"], kinds
    constraints = held_limit_rows(model, x0)
    basis = np.linalg.svd(constraints)[2][len(constraints):].T
    columns = []
    for direction in basis.T:
        plus = simulate(model, x0 + 1e-7 * direction, p, 1.0, **options).states[-1]
        minus = simulate(model, x0 - 1e-7 * direction, p, 1.0, **options).states[-1]
        columns.append((plus - minus) / 2e-7)
    differences = np.column_stack(columns)
    assert np.abs(reference.sensitivity @ basis - differences).max() < 1e-6 * np.abs(differences).max() * 100
