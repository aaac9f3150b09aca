"""The constants of the smoothing energy: thesis Table 6.1 (for 30 Hz) and their rescaling
to a frame rate, the robust data term's constants (6.22)/(6.23) and the contact law's
(6.2)-(6.7).

Units. The thesis gives the root-force, root-torque and torque-difference deviations
without units. Here every force and torque in the energy is **per unit body mass** (root
force N/kg = m/s^2, root torque and joint torques N m/kg), as the contact law of SPEC
section 5 is: read as newtons, sigma_rf = 0.05 N would make a 1 N residual on a 70 kg body
cost as much as a 5 cm data error at every joint, and no mocap clip could be smoothed
without being flattened. Lengths are metres, velocities m/s.

Rescaling (Table 6.1): at N Hz the (*) deviations (sigma_rf, sigma_rtau, sigma_pdot,
sigma_d, and the pose prior's sigma_pose) are multiplied by sqrt(N / 30) and the (+) ones (sigma_dtau, a_d) by
sqrt(30 / N), so that sums over frames mean the same at every rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping

from problems.smooth.foot_terms import FootTerms

TABLE_RATE_HZ = 30.0
"""The frame rate Table 6.1's values are given for."""

SIGMA_DTAU_BY_JOINT: Mapping[str, float] = MappingProxyType({
    "l_shoulder": 0.001, "r_shoulder": 0.001, "l_elbow": 0.001, "r_elbow": 0.001,
    "l_ankle_pron": 0.001, "r_ankle_pron": 0.001,
    "l_hip": 0.1, "r_hip": 0.1, "lumbar": 0.1, "l_ankle_flex": 0.1, "r_ankle_flex": 0.1,
    "l_knee": 0.5, "r_knee": 0.5,
})
"""sigma_dtau of Table 6.1 (at 30 Hz, N m/kg per frame) by joint of ``Body3D`` (the
pelvis-thorax joint is ``lumbar``; a ball joint's three torque components share it)."""


