"""Load-weighted foot terms of the smoothing energy (not in the thesis): a LOADED sole
point does not slide and sits on the plane; an unloaded one may roll or hover.

Why. The thesis's tangential-speed term (6.13)-(6.14) gates each contact point by its
height alone. Real soles roll near the ground at heel strike and push-off, so a height
gate cannot tell a rolling unloaded point from a loaded one: at Table 6.1's sigma_pdot
(0.05 m/s at 30 Hz) the term is large at the truth, and the smoother's default runs it at
0.8 m/s (:data:`problems.smooth.smoother.CALIBRATED_SIGMA_PDOT`), too loose to stop skate.
The distributed contact (:mod:`problems.smooth.forces`) already gives each sole point's
force f_k in closed form, so each point's share of the body's weight,

    s_k = u . f_k / g          (f_k per unit body mass, m/s^2; g = 9.80665 m/s^2; u up),

says how much it carries (0 for a point off the ground, about 1/2 for each of two points of
a foot in single stance).

What. Per inverse-dynamics frame t and sole point k, the residuals

    e_slide,k  = s_k (I - u u^T) pdot_k / sigma_slide     (3, m/s over m/s)
    e_height,k = s_k d_k / sigma_height                   (1, m over m)

(pdot_k the point's forward-difference velocity, d_k its height over the estimated plane),
with the term E_foot = 1/2 sum_t |e_t|^2: a sum of squares, so the smoother's Gauss-Newton
Hessian (:mod:`problems.smooth.hessian`) models it by J^T J like E_root. sigma_slide and
sigma_height are given at 30 Hz and are (*) deviations of Table 6.1's rescaling (times
sqrt(rate / 30)), so that the sum over frames means the same at every rate.

Vertical. The share s_k = u . f_k / g and the slide's projection use the file's ``up`` u,
not the estimated ground normal n: the slide residual says how loaded feet move, not where
the plane is (only e_height does), and with n the ground's lateral tilt, which the energy
hardly determines (friction absorbs a tilted gravity), followed the slide residual (1 s
cuts of the corpus walk / run, one 30 Hz stage, 60 iterations: ground 5.72 / 5.04 deg off
with n, 4.34 / 3.65 with u; skate 7.6 / 16.2 mm with n, 9.2 / 16.9 with u). On a floor
tilted by a few degrees the difference is that of cos(tilt) in the slide.

Force smoothness (``sigma_dforce``). The unilateral forces are eliminated per frame and
nothing else priced a change of a foot's load between frames: the smoother's GRF is
m (a_com - g) of its result to 1 %, and a 1 mm jitter of the body at 60 Hz is a swing of
about one body weight. On the corrupted OpenSim walk (corpus clip, 1.2 s, one 60 Hz stage)
the result slammed the right foot down in one frame at 0.38 s (3868 N = 5.4 body weights,
11 frames after the plate's heel strike) and its stance GRF swung 61-1520 N: vertical GRF
r 0.79 / 0.53 against the plates, stance peak 84 / 401 % off, while the clean clip's own
inverse dynamics (3 Hz fit, true ground) meets them (r 0.95 / 0.99, peaks within 2 %). So
each foot's total force F (per unit mass, 3 components) joins the joint torques in the
smoothness term (6.10): 1/2 sum_t |F_t - F_t-1|^2 / sigma_dforce^2 (energy term
``force_smooth``; :func:`foot_force_channels` are appended to ``tau_scaled``), sigma_dforce
a (+) deviation (times sqrt(30 / rate)) of 1.1 m/s^2 per frame at 30 Hz: the
maximum-likelihood RMS of the feet's force differences at the training clip's truth (first
DeepMimic walk cycle, 3 Hz fit, true ground: 1.06 left, 1.19 right; the OpenSim plates' own:
0.50). Measured without -> with it (one stage at the clip's rate, at most 150 iterations,
one thread; the OpenSim walk whole, the others their first second; one-off runs of what
``python -m problems.smooth.foot_compare --corpus DIR --clip NAME --iterations 150`` (with
``--seconds 2`` for the OpenSim walk; ``--dforce 0``: without) runs): OpenSim walk GRF r 0.79 / 0.53 -> 0.97 / 0.90 (left / right), stance
peak 84 / 401 -> 15.8 / 17.6 % off, MPJPE 40.28 -> 39.48 mm, acceleration error 5.60 ->
4.33, sole float 2.09 -> 1.33 mm, skate 6.49 -> 7.09 mm, ground 0.60 -> 0.63 deg, converged
in 85 iterations (before: not in 99); deepmimic_walk-global MPJPE 45.05 -> 44.87, float 3.74
-> 3.24, skate 10.40 -> 10.63, ground 3.42 -> 3.57 deg; deepmimic_run-global MPJPE 46.47 ->
45.87, acceleration 42.5 -> 43.1, skate 16.6 -> 10.0, float 17.0 -> 7.9, ground 1.14 -> 0.62
deg. sigma_dforce 0.5: run MPJPE 48.37; 2.0: OpenSim peaks 31 / 27 % off.

Default 0.5 since session 13 (was 1.1): the OpenSim plates' own RMS force difference (0.50,
measured truth, where the 1.1 came from a 3 Hz fit of the DeepMimic walk, whose own noise
it carries); on the whole corpus cases of run 6b87578-60hz it moved the OpenSim stance
peaks from 23.0 / 21.4 % (global) and 4.7 / 44.7 % (pelvis-relative) to 7.3 / 7.1 and
5.5 / 21.0 % (``results/smooth/grf_lever/grf_lever.txt``); judged on the whole corpus in
the run ``results/smooth/53f68c3-60hz`` (kept: 5 of 12 targets met, as before; in git history:
``git show b5d6b48:results/smooth/53f68c3-60hz/metrics.md``). Its feet against 6b87578-60hz (``results/smooth_feet/53f68c3/feet_old_new.txt``):
run-global float 11.52 -> 4.48 mm, walk-global sole skate 17.1 -> 14.6 mm, but run-relative float
0.00 -> 18.85 mm (the result flies longer: pelvis height range 110 -> 231 mm, clean 121),
OpenSim-relative skate 17.05 -> 19.79 mm and walk-global tilt 2.99 -> 3.29 deg.

Default 0.45 since session 16 (was 0.5): whole-case solves of the three cases the lever moves
most against run 8eca87a-60hz (in git history: ``git show dec74f1:results/smooth/8eca87a-60hz/metrics.md``;
``results/smooth/dforce_lever/README.md``, session 16): the
pelvis-relative OpenSim track's right stance peak 21.0 -> 16.0 % off the plates (the item-5
peak target, <= 20 %; the miss came from the clip-start pelvis path,
``results/smooth/grf_peak``), its ground angle 0.996 -> 0.962 deg; the world-frame OpenSim
peaks 3.3 / 6.1 -> 0.8 / 6.2 %; deepmimic_jump-global's plane and gravity 0.990 -> 0.95 deg.
0.4 was tried first and its whole-corpus run lost jump-global's plane (1.009 deg; reverted in
69bca73). The value is chosen on the one clip with force plates, where the peak target is
measured, and deepmimic_jump-global was solved at 0.45 before the choice; the other five
DeepMimic cases are the held-out check, judged on the whole corpus re-run at this default (the
decision rule: targets met not fewer, none lost): ``results/smooth/1b1d205-60hz``, 7 -> 8 of
12 met (the stance peak, 16 %), none lost (``python results/smooth/targets_diff.py
dec74f1:results/smooth/8eca87a-60hz results/smooth/1b1d205-60hz``); it costs run-relative's
acceleration ratio 1.45 -> 1.51x and float 14.6 -> 16.2 mm (both missed before).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca

from dynamics.gravity import STANDARD_GRAVITY

TABLE_RATE_HZ = 30.0


@dataclass(frozen=True)
class FootTerms:
    """Deviations of the load-weighted foot terms (module docstring), at ``rate_hz``:
    sigma_slide (m/s) of a fully loaded point's tangential speed, sigma_height (m) of its
    height over the plane (None: that residual is left out); share_floor (None: off): each
    residual's factor s_k becomes s_k / sqrt(|s_k| + share_floor), about sqrt(s_k) for a
    loaded point, so that the energy grows with the load itself rather than its square (a
    point carrying a quarter of the body costs a quarter, not a sixteenth), and smooth at
    s_k = 0 (slope 1 / sqrt(share_floor))."""

    sigma_slide: float | None = 0.05
    sigma_height: float | None = 0.005
    share_floor: float | None = None
    sigma_dforce: float | None = 0.45
    rate_hz: float = TABLE_RATE_HZ

    def __post_init__(self) -> None:
        for name in ("sigma_slide", "sigma_height", "share_floor", "sigma_dforce"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"FootTerms.{name} must be a positive finite number or None, got {value!r}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"FootTerms.rate_hz must be positive, got {self.rate_hz!r}")

    def at_rate(self, rate_hz: float) -> FootTerms:
        """These deviations rescaled to ``rate_hz`` ((*) of Table 6.1: times sqrt(rate / 30))."""
        k = math.sqrt(rate_hz / self.rate_hz)
        scale = lambda s: None if s is None else s * k  # noqa: E731
        return replace(self, sigma_slide=scale(self.sigma_slide), sigma_height=scale(self.sigma_height),
                       sigma_dforce=None if self.sigma_dforce is None else self.sigma_dforce / k,
                       rate_hz=float(rate_hz))

    def n_residuals(self, n_points: int) -> int:
        """Length of :func:`foot_residuals`'s vector for ``n_points`` sole points."""
        return n_points * ((3 if self.sigma_slide is not None else 0) + (1 if self.sigma_height is not None else 0))


