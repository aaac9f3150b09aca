"""Walker priors against the reference integrator: a noise-free particle reproduces the
deterministic cyclic gait of the committed tables (heel-strike times and states, compared
with ``ocp.simulate.simulate``'s adaptive DOP853 with event location), mapped stepping
equals the per-particle loop of the same Functions bit for bit, and the walker's plane is
carried through the world (step length per step along the heading)."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest

from dynamics.walkers import KneedWalker
from ocp.simulate import simulate
from problems.track.priors.anthropomorphic import AnthropomorphicPrior
from problems.track.priors.dofs3d import TABLE_3_1
from problems.track.priors.tables import KW_GAIT_DIRECTORY, RESULTS
from problems.track.priors.walker_step import WalkerStepper

FPS = 30.0
QUIET = {name: dataclasses.replace(row, sigma=0.0) for name, row in TABLE_3_1.items()}  # 3D DOF noise off


@pytest.fixture(scope="module")
def aw_gait():
    """The committed AW gait at 5 km/h, 0.7 m: its table row's controls and fixed point."""
    prior = AnthropomorphicPrior(fps=FPS)
    row = int(prior.table.nearest(5.0, 0.7, 0.0)[0, 0])
    assert prior.table.speed[row] == 5.0 and prior.table.step_length[row] == 0.7
    controls = prior.table.kappa_iota(row)
    return row, controls, prior.gait_states(np.array([row]))[0]


def _strike_log(prior, state, frames, rng):
    times, states = [], [state]
    for k in range(frames):
        state = prior.step(state, rng)
        states.append(state)
        if state.stride_time[0] < 1.0 / FPS - 1e-15:
            times.append(k / FPS + (1.0 / FPS - state.stride_time[0]))
    return times, states


def test_aw_noise_free_particle_reproduces_the_gait(aw_gait):
    row, controls, x0 = aw_gait
    prior = AnthropomorphicPrior(fps=FPS, substeps=8, fixed_controls=controls)
    rng = np.random.default_rng(0)
    state = prior.initial(1, rng, speed_kmh=5.0, step_length=0.7)
    np.testing.assert_array_equal(state.x[0], x0)
    frames = 32  # two heel strikes (period 0.504 s)
    times, states = _strike_log(prior, state, frames, rng)
    reference = simulate(prior.walker, x0, controls, frames / FPS, max_impacts=10)
    ref_times = [e.time for e in reference.heel_strikes]
    assert len(times) == len(ref_times) == 2
    assert np.max(np.abs(np.array(times) - ref_times)) < 1e-6
    assert abs(ref_times[1] - 2 * prior.table.period[row]) < 1e-6  # periodic
    assert np.max(np.abs(states[-1].x[0] - reference.states[-1])) < 1e-6
    for event, k in zip(reference.heel_strikes, (15, 30)):  # the frame ending after each strike
        after = simulate(prior.walker, event.x_plus, controls, (k + 1) / FPS - event.time, max_impacts=1)
        assert np.max(np.abs(states[k + 1].x[0] - after.states[-1])) < 1e-6


def test_aw_straight_walk_advances_one_step_length_per_step_along_heading(aw_gait):
    """Each heel strike moves the stance origin one step length (0.7 m) along the heading
    and sideways by the feet's spacing (the new stance foot lands where the swing foot
    was), so the pelvis stays on the line of the heading on every frame, strikes included
    (before ``WalkerPrior.foot_spacing`` it jumped a hip width sideways at each strike)."""
    _, controls, _ = aw_gait
    heading = 0.6
    prior = AnthropomorphicPrior(fps=FPS, fixed_controls=controls, dof_rows=QUIET)
    rng = np.random.default_rng(1)
    state = prior.initial(3, rng, position=(1.0, -2.0), heading=heading, speed_kmh=5.0, step_length=0.7)
    pelvis0 = prior.joints(state)[:, 0]
    np.testing.assert_allclose(pelvis0[:, :2], [[1.0, -2.0]] * 3, atol=1e-12)
    origin0 = state.origin.copy()
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    lateral = np.array([-np.sin(heading), np.cos(heading), 0.0])
    spacing = prior.dims.hip_width
    strikes, sides = 0, []
    for _ in range(62):
        before = state
        state = prior.step(state, rng)
        if state.stance_left[0] != before.stance_left[0]:
            strikes += 1
            moved = state.origin - before.origin
            np.testing.assert_allclose(moved @ forward, 0.7, atol=1e-8)
            sides.append(moved @ lateral)
            # the new stance heel is where the swing heel was on the frame before
            heel = "l_heel" if state.stance_left[0] else "r_heel"
            j = prior.joint_names.index(heel)
            np.testing.assert_allclose((prior.joints(state)[:, j] - prior.joints(before)[:, j]) @ lateral, 0.0,
                                       atol=1e-9)
        pelvis = prior.joints(state)[:, 0]
        np.testing.assert_allclose((pelvis - pelvis0) @ lateral, 0.0, atol=1e-9)
    assert strikes == 4
    sides = np.array(sides)  # right of the left foot, then left of the right foot, ...
    np.testing.assert_allclose(np.abs(sides), spacing, atol=1e-9)
    assert np.all(np.sign(sides[1:]) == -np.sign(sides[:-1]))  # alternating feet
    np.testing.assert_allclose((state.origin - origin0) @ forward, 4 * 0.7, atol=1e-8)