@dataclass(frozen=True)
class Weights:
    """Deviations and weights of the energy at ``rate_hz`` (defaults: Table 6.1 at 30 Hz).

    sigma_rf (m/s^2), sigma_rtau (N m/kg): root force and torque per unit mass (6.9);
    sigma_dtau: per joint (``SIGMA_DTAU_BY_JOINT``), N m/kg (6.10);
    a_d, b (1/m): penetration exp(-b d) (6.12); sigma_pdot (m/s): tangential contact
    point speed (6.13); sigma_d (m), d0 (m): pelvis height (6.15); sigma_g: gravity
    against the normal (6.16); sigma_up_relative (rad): gravity against the file's nominal
    up on pelvis-relative tracks only (not in the thesis, :mod:`problems.smooth.energy`),
    not rescaled (one term); a_q: quaternion norm (6.21, not in the table);
    student_n, sigma_e (m): robust data term (6.22)/(6.23);
    sigma_pose: deviation of the weak pose prior (not in the thesis; see
    :mod:`problems.smooth.energy`) per joint coordinate from the kinematic fit, in the
    coordinate's own unit (quaternion component, about half the rotation angle in rad;
    hinge angle, rad), a (*) deviation.
    a_support, a_support_world, support_height (m), support_softness (m): the support term
    (not in the thesis; :mod:`problems.smooth.energy`), a log(1 + h+^2 / support_height^2)
    per frame of the smooth positive part h+ of the frame's lowest contact point height (a
    soft minimum with softness support_softness), a = a_support on pelvis-relative tracks,
    a_support_world on world-frame ones. Weights per frame at ``rate_hz``, rescaled by
    rate_hz / N (so that their sum over the frames of a clip means the same at every rate);
    0 (Table 6.1, the defaults here) leaves the term out. support_speed (m/s; None: ungated):
    each frame's support term divided by 1 + v^2 / support_speed^2, v the tangential speed of
    its lowest point (a flight's swinging sole; not rescaled).
    sigma_tilt (rad; None: no such term, Table 6.1): the ground normal's deviation from the
    start plane's (not in the thesis, :mod:`problems.smooth.energy`), one term, not rescaled;
    sigma_tilt_world (rad; None: sigma_tilt): the same on world-frame tracks (as a_support_world).
    sigma_g_tie_world (rad; None: no such term, the thesis): on world-frame tracks only, gravity tied
    to the ground's normal at second order, |n x dir_g|^2 / (2 sigma^2) = sin^2(angle) / (2 sigma^2),
    beside (6.16)'s quartic tie (not in the thesis, :mod:`problems.smooth.energy`), one term, not rescaled.
    """

    rate_hz: float = TABLE_RATE_HZ
    sigma_rf: float = 0.05
    sigma_rtau: float = 0.01
    sigma_dtau: Mapping[str, float] = field(default_factory=lambda: SIGMA_DTAU_BY_JOINT)
    a_d: float = 1.0
    b: float = 100.0
    sigma_pdot: float = 0.05
    sigma_d: float = 1.0
    d0: float = 1.0
    sigma_g: float = 1e-5
    sigma_up_relative: float = math.radians(0.1)
    a_q: float = 1e5
    student_n: float = 150.0
    sigma_e: float = 0.005
    sigma_pose: float = 0.1
    a_support: float = 0.0
    sigma_tilt: float | None = None
    a_support_world: float = 0.0
    support_height: float = 0.01
    support_softness: float = 0.002
    support_speed: float | None = None
    sigma_tilt_world: float | None = None
    sigma_g_tie_world: float | None = None

    def __post_init__(self) -> None:
        for name in ("rate_hz", "sigma_rf", "sigma_rtau", "b", "sigma_pdot", "sigma_d", "sigma_g", "sigma_up_relative",
                     "student_n", "sigma_e", "sigma_pose", "support_height", "support_softness"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"Weights.{name} must be a positive finite number, got {value!r}")
        for name in ("a_d", "a_q", "d0"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"Weights.{name} must be finite")
        for name in ("a_support", "a_support_world"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"Weights.{name} must be a finite number >= 0, got {getattr(self, name)!r}")
        if self.support_speed is not None and not (math.isfinite(self.support_speed) and self.support_speed > 0):
            raise ValueError(f"Weights.support_speed must be None or a positive finite number, got {self.support_speed!r}")
        for name in ("sigma_tilt", "sigma_tilt_world", "sigma_g_tie_world"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"Weights.{name} must be None or a positive finite number, got {value!r}")
        object.__setattr__(self, "sigma_dtau", MappingProxyType(dict(self.sigma_dtau)))

    def at_rate(self, rate_hz: float) -> Weights:
        """These weights (given at ``self.rate_hz``) rescaled to ``rate_hz`` as Table 6.1 says."""
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate must be a positive number of Hz, got {rate_hz!r}")
        up = math.sqrt(rate_hz / self.rate_hz)      # (*)
        down = 1.0 / up                             # (+)
        return replace(self, rate_hz=float(rate_hz), sigma_rf=self.sigma_rf * up,
                       sigma_rtau=self.sigma_rtau * up, sigma_pdot=self.sigma_pdot * up,
                       sigma_d=self.sigma_d * up, sigma_pose=self.sigma_pose * up,
                       sigma_dtau={k: v * down for k, v in self.sigma_dtau.items()}, a_d=self.a_d * down,
                       a_support=self.a_support * self.rate_hz / rate_hz,
                       a_support_world=self.a_support_world * self.rate_hz / rate_hz)

    def torque_sigmas(self, torque_names: tuple[str, ...]) -> list[float]:
        """sigma_dtau of every entry of ``Body3D.joint_torque_names``."""
        out = []
        for name in torque_names:
            joint = name if name in self.sigma_dtau else name.rsplit("_", 1)[0]
            if joint not in self.sigma_dtau:
                raise KeyError(f"no sigma_dtau for torque {name!r}")
            out.append(self.sigma_dtau[joint])
        return out


