"""The priors' random parts: the Rao-Blackwellised stride stiffness of the AW prior against
a brute-force Gaussian conditioning of the whole (3.15)-(3.16) model, the toe-off impulse
distributions, the (3.17) process with its truncated noise and limits, the KW controls."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy import stats

from problems.track.priors import dofs3d
from problems.track.priors.anthropomorphic import AnthropomorphicPrior, StiffnessPrior
from problems.track.priors.state import DOF, DOF_NAMES
from problems.track.priors.tables import RESULTS


@pytest.fixture(scope="module")
def aw():
    """The thesis's (3.15)-(3.16) control law (the default "feedback" law is tested in
    test_track_priors_falls.py)."""
    return AnthropomorphicPrior(fps=30.0, control="thesis")


def _brute_force(m0, v0, kappas, stride_of, prior: StiffnessPrior):
    """Means/covariance of (kbar_1..kbar_S, kappa_1..kappa_T) as affine maps of independent
    Gaussians u = (kbar_1, e_1..e_{S-1}, eps_1..eps_T); returns a conditioning function."""
    n_s, n_t = stride_of[-1] + 1, len(kappas)
    dim = 1 + (n_s - 1) + n_t
    mean_u = np.zeros(dim)
    mean_u[0] = m0
    var_u = np.concatenate([[v0], np.full(n_s - 1, prior.sigma2_kbar), np.full(n_t, prior.sigma2_kappa)])
    a, b = prior.beta * prior.mu_kappa, 1 - prior.beta
    rows, consts = [np.eye(dim)[0]], [0.0]
    for s in range(1, n_s):
        rows.append(b * rows[-1] + np.eye(dim)[s])
        consts.append(a + b * consts[-1])
    kbar_rows = np.array(rows)
    kappa_rows = np.array([kbar_rows[stride_of[t]] + np.eye(dim)[n_s + t] for t in range(n_t)])
    kappa_consts = np.array([consts[stride_of[t]] for t in range(n_t)])
    cov_u = np.diag(var_u)

    def condition(target_row, target_const, upto):
        """Mean and variance of target given kappa_1..kappa_upto."""
        mu_t = target_row @ mean_u + target_const
        var_t = target_row @ cov_u @ target_row
        if upto == 0:
            return mu_t, var_t
        obs = kappa_rows[:upto]
        mu_o = obs @ mean_u + kappa_consts[:upto]
        s_oo = obs @ cov_u @ obs.T
        s_to = target_row @ cov_u @ obs.T
        gain = np.linalg.solve(s_oo, s_to)
        return mu_t + gain @ (kappas[:upto] - mu_o), var_t - gain @ s_to

    return condition, kbar_rows, consts, kappa_rows, kappa_consts


def test_rao_blackwellised_kbar_equals_brute_force_conditioning(aw):
    rng = np.random.default_rng(4)
    state = aw.initial(1, rng)
    m0, v0 = state.extra["kbar_mean"][0], state.extra["kbar_var"][0]
    strikes_after = {5, 11, 12, 20}  # frames whose heel strike ends a stride
    kappas, stride_of, predictive = [], [], []
    extra, stride = state.extra, 0
    for t in range(26):
        predictive.append((extra["kbar_mean"][0], extra["kbar_var"][0] + aw.stiffness.sigma2_kappa))
        _, _, extra = aw.sample_controls(dataclasses.replace(state, extra=extra), rng)
        kappas.append(extra["kappa"][0])
        stride_of.append(stride)
        if t in strikes_after:
            extra = aw.after_strikes(extra, np.array([True]), state, np.zeros(1), np.zeros(1), rng)
            stride += 1
    kappas, stride_of = np.array(kappas), np.array(stride_of)
    condition, kbar_rows, consts, kappa_rows, kappa_consts = _brute_force(m0, v0, kappas, stride_of, aw.stiffness)
    for t in range(len(kappas)):
        mean, var = condition(kappa_rows[t], kappa_consts[t], t)  # predictive of kappa_t given kappa_<t
        assert abs(mean - predictive[t][0]) < 1e-10
        assert abs(var - predictive[t][1]) < 1e-10
    mean, var = condition(kbar_rows[-1], consts[-1], len(kappas))
    assert abs(mean - extra["kbar_mean"][0]) < 1e-10 and abs(var - extra["kbar_var"][0]) < 1e-10


def test_iota_fit_is_the_report_fit_and_gamma_has_its_mean_and_variance(aw):
    summary = json.loads((RESULTS / "anthropomorphic" / "summary.json").read_text())
    np.testing.assert_allclose(aw.iota_fit, summary["iota_bilinear_fit"]["coefficients_c0_c1_c2_c3"], rtol=1e-9)
    n = 200_000
    x_minus = np.tile([-0.35, 0.35, -1.6, -1.2], (n, 1))
    extra = {"iota": np.zeros(n)}
    p = aw.strike_controls(extra, np.arange(n), x_minus, np.zeros((n, 2)), np.random.default_rng(5))
    c = aw.iota_fit
    mean = c[0] + c[1] * -1.6 + c[2] * -1.2 + c[3] * 1.92
    iota = p[:, 1]
    np.testing.assert_array_equal(iota, extra["iota"])
    assert np.all(iota > 0)
    assert abs(iota.mean() - mean) < 4 * 0.05 / math.sqrt(n)
    assert abs(iota.var() / 0.05 ** 2 - 1) < 0.02


def test_truncated_normal_matches_scipy_including_tails():
    rng = np.random.default_rng(6)
    for a, b in ((-1.0, 2.0), (3.0, 4.0), (-9.0, -8.5), (0.0, np.inf), (-np.inf, np.inf), (12.0, 30.0)):
        z = dofs3d.truncated_normal(np.full(100_000, a), np.full(100_000, b), rng)
        assert np.all((z >= a) & (z <= b))
        ref = stats.truncnorm(a, b)
        assert abs(z.mean() - ref.mean()) < 5 * ref.std() / math.sqrt(z.size) + 1e-12
        assert abs(z.std() / ref.std() - 1) < 0.02


def test_second_order_process_3_17_and_alpha_at_60_hz():
    row = dofs3d.TABLE_3_1["stance_knee"]
    assert row.alpha_at(1 / 30) == 0.75 and abs(row.alpha_at(1 / 60) - math.sqrt(0.75)) < 1e-15
    psi, prev, dt = np.array([[0.4]]), np.array([[0.3]]), 1 / 60
    out = dofs3d.second_order_step(psi, prev, dt, alpha=row.alpha_at(dt), k=row.k, rest=row.rest, sigma=0.0,
                                   lower=row.lower, upper=row.upper, rng=np.random.default_rng(0))
    expected = 0.4 + dt * math.sqrt(0.75) * (0.4 - 0.3) / dt + dt ** 2 * 20 * (0 - 0.4)
    assert abs(out[0, 0] - expected) < 1e-15
    # with noise: mean and spread of the acceleration noise are N(0, sigma^2) (limits far away)
    many = dofs3d.second_order_step(np.full((50_000, 1), 1.0), np.full((50_000, 1), 1.0), dt, alpha=0.9, k=0.0,
                                    rest=0.0, sigma=50.0, lower=-np.inf, upper=np.inf, rng=np.random.default_rng(1))
    eta = (many[:, 0] - 1.0) / dt ** 2
    assert abs(eta.mean()) < 5 * 50 / math.sqrt(50_000) and abs(eta.std() / 50 - 1) < 0.02


def test_table_3_1_rows():
    t = dofs3d.TABLE_3_1
    assert (t["torso_up"].alpha, t["torso_up"].k, t["torso_up"].sigma) == (0.75, 0.0, 300.0)
    for name in ("hip_front", "hip_up", "ankle_side", "ankle_front"):
        assert (t[name].lower, t[name].upper) == (-math.pi / 8, math.pi / 8)
    assert (t["swing_knee"].alpha, t["swing_knee"].k, t["swing_knee"].sigma) == (0.9, 15.0, 300.0)
    assert (t["stance_knee"].lower, t["stance_knee"].upper) == (0.0, math.pi)


def test_dofs_respect_their_limits_and_swing_knee_rest(aw):
    rng = np.random.default_rng(7)
    state = aw.initial(300, rng, speed_sd=0.3, step_sd=0.05, phase=0.2)
    arrays = aw.dof_arrays(state.x, state.stance_left)
    swing = np.where(state.stance_left, DOF["r_knee"], DOF["l_knee"])
    psi_hip = state.x[:, 0] - state.x[:, 1]
    np.testing.assert_allclose(arrays["rest"][np.arange(300), swing], 5 * psi_hip)
    stance = np.where(state.stance_left, DOF["l_knee"], DOF["r_knee"])
    assert np.all(arrays["k"][np.arange(300), stance] == 20.0)
    lo, hi = arrays["lower"], arrays["upper"]
    closest = np.full(len(DOF_NAMES), np.inf)
    for _ in range(45):
        state = aw.step(state, rng)
        assert np.all((state.psi >= lo) & (state.psi <= hi))
        closest = np.minimum(closest, np.min(np.minimum(state.psi - lo, hi - state.psi), axis=0))
    assert np.all(np.isfinite(state.psi))
    # the truncation is exercised: knees and ankles come within 0.01 rad of a limit
    assert np.all(closest[[DOF[d] for d in ("l_knee", "r_knee", "l_ankle_side", "r_ankle_side")]] < 0.01)


def test_kw_controls_follow_4_1_4():
    from problems.track.priors.kneed import KneedPrior

    prior = KneedPrior(fps=30.0, substeps=4, slope_deg=4.3, compile_c=False, control="thesis")
    rng = np.random.default_rng(8)
    state = prior.initial(20_000, rng, speed_kmh=5.0, step_length=0.7)
    p, eta, extra = prior.sample_controls(state, rng)
    names = prior.walker.control_names
    gamma = math.radians(4.3)
    for name, value in (("dK1", 0.05), ("dK2", 0.05), ("kK2", 0.0), ("dTo", 1.5), ("phi0To", -gamma / 3)):
        np.testing.assert_allclose(p[:, names.index(name)], value, rtol=0, atol=1e-15)
    mu, _, _ = prior.stride_prior(np.array([5.0]), np.array([0.7]))
    t = prior.table
    near = t.nearest(5.0, 0.7, 4.3, k=4)[0]
    np.testing.assert_allclose(mu[0], t.controls[near][:, [t.control_names.index(k) for k in ("kK1", "kH", "kTo")]]
                               .mean(axis=0))
    # (4.11) from eta = 0: eta = s zeta, zeta standard Cauchy: median |eta| = s
    assert abs(np.median(np.abs(eta)) / 0.002 - 1) < 0.05
    iota = prior.strike_controls(extra, np.arange(state.n), state.x, p, rng)[:, names.index("iota")]
    assert abs(iota.mean() / 0.015 - 1) < 0.03


def test_torso_coupling_springs_the_torso_heading_to_the_plane(aw):
    """``torso_coupling`` K: the torso_up row of (3.17) gets the spring K (1/s^2) towards the
    plane heading of the state stepped from; with sigma 0 one frame is exactly
    psi + dt alpha psidot + dt^2 K (heading - psi); K 0 leaves the row as given."""
    import copy

    prior = copy.copy(aw)
    prior.rows = dict(aw.rows, torso_up=dofs3d.DofParams(0.75, 0.0, 0.0, 0.0))
    rng = np.random.default_rng(3)
    state = prior.initial(6, rng, phase=0.3, heading=0.4)
    psi = state.psi.copy()
    up = DOF["torso_up"]
    psi[:, up] = state.heading + np.linspace(-0.3, 0.3, 6)
    prev = psi.copy()
    prev[:, up] -= 0.01  # turning at 0.3 rad/s
    state = dataclasses.replace(state, psi=psi, psi_prev=prev)
    dt = prior.dt
    expected = psi[:, up] + 0.75 * 0.01 + dt * dt * 1000.0 * (state.heading - psi[:, up])
    plain = prior.dof_arrays(state.x, state.stance_left)
    assert prior.couple_torso(plain, state.heading) is plain  # K 0: unchanged
    prior.torso_coupling = 1000.0
    coupled = prior.couple_torso(plain, state.heading)
    np.testing.assert_array_equal(coupled["rest"][:, up], state.heading)
    assert np.all(coupled["k"][:, up] == 1000.0) and not np.any(plain["k"][:, up])
    others = np.delete(np.arange(len(DOF_NAMES)), up)
    np.testing.assert_array_equal(coupled["k"][:, others], plain["k"][:, others])
    after = prior.step(state, rng)
    assert not np.any(after.stride_time < state.stride_time)  # no heel strike on this frame
    np.testing.assert_allclose(after.psi[:, up], expected, rtol=0, atol=1e-12)