def load_shares(forces, vertical):
    """s_k = u . f_k / g (1 x N) of the forces ``forces`` (3 x N, per unit body mass, m/s^2)
    along ``vertical`` u (3, unit)."""
    return ca.mtimes(vertical.T, forces) / STANDARD_GRAVITY


def foot_residuals(forces, heights, velocities, vertical, terms: FootTerms):
    """The residual vector e (module docstring) of one frame: ``forces`` (3 x N, m/s^2 per
    unit mass), ``heights`` (1 x N, m, over the estimated plane), ``velocities`` (3 x N, m/s)
    of the N sole points, ``vertical`` the file's up u (3, unit); ``terms`` already at the
    stage's rate. Slide residuals first (point-major, 3 each), then heights."""
    s = load_shares(forces, vertical)
    if terms.share_floor is not None:
        s = s / ca.sqrt(ca.fabs(s) + terms.share_floor)
    parts = []
    if terms.sigma_slide is not None:
        tangential = velocities - ca.mtimes(vertical, ca.mtimes(vertical.T, velocities))
        parts.append(ca.vec(tangential * ca.repmat(s, 3, 1)) / terms.sigma_slide)
    if terms.sigma_height is not None:
        parts.append((s * heights).T / terms.sigma_height)
    return ca.vertcat(*parts)


def foot_force_channels(forces, segments, terms: FootTerms):
    """Each foot's total contact force (per unit body mass, 3 components, m/s^2) over
    sigma_dforce: channels whose frame-to-frame differences the torque-smoothness term
    prices like joint torques. ``segments``: the segment of each of the N points."""
    feet = sorted(set(segments))
    out = []
    for foot in feet:
        idx = [k for k, s in enumerate(segments) if s == foot]
        out.append(ca.sum2(forces[:, idx]))
    return ca.vertcat(*out) / terms.sigma_dforce