CALIBRATED_SIGMA_DTAU_ARMS: Mapping[str, float] = MappingProxyType({"shoulder": 0.176, "elbow": 0.037})
"""N m/kg per frame at 30 Hz: sigma_dtau (6.10) of the shoulders and elbows (both sides), the
mean of left and right of the maximum-likelihood values at the training clip's truth
(``python -m problems.smooth.calibrate``: shoulders 0.2146 / 0.138, elbows 0.04799 /
0.02676), the smoother's default. Table 6.1's 0.001 is 140-200x below them (and 400-660x
below the clean DeepMimic run's torque differences) and froze the arms: corpus
deepmimic_run-global, first second, one 30 Hz stage, 100 iterations, arms MPJPE 81.5 mm
with Table 6.1, 53.3 with these. Measured on first-second cuts (the same runs), MPJPE /
acceleration error / ground tilt, Table 6.1 -> these arms -> every joint calibrated
(hips 0.86, lumbar 0.39, ankle flexion 0.26, knees 0.24 as well): run-global 56.8 / 51.9 /
4.3 deg -> 48.6 / 46.8 / 1.0 -> 46.8 / 43.9 / 4.2; deepmimic_walk-global 45.2 / 25.4 / 2.7
-> 46.6 / 24.6 / 4.8 -> 47.8 / 38.8 / 9.6; opensim_gait2354_walk-global (0.6 s at 60 Hz)
41.2 / 6.9 / 1.3 -> 43.1 / 8.2 / 1.2 -> 46.0 / 9.1 / 2.0. The arms alone are the better
mean of the three (MPJPE 46.1 against 47.7 and 46.8, acceleration 26.5 against 28.1 and
30.6), the walks lose 1.4-1.9 mm with them; the legs and trunk keep Table 6.1's (every
joint calibrated made the walks rougher). A choice made on corpus cuts, so in-sample for
those clips."""
SIGMA_TILT = math.radians(0.5)
"""rad: the smoother's sigma_tilt (not in the thesis; :mod:`problems.smooth.energy`), the lead's
choice after smooth-feet's measurement (first second of corpus deepmimic_walk-global, one 30 Hz
stage, foot terms on: with ground and gravity held at the start plane MPJPE 47.4 -> 45.3 mm,
acceleration error 29.1 -> 21.8, float 12.4 -> 5.0 mm, ground 7.2 -> 1.6 deg); the start plane
was 0.34-1.58 deg off on the 4 world-frame cuts."""
SIGMA_TILT_WORLD = math.radians(0.1)
"""rad: the smoother's sigma_tilt_world, the tilt prior on world-frame tracks (pelvis-relative ones
keep SIGMA_TILT), the lead's choice after smooth-feet's whole-case measurement at 53f68c3, 60 Hz
(`results/smooth_feet/53f68c3/README.md`), 0.5 -> 0.1 deg: ground / gravity angle deepmimic_walk-global
3.29 / 3.20 -> 0.84 / 1.14 deg, deepmimic_jump-global 1.26 / 1.49 -> 0.63 / 0.45, opensim walk-global
0.53 / 0.60 -> 0.65 / 0.59, MPJPE within 0.8 mm; on opensim walk-relative 0.1 deg hurt (1.00 -> 1.36 deg),
so relative tracks keep 0.5 deg."""
SIGMA_G_TIE_WORLD = 1e-4
"""rad (0.0057 deg): the smoother's sigma_g_tie_world (not in the thesis), gravity tied to the ground's
normal at second order on world-frame tracks. Why: (6.16)'s (n . dir_g + 1)^2 ~ angle^4 / 4 is so flat
near zero that the root term set gravity 0.31 deg past the plane's normal on the corpus walk (gravity
1.14 deg off with the plane 0.84; `results/smooth/gravity_gap`). Measured on the 4 world-frame corpus
cases, whole case at 60 Hz (`results/smooth/gravity_tie/README.md`, at e826a78), gravity angle without
-> with: deepmimic_walk 1.140 -> 0.904, jump 0.446 -> 0.593, run 0.353 -> 0.430, opensim walk 0.594 ->
0.692 deg, gravity on the normal within 0.001 deg, MPJPE within 1 mm. Pelvis-relative tracks keep their
own gravity-along-up prior and are unchanged."""
SUPPORT_WEIGHT = 100.0
"""Weight per frame at 30 Hz of the support term on pelvis-relative tracks
(:mod:`problems.smooth.energy`, not in the thesis; the smoother's default, world-frame tracks: 0, their data hold
the root's height). First second of the corpus clips, one stage at the data rate, 100
iterations (not converged in either case), without -> with the term:
opensim_gait2354_walk-relative float 33.0 -> 0.08 mm, MPJPE 47.96 -> 45.15 mm, ground
offset error 61 -> 30 mm; deepmimic_run-relative float 373 -> 0.0 mm, MPJPE 53.97 -> 53.16,
offset 430 -> 55 mm. With 10 the walk's second hop (9 cm) stayed; with 30 a 0.6 s cut of
the walk still flew the whole cut. On a world-frame track (deepmimic_walk-global, first
second) 100 took the float from 10.4 to 0.0 mm and MPJPE 45.2 -> 44.1 mm, but the ground
tilt error from 2.66 to 3.68 deg: left off there (``Weights.a_support_world``)."""