def test_aw_mapped_step_equals_loop_of_the_same_function(aw_gait):
    """Random states and controls, several particles striking inside the frame."""
    _, controls, x0 = aw_gait
    stepper = WalkerStepper(AnthropomorphicPrior(fps=FPS).walker, FPS, substeps=8)
    rng = np.random.default_rng(2)
    n = 12
    x = x0 + 0.02 * rng.standard_normal((n, 4))
    warm = stepper.advance(x, np.tile(controls, (n, 1)), np.zeros((n, 0)), np.zeros((n, 0)), duration=0.45)
    x = warm.x
    p = np.column_stack([controls[0] + rng.standard_normal(n), controls[1] + 0.05 * rng.standard_normal(n)])
    hook = lambda idx, xm, pp: np.column_stack([pp[:, 0], 0.1 + xm[:, 2] ** 2])  # noqa: E731
    mapped = stepper.advance(x, p, np.zeros((n, 0)), np.zeros((n, 0)), strike_controls=hook, duration=0.1)
    assert 0 < mapped.strikes.sum() < n
    for i in range(n):
        single = stepper.advance(x[i:i + 1], p[i:i + 1], np.zeros((1, 0)), np.zeros((1, 0)), strike_controls=hook,
                                 duration=0.1)
        np.testing.assert_array_equal(single.x[0], mapped.x[i])
        assert single.strikes[0] == mapped.strikes[i]
        np.testing.assert_array_equal(single.shift[0], mapped.shift[i])


@pytest.fixture(scope="module")
def kw():
    with h5py.File(RESULTS / KW_GAIT_DIRECTORY / "gait_slope_+0.0.h5", "r") as f:
        x0, control = f["x0"][()], {k: float(v) for k, v in f["control"].attrs.items()}
    walker = KneedWalker()
    return walker, WalkerStepper(walker, FPS, substeps=64), x0, control


def test_kw_noise_free_particle_reproduces_the_gait_step(kw):
    walker, stepper, x0, control = kw
    p = walker.control_vector(control)
    x, active = stepper.settle(x0[None], p[None], np.zeros((1, 2)), np.zeros((1, 0)))
    t, strike = 0.0, None
    while strike is None:
        r = stepper.advance(x, p[None], active, np.zeros((1, 0)))
        x, active = r.x, r.active
        if r.strikes[0]:
            strike = t + r.strike_time[0]
        t += 1.0 / FPS
    reference = simulate(walker, x0, p, t, max_impacts=5)
    assert [e.kind for e in reference.events] == ["heel_strike"]
    assert abs(strike - reference.heel_strikes[0].time) < 1e-6
    assert abs(strike - 0.504) < 1e-6
    assert np.max(np.abs(x[0] - reference.states[-1])) < 1e-6


def test_kw_knee_limits_and_mapped_equals_loop(kw):
    """Swing-knee spring pulling it straight: knee limits reached, held, released and a
    heel strike, as the reference integrator has them; mapped == loop with limits."""
    walker, stepper, x0, control = kw
    p = walker.control_vector(dict(control, kK2=3.0, phi0K2=0.0, dK2=0.05))
    x, active = stepper.settle(x0[None], p[None], np.zeros((1, 2)), np.zeros((1, 0)))
    t, kinds = 0.0, 0
    for _ in range(14):
        r = stepper.advance(x, p[None], active, np.zeros((1, 0)))
        x, active, t, kinds = r.x, r.active, t + 1.0 / FPS, kinds + r.events[0]
        if r.strikes[0]:
            break
    reference = simulate(walker, x0, p, t, max_impacts=5)
    assert [e.kind for e in reference.events] == ["limit:swing_knee", "limit:stance_knee", "limit:swing_knee",
                                                  "heel_strike"]
    assert kinds == 4
    assert np.max(np.abs(x[0] - reference.states[-1])) < 1e-6
    rng = np.random.default_rng(3)
    n = 6
    xs = np.tile(x0, (n, 1)) + 0.01 * rng.standard_normal((n, 10))
    ps = np.tile(p, (n, 1))
    ps[:, 0] = rng.uniform(0.0, 2.0, n)
    a0 = np.zeros((n, 2))
    xs, a0 = stepper.settle(xs, ps, a0, np.zeros((n, 0)))
    mapped = stepper.advance(xs, ps, a0, np.zeros((n, 0)), duration=0.3)
    assert mapped.events.sum() > n
    for i in range(n):
        single = stepper.advance(xs[i:i + 1], ps[i:i + 1], a0[i:i + 1], np.zeros((1, 0)), duration=0.3)
        np.testing.assert_array_equal(single.x[0], mapped.x[i])
        np.testing.assert_array_equal(single.active[0], mapped.active[i])


