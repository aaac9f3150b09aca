"""Walker priors that keep walking (issue 13 items 1-2): fall rates of unobserved particles.

The numbers asserted here are the measurement of ``python -m problems.track.priors.falls``
at small sizes; the README's "Motion priors" subsection gives the full-size run.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from problems.track.priors import falls
from problems.track.priors.anthropomorphic import AnthropomorphicPrior, StiffnessPrior
from problems.track.priors.kneed import KneedPrior
from problems.track.priors.tables import RESULTS


@pytest.fixture(scope="module")
def aw_feedback():
    return falls.build("aw-feedback-noise")


def test_linearised_stride_maps_have_the_tables_floquet_multipliers(aw_feedback):
    """The feedback's stride maps (central differences of strides on the vectorised RK4
    stepper) against the gait table's multipliers (ocp.stride: adaptive DOP853
    re-simulations): an independent check of A; the LQR loop is stable on every gait."""
    with open(RESULTS / "anthropomorphic" / "table.csv", newline="") as f:
        table = [r for r in csv.DictReader(f) if r["status"] == "solved"]
    rows = np.arange(0, len(table), 8)
    fb = aw_feedback.feedback
    fb.prepare(rows)
    radius = np.max(np.abs(np.linalg.eigvals(fb.A[rows])), axis=1)
    expected = np.array([float(table[r]["max_floquet"]) for r in rows])
    np.testing.assert_allclose(radius, expected, rtol=2e-3)
    closed = np.max(np.abs(np.linalg.eigvals(fb.A[rows] - fb.B[rows] @ fb.gain[rows])), axis=1)
    assert np.all(closed < 1.0)


def test_committed_thesis_law_walkers_fall():
    """Item 1: the (3.15)-(3.16) law as printed loses most walkers within 2 s (its kbar
    reverts to 0.7 and its impulse fit is not a cycle's), noise-free or not."""
    noisy = falls.fall_rate(falls.build("aw-thesis-noise"), 100, 2.0, seed=0)
    assert noisy["fallen_fraction_per_second"][0] > 0.15 and noisy["fallen_fraction_per_second"][1] > 0.5
    tiny = StiffnessPrior(sigma2_kappa=1e-8, sigma2_kbar=1e-8, iota_variance=1e-8)
    quiet = AnthropomorphicPrior(fps=30.0, control="thesis", stiffness=tiny)
    assert falls.fall_rate(quiet, 50, 2.0, seed=0)["fallen_fraction_per_second"][1] > 0.5


@pytest.mark.slow
def test_aw_feedback_noise_free_never_falls_over_10_s():
    """Item 2: 0 falls noise-free over 10 s, particles spread over speeds and step lengths
    (each on the table gait nearest its draw, the feedback aiming at its gait)."""
    r = falls.fall_rate(falls.build("aw-feedback-free"), 100, 10.0, seed=1)
    assert r["fallen"] == 0


@pytest.mark.slow
def test_aw_feedback_with_tracking_noise_loses_under_1_percent_per_s(aw_feedback):
    """Item 2: < 1 %/s of particles fall with the prior's tracking noise over 10 s
    (measured 0.33 %/s with 300 particles, seed 0); the target walk spreads the gaits."""
    rng = np.random.default_rng(2)
    state = aw_feedback.initial(200, rng, speed_sd=0.5, step_sd=0.05)
    speed0 = state.extra["gait_speed"].copy()
    for _ in range(300):
        state = aw_feedback.step(state, rng)
    loss = 100.0 * state.fallen.mean() / 10.0
    assert loss < 1.0, f"{loss:.2f} %/s"
    up = ~state.fallen
    assert np.std(state.extra["gait_speed"][up] - speed0[up]) > 0.2  # km/h, unit walker: the walk moved
    assert np.std(state.extra["gait_step"][up]) > 0.04  # m: a range of step lengths


def test_feedback_controls_set_at_strike_act_from_the_strike(aw_feedback):
    """The stepper applies the controls a strike callback returns for the rest of the
    frame (the stride's stiffness starts at its heel strike, as the linearisation assumes)."""
    stepper = aw_feedback.stepper
    x0, p, _ = aw_feedback.reference_gait(5.0, 0.7)
    x = np.tile(x0, (2, 1))
    nw = np.zeros((2, 0))
    for _ in range(40):
        frame = np.tile(p, (2, 1))
        changed = []

        def hook(idx, xm, pp):
            changed.append(idx)
            after = pp.copy()
            after[:, 0] = np.where(idx == 1, 2.0 * pp[:, 0], pp[:, 0])
            return pp, after

        r = stepper.advance(x, frame, np.zeros((2, 0)), nw, strike_controls=hook)
        if r.strikes.all():
            rest = 1.0 / 30.0 - r.strike_time
            assert rest[0] > 1e-4 and np.allclose(rest, rest[0])
            pre = stepper.advance(x, frame, np.zeros((2, 0)), nw, duration=r.strike_time - 1e-12).x
            assert np.abs(r.x[0] - r.x[1]).max() > 1e-6  # the doubled stiffness acted after the strike
            assert np.abs(pre[0] - pre[1]).max() == 0.0  # and not before it
            return
        x = r.x
    pytest.fail("no heel strike within 40 frames")


def test_kw_feedback_holds_the_unstable_committed_gait():
    """The KW stride map linearised on the stepper has the gait file's multiplier (210;
    RK4 at 16 substeps against the adaptive reference, so 3 %), the LQR loop is stable."""
    import h5py

    prior = KneedPrior(fps=30.0)
    fb = prior.feedback
    fb.prepare(np.array([0]))
    with h5py.File(prior.gait_file(), "r") as f:
        expected = float(f.attrs["max_floquet"])
    assert abs(np.max(np.abs(np.linalg.eigvals(fb.A[0]))) / expected - 1) < 0.03
    assert np.max(np.abs(np.linalg.eigvals(fb.A[0] - fb.B[0] @ fb.gain[0]))) < 0.6


@pytest.mark.slow
def test_kw_feedback_keeps_walking_10_s_where_the_committed_law_falls():
    """Item 2 for the KW: 0 falls over 10 s noise-free and with the feedback law's default
    (impulse) noise; the committed 4.1.4 law without noise and the gait's own fixed controls
    all fall within 4 s (the law draws its per-stride controls from
    results/gaits/kneed/table.csv; with the table at aa79eda, 167 solved rows, as at 5858334's
    144: all 30 by 2 s, seed 3). The law with its noise: ``test_kw_thesis_law_with_noise_all_falls_within_4_s``."""
    for case in ("kw-feedback-free", "kw-feedback-noise"):
        assert falls.fall_rate(falls.build(case), 30, 10.0, seed=3)["fallen"] == 0, case
    r = falls.fall_rate(falls.build("kw-thesis-free"), 30, 4.0, seed=3, spread=False)
    assert r["fallen_fraction_per_second"][-1] == 1.0


@pytest.mark.slow
def test_kw_thesis_law_with_noise_all_falls_within_4_s():
    """The thesis's 4.1.4 law with its noise falls (all 30 particles within 4 s, seed 3).
    With the committed KW table at dfd2fcf (185 solved rows the law draws its per-stride
    controls from): fallen 0.57 / 0.90 / 0.97 / 1.00 at 1 / 2 / 3 / 4 s. With the tables at
    aa79eda (167 rows), 5858334 (144) and 529aa49 (179) one particle of 30 still stood at
    4 s (0.97; all 30 by 5 s), so this was a strict xfail until dfd2fcf; with the tables at
    16fd24c and before all 30 fell by 4 s. The result depends on the table's rows."""
    r = falls.fall_rate(falls.build("kw-thesis-noise"), 30, 4.0, seed=3, spread=False)
    assert r["fallen_fraction_per_second"][-1] == 1.0, r["fallen_fraction_per_second"]