SUPPORT_SPEED = 1.0
"""m/s: the smoother's ``Weights.support_speed`` (not in the thesis; :mod:`problems.smooth.energy`):
a loaded sole slides < 0.5 m/s in the results, the lowest sole of a run's flight frames 3-4.7 m/s
(smooth-feet, session 8). First second of the corpus clips, one 30 Hz stage, <= 150
iterations, ungated -> gated: deepmimic_run-relative MPJPE 47.20 -> 46.36 mm, acceleration
error 38.2 -> 36.8, sole skate 34.4 -> 16.4 mm (the flight frames' unloaded soles 24.4 -> 6.2
of it), offset error 46.5 -> 41.6 mm; opensim_gait2354_walk-relative MPJPE 45.75 -> 45.54, skate
35.6 -> 33.8, float 0.11 -> 0.90 mm, GRF r 0.48 / 0.63 -> 0.52 / 0.62 (no flight of the whole
cut, the failure the support term is there for). World-frame tracks: no support term. In the corpus
run results/smooth/a01c0d8-60hz (removed in 7805ae6: ``git show 7805ae6^:results/smooth/a01c0d8-60hz/metrics.md``;
whole clips, staged to 60 Hz) against c7cc601's: run-relative
skate 32.2 -> 12.4 mm but float 0.0 -> 6.6; jump-relative MPJPE 36.45 -> 37.40; OpenSim-relative
GRF r 0.78 / 0.93 -> 0.75 / 0.81, right stance peak 25.9 -> 62.8 % off: not the 1 s cuts' win."""

CONTACT_MODELS = ("distributed", "law")
"""``distributed``: per-point contact forces eliminated in closed form
(:mod:`problems.smooth.forces`, the default); ``law``: the spring law (6.2)-(6.7)."""