def test_froude_scaled_walkers_walk_the_unit_gaits_stretched_in_time(aw_gait, kw):
    """A 1.62 m person (leg L = 0.8586 m): the scaled AW's gait is the unit gait with
    angles kept, rates / sqrt(L), times x sqrt(L), step x L (checked with the reference
    integrator on both walkers), and the prior picks that gait for the SI speed."""
    row, controls, x0 = aw_gait
    small = AnthropomorphicPrior(fps=FPS, height_m=1.62)
    L = small.walker.params.leg_length
    assert abs(L - 0.53 * 1.62) < 1e-15 and abs(small.dims.thigh + small.dims.shank + small.dims.ankle_height - L) < 1e-12
    speed = 5.0 * np.sqrt(L)
    assert small.nearest_gaits(np.array([speed]), np.array([0.7 * L]))[0] == row
    xs = small.gait_states(np.array([row]))[0]
    ps = small.gait_controls(np.array([row]))[0]
    np.testing.assert_allclose(xs, x0 * np.repeat([1.0, 1.0 / np.sqrt(L)], 2), atol=1e-9)
    unit = simulate(AnthropomorphicPrior(fps=FPS).walker, x0, controls, 1.0, max_impacts=1)
    scaled = simulate(small.walker, xs, ps, 1.0, max_impacts=1)
    e1, e2 = unit.heel_strikes[0], scaled.heel_strikes[0]
    assert abs(e2.time - e1.time * np.sqrt(L)) < 1e-9
    np.testing.assert_allclose(e2.x_plus, e1.x_plus * np.repeat([1.0, 1.0 / np.sqrt(L)], 2), atol=1e-9)
    assert abs(float(small.walker.origin_shift(e2.x_minus)) - 0.7 * L) < 1e-8
    state = small.initial(2, np.random.default_rng(0), speed_kmh=speed, step_length=0.7 * L)
    np.testing.assert_array_equal(state.x, np.tile(xs, (2, 1)))
    # KW: the scaled gait file state and controls give the unit step stretched by sqrt(L)
    from problems.track.priors.kneed import KneedPrior

    walker, _, kx0, control = kw
    small_kw = KneedPrior(fps=FPS, substeps=2, height_m=1.62, compile_c=False)
    p_unit, p_small = walker.control_vector(control), small_kw.walker.control_vector(small_kw.scale_controls(control))
    k_unit = simulate(walker, kx0, p_unit, 1.0, max_impacts=1).heel_strikes[0]
    k_small = simulate(small_kw.walker, kx0 * np.repeat([1.0, 1.0 / np.sqrt(L)], 5), p_small, 1.0,
                       max_impacts=1).heel_strikes[0]
    assert abs(k_small.time - k_unit.time * np.sqrt(L)) < 1e-8
    np.testing.assert_allclose(k_small.x_plus, k_unit.x_plus * np.repeat([1.0, 1.0 / np.sqrt(L)], 5), atol=1e-7)


def test_compiled_c_and_casadi_virtual_machine_agree(aw_gait):
    _, controls, x0 = aw_gait
    walker = AnthropomorphicPrior(fps=FPS).walker
    rng = np.random.default_rng(12)
    x = x0 + 0.01 * rng.standard_normal((8, 4))
    p = np.tile(controls, (8, 1))
    a = WalkerStepper(walker, FPS, substeps=8, compile_c=True).advance(x, p, np.zeros((8, 0)), np.zeros((8, 0)),
                                                                        duration=0.6)
    b = WalkerStepper(walker, FPS, substeps=8, compile_c=False).advance(x, p, np.zeros((8, 0)), np.zeros((8, 0)),
                                                                         duration=0.6)
    assert np.all(a.strikes == 1) and np.array_equal(a.strikes, b.strikes)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-10)


def test_aw_phase_noise_retimes_the_walker_on_its_own_trajectory(aw_gait):
    """``phase_sd``: each walker is integrated over dt (1 + e) s, e ~ N(0, phase_sd^2)
    clipped to [-0.9, 2], so its state is the noise-free walker's at that time (to 1e-12),
    while the world clock (stride time) advances by dt."""
    _, controls, _ = aw_gait
    prior = AnthropomorphicPrior(fps=FPS, fixed_controls=controls, dof_rows=QUIET)
    prior.phase_sd = 0.2
    n = 64
    state = prior.initial(1, np.random.default_rng(2), speed_kmh=5.0, step_length=0.7, phase=0.2)
    state = state.take(np.zeros(n, dtype=int))
    after = prior.step(state, np.random.default_rng(5))
    e = np.clip(0.2 * np.random.default_rng(5).standard_normal(n), -0.9, 2.0)
    assert np.ptp(e) > 0.5
    nw = np.zeros((n, prior.stepper.n_w))
    ref = prior.stepper.advance(state.x, np.tile(controls, (n, 1)), state.active, nw, duration=(1 + e) / FPS)
    assert not np.any(ref.strikes)
    np.testing.assert_allclose(after.x, ref.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(after.stride_time, state.stride_time + 1.0 / FPS, rtol=0, atol=1e-15)