@dataclass(frozen=True)
class ContactConstants:
    """Fixed constants of the contact model.

    model: one of ``CONTACT_MODELS``.
    The law (6.2)-(6.7): zeta_n (1/m) of the distance sigmoid, zeta_s of the no-pull sigmoid, friction coefficient a_tan,
    eps_tan (m/s), zeta_tan of the friction-cap sigmoid (per m/s^2; the thesis does not
    give it), rest (m): the "1/2" of l_n = kn (rest - d) - gn ddot, as printed; eps (m/s):
    smoothing of the norms sqrt(|x|^2 + eps^2) so that the energy stays twice
    differentiable at zero speed.
    The distributed model (:mod:`problems.smooth.forces`): force_normal and
    force_tangential (m/s^2 per unit body mass): prior std of one point's force along the
    ground normal and along the ground (one point of four under a foot carries about
    g / 4 = 2.5 in single stance; the prior is wide so that it shares the force rather than
    limits it, and the tangential one a soft friction cone); slip_speed (m/s): the
    tangential speed at which a point's contact confidence drops to 1/e (resting points
    move < 0.1 m/s in the fitted walks, swinging feet near the ground 0.7-3.4 m/s,
    ``problems.contact.distribution``); push_passes: closed-form passes after the first
    around the previous pass's forces projected into the friction cone (a_tan) without
    pull (0: the Gaussian model alone, whose normal forces may pull; see
    :func:`problems.smooth.forces.distributed_forces`); push_scale (m/s^2): the softplus
    width of that projection; push_std (m/s^2): the prior std per component around it;
    gate_zeta (1/m): steepness of the distributed model's distance gate s(-d; gate_zeta)
    (the law's 100 lets a point 2 cm above the plane keep 12 % of its prior, and the
    closed form, scaled by the best factor, still carries the body there: the solver then
    lowers the plane under the feet for E_p and E_pdot. 300 passes 0.25 % at 2 cm, 4.7 % at
    1 cm; first second of the DeepMimic walk with 1.5 cm noise, one 30 Hz stage, 80
    iterations, the smoother's ankle-pronation sigma_dtau: float of the soles over the estimated plane 22.9 -> 7.9 mm, plane offset
    error -21.0 -> -2.9 mm, tilt 2.25 -> 1.30 deg, MPJPE 15.3 -> 14.5 mm, converged in 43
    iterations; 600: 5.2 mm float but not converged in 80, offset -17 mm);
    touch_height (m; None: off) and touch_zeta (1/m): each point's final force is times
    s(-(d - touch_height); touch_zeta), 1/2 at touch_height over the plane, so that only
    points near the ground carry load (:mod:`problems.smooth.forces`, Touch: 2 cm, as the
    clean OpenSim walk's heel and toe points sit 1-3 cm up in stance);
    foot: the load-weighted foot terms of :mod:`problems.smooth.foot_terms` (None: off;
    distributed model only)."""

    zeta_n: float = 100.0
    zeta_s: float = 5.0
    a_tan: float = 0.7
    eps_tan: float = 0.01
    zeta_tan: float = 10.0
    rest: float = 0.5
    eps: float = 1e-6
    model: str = "distributed"
    force_normal: float = 10.0
    force_tangential: float = 3.0
    slip_speed: float = 0.5
    push_passes: int = 4
    push_scale: float = 0.02
    push_std: float = 0.3
    gate_zeta: float = 300.0
    touch_height: float | None = 0.02
    touch_zeta: float = 300.0
    foot: FootTerms | None = None

    def __post_init__(self) -> None:
        if self.model not in CONTACT_MODELS:
            raise ValueError(f"ContactConstants.model must be one of {CONTACT_MODELS}, got {self.model!r}")
        if self.touch_height is not None and not math.isfinite(self.touch_height):
            raise ValueError(f"ContactConstants.touch_height must be finite or None, got {self.touch_height!r}")
        if not (isinstance(self.push_passes, int) and self.push_passes >= 0):
            raise ValueError(f"ContactConstants.push_passes must be an integer >= 0, got {self.push_passes!r}")
        for name in ("force_normal", "force_tangential", "slip_speed", "zeta_n", "push_scale", "push_std",
                     "gate_zeta", "touch_zeta"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ContactConstants.{name} must be a positive finite number, got {value!r}")


KN_BOUNDS = (1.0, 20.0)
"""Bounds of kn (1/s^2 per unit mass), SPEC section 5's: a point at the surface carries
kn (rest - d) / 2 gated by s(-d; 100) = 1/2, and the gate still passes 12 % at d = +2 cm,
so a stiffer ground holds the feet up in the air (kn 200 floats them 4 cm, measured on
the walk), which E_p, pushing points up, then prefers."""
GN_BOUNDS = (0.1, 20.0)
"""Bounds of the normal damping gn (1/s)."""
GTAN_BOUNDS = (0.1, 20.0)
"""Bounds of the tangential damping g_tan (1/s)."""
