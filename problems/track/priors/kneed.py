"""The Kneed Walker prior (thesis 4.1.4; SPEC §3 last item).

Two control laws (``control=``). ``"feedback"`` (default; the walker keeps walking): every
committed KW gait is unstable (largest Floquet multiplier 1.15 to 2.5e5, 210 for the level
5 km/h gait), so any control noise makes the walker fall within a few steps. The feedback
law holds the committed gait of the slope (``gait_file``): at each heel strike the
post-impact state x+ is measured and the next stride's controls are the gait's plus the
LQR feedback of its linearised stride map (``stride_feedback``; section = the post-impact
state, controls kK1, kK2, phi0K2, kH, kTo and the toe-off impulse at the stride's end):
closed-loop multiplier 0.50 on the level gait. Noise about it (``KneedFeedbackNoise``):
stiffnesses x (1 + N(0, within_sd^2)) per frame, the impulse ~ Gamma(mean = the
feedback's, sd iota_sd), and the (4.11) Cauchy torque noise at scale eta_scale; by
default only the impulse is noisy, because an unstable gait amplifies whatever the
feedback has not yet seen by up to its multiplier within one stride (measurements in
``KneedFeedbackNoise``). Speed and step length vary only through this noise (no per-step
gait walk): the table holds the other gaits' controls but not their periodic states.

``"thesis"`` (the 4.1.4 law as committed): fixed controls (4.1.4): knee damping dK1 = dK2 = 0.05, swing-knee stiffness kK2 = 0 (so its
rest angle phi0K2 has no effect; it is taken from the gait table), torso rest angle
phi0To = -gamma/3, torso damping dTo = 1.5. The remaining stiffnesses j in (kK1, kH, kTo):
per stride s a mean kbar_j(s) ~ N(mu_j, sd_j^2), mu_j and sd_j the mean and standard
deviation of kappa_j over the ``neighbours`` solved gaits of the committed KW gait table
nearest to the particle's last stride (its measured speed and step length, and the slope),
sd_j at least ``stride_sd_floor`` |mu_j|; within the stride kappa_j(t) ~ N(kbar_j(s),
(``within_sd`` kbar_j)^2) per frame; stiffnesses are clipped at 0. The thesis sets the
stride prior "roughly according to the optimizations" with higher torso and stance-knee
means, without numbers: ``mean_scale`` multiplies mu_j (default 1: the table's values).

Toe-off impulse at each heel strike: iota ~ Exponential(scale 0.015) (N s per kg).

Torque process noise (4.11) on the stance knee, hip, swing knee, torso and a stance-leg
torque against the ground: eta_j(t) = beta_j eta_j(t-1) + s_j zeta, zeta standard Cauchy,
held over the frame and added to the joint torques (N m per kg); beta and s are not given
in the thesis (defaults below, documented choices), and |eta| is clipped at ``eta_max``
so a Cauchy outlier cannot throw the walker to numerical overflow.

The 3D DOFs set by the walker: torso lean (-phiTo), both knees (thigh - shank angle);
the others follow (3.17) with Table 3.1 (``dofs3d``).

Body size (``similarity``): with ``height_m`` the walker is the unit-leg KW scaled to leg
length 0.53 height_m; the table, the gait files and the constants above are in unit-walker
units, converted by Froude similarity (stiffness x L, damping x L^1.5, impulse and speed x
sqrt(L), torque x L, rates / sqrt(L)). ``extra``: kbar in unit units, speed_kmh and
step_length in SI.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import h5py
import numpy as np

from dynamics.walkers import KneedParams, KneedWalker
from problems.track.priors.body_pose import BodyDimensions
from problems.track.priors.similarity import Froude, leg_length, scaled_kneed
from problems.track.priors.state import DOF, DOF_NAMES, WalkerState
from problems.track.priors.stride_feedback import FeedbackWeights, GaitFeedback
from problems.track.priors.tables import KW_GAIT_DIRECTORY, RESULTS, GaitTable, read_table
from problems.track.priors.walker_prior import WalkerPrior
from problems.track.priors.walker_step import generalized_torque_matrix

STIFFNESSES = ("kK1", "kH", "kTo")
NOISE_PARTS = ((1, 2), (1, 3), (3, 4), (0, 1), (2, None))
"""(on, against) parts of the noise torques stance_knee, hip, swing_knee, torso, ground (in
this order), as the walker's own joint torques; ground: on the stance shank only."""
GAIT_FILES = MappingProxyType({4.3: "gait_slope_+4.3.h5", 0.0: "gait_slope_+0.0.h5", -4.3: "gait_slope_-4.3.h5"})


@dataclass(frozen=True)
class KneedFeedbackNoise:
    """Noise of the "feedback" law (unit walker): per-frame relative sd of the stiffnesses,
    sd of the toe-off impulse (N s per kg), scale of the (4.11) Cauchy torques (N m per kg;
    beta and clip from ``KneedControlPrior``). Defaults: only the impulse is noisy (sd
    5e-4, 9 % of the level gait's 0.0055). Measured (100 particles, 10 s): impulse sd up
    to 1e-3 alone loses none; any within-stride noise the once-per-step feedback cannot
    see loses most walkers within 4 s (stiffness sd 1e-4 relative per frame: 83 % by
    4 s; Cauchy torques at scale 1e-6: 79 % by 4 s), so both are off by default."""

    within_sd: float = 0.0
    iota_sd: float = 5e-4
    eta_scale: float = 0.0


KW_FEEDBACK_WEIGHTS = FeedbackWeights(z_scale=(0.01,) * 5 + (0.1,) * 5, u_scale=(0.05,) * 5 + (0.005,),
                                      max_change=(0.5,) * 5 + (0.02,))
"""Unit-walker LQR weights of the KW feedback: section (5 angles rad, 5 rates rad/s),
controls (kK1, kK2, phi0K2, kH, kTo, iota), largest change per stride."""
FEEDBACK_COLUMNS = ("kK1", "kK2", "phi0K2", "kH", "kTo", "iota")
STIFFNESS_COLUMNS = ("kK1", "kK2", "kH", "kTo")


@dataclass(frozen=True)
class KneedControlPrior:
    """4.1.4 constants (thesis values) and the documented choices for what it leaves open."""

    dK: float = 0.05
    dTo: float = 1.5
    iota_scale: float = 0.015
    neighbours: int = 4
    stride_sd_floor: float = 0.1
    within_sd: float = 0.1
    mean_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    eta_beta: tuple[float, ...] = (0.9, 0.9, 0.9, 0.9, 0.9)
    eta_scale: tuple[float, ...] = (0.002, 0.002, 0.002, 0.002, 0.002)
    eta_max: float = 1.0


class KneedPrior(WalkerPrior):
    """KW + conditional 3D kinematics for N particles (``interfaces.MotionPrior``).

    ``fps`` frame rate (Hz), ``substeps`` RK4 steps per frame, ``slope_deg`` the ground
    slope (deg, positive uphill); ``table`` the KW gait table (default the committed one).
    """

    foot_index = 2
    leg_indices = (1, 3)
    walker_dofs = ("torso_side", "l_knee", "r_knee")

    def __init__(self, fps: float = 30.0, substeps: int = 16, slope_deg: float = 0.0, height_m: float | None = None,
                 params: KneedParams | None = None, table: GaitTable | None = None,
                 controls: KneedControlPrior = KneedControlPrior(), dims: BodyDimensions | None = None,
                 fixed_controls=None, dof_rows=None, compile_c: bool = True, control: str = "feedback",
                 noise: KneedFeedbackNoise = KneedFeedbackNoise(), weights: FeedbackWeights = KW_FEEDBACK_WEIGHTS):
        if control not in ("feedback", "thesis"):
            raise ValueError(f"control must be 'feedback' or 'thesis', got {control!r}")
        if params is None:
            params = KneedParams(slope=float(np.radians(slope_deg)))
            params = params if height_m is None else scaled_kneed(leg_length(height_m), params)
        self.froude = Froude(params.leg_length)
        walker = KneedWalker(params)
        super().__init__(walker, fps, substeps, torque_map=generalized_torque_matrix(walker, NOISE_PARTS),
                         dims=dims, fixed_controls=fixed_controls, dof_rows=dof_rows, compile_c=compile_c)
        self.table = table if table is not None else read_table("kneed")
        self.control_prior = controls
        self.slope_deg = float(np.degrees(params.slope))
        self._k_columns = [self.table.control_names.index(k) for k in STIFFNESSES]
        self.control = control
        self.noise = noise
        self.feedback = self._feedback(weights) if control == "feedback" else None

    # -- feedback law ----------------------------------------------------------------------------
    def _feedback(self, weights: FeedbackWeights) -> GaitFeedback:
        f, names = self.froude, self.walker.control_names
        x0, p, period = self.reference_gait()
        z_si = np.repeat([1.0, f.rate], self.walker.n_q)
        unit = {"kK1": f.stiffness, "kK2": f.stiffness, "kH": f.stiffness, "kTo": f.stiffness, "phi0K2": 1.0,
                "iota": f.impulse}
        u_si = np.array([unit[k] for k in FEEDBACK_COLUMNS])
        si = FeedbackWeights(tuple(np.multiply(weights.z_scale, z_si)), tuple(np.multiply(weights.u_scale, u_si)),
                             tuple(np.multiply(weights.max_change, u_si)))
        return GaitFeedback(self.stepper, x0[None], p[None], np.array([period]), section=self.post_impact,
                            start=lambda z, pp: z, control_columns=tuple(names.index(k) for k in FEEDBACK_COLUMNS),
                            weights=si)

    def post_impact(self, x_minus: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(n, nx) states just after the heel strikes at ``x_minus`` (n, nx) with controls
        ``p`` (n, np), knee limits settled (the KW's feedback section)."""
        x, _ = self.stepper._call("impact", x_minus, p)
        n = x.shape[0]
        return self.stepper.settle(x, p, np.zeros((n, self.stepper.n_limits)), np.zeros((n, self.stepper.n_w)))[0]

    def _frame_controls(self, stride: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        names = self.walker.control_names
        p = stride.copy()
        cols = [names.index(k) for k in STIFFNESS_COLUMNS]
        p[:, cols] = np.maximum(p[:, cols] * (1 + self.noise.within_sd * rng.standard_normal((len(p), len(cols)))), 0)
        return p

    def _eta(self, eta: np.ndarray, scale, rng: np.random.Generator) -> np.ndarray:
        c = self.control_prior
        eta = np.asarray(c.eta_beta) * eta + np.asarray(scale) * rng.standard_cauchy(eta.shape)
        return np.clip(eta, -c.eta_max, c.eta_max)

    # -- controls --------------------------------------------------------------------------------
    def stride_prior(self, speed_kmh: np.ndarray, step_length: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mu (N, 3), sd (N, 3), phi0K2 (N,)) of the stride stiffness prior (unit-walker
        units) from the solved gaits nearest to SI speeds (km/h) and step lengths (m)."""
        c, f = self.control_prior, self.froude
        rows = self.table.nearest(np.asarray(speed_kmh) / f.speed, np.asarray(step_length) / f.length, self.slope_deg,
                                  k=c.neighbours)
        values = self.table.controls[rows][:, :, self._k_columns]  # (N, k, 3)
        mu = values.mean(axis=1) * np.asarray(c.mean_scale)
        sd = np.maximum(values.std(axis=1), c.stride_sd_floor * np.abs(mu))
        phi0 = self.table.controls[rows[:, 0], self.table.control_names.index("phi0K2")]
        return mu, sd, phi0

    def draw_stride(self, speed_kmh: np.ndarray, step_length: np.ndarray, rng: np.random.Generator) -> dict:
        mu, sd, phi0 = self.stride_prior(speed_kmh, step_length)
        return {"kbar": np.maximum(mu + sd * rng.standard_normal(mu.shape), 0.0), "phi0K2": phi0}

    def sample_controls(self, state: WalkerState, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict]:
        c, n, f = self.control_prior, state.n, self.froude
        if self.feedback is not None:
            eta = self._eta(state.extra["eta"], self.noise.eta_scale, rng)
            return self._frame_controls(state.extra["p_stride"], rng), eta * f.torque, dict(state.extra, eta=eta)
        kbar = state.extra["kbar"]
        kappa = np.maximum(kbar + c.within_sd * np.abs(kbar) * rng.standard_normal(kbar.shape), 0.0) * f.stiffness
        eta = self._eta(state.extra["eta"], c.eta_scale, rng)
        p = np.zeros((n, self.stepper.n_p))
        names = self.walker.control_names
        p[:, names.index("kK1")], p[:, names.index("kH")], p[:, names.index("kTo")] = kappa.T
        p[:, names.index("dK1")] = p[:, names.index("dK2")] = c.dK * f.damping
        p[:, names.index("phi0K2")] = state.extra["phi0K2"]
        p[:, names.index("phi0To")] = -self.walker.params.slope / 3.0
        p[:, names.index("dTo")] = c.dTo * f.damping
        return p, eta * f.torque, dict(state.extra, eta=eta, kappa=kappa)

    def strike_controls(self, extra: dict, particles: np.ndarray, x_minus: np.ndarray, p: np.ndarray,
                        rng: np.random.Generator) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        if self.feedback is not None:
            names = self.walker.control_names
            p_imp = p.copy()
            p_imp[:, names.index("iota")] = extra["iota"][particles]
            n = len(particles)
            u = self.feedback.controls(np.zeros((n, 1), int), np.ones((n, 1)), self.post_impact(x_minus, p_imp))
            mean = np.maximum(u[:, names.index("iota")], 1e-6 * self.froude.impulse)
            var = (self.noise.iota_sd * self.froude.impulse) ** 2
            extra["iota"][particles] = rng.gamma(mean ** 2 / var, var / mean) if var > 0 else mean
            extra["p_stride"][particles] = u
            return p_imp, self._frame_controls(u, rng)
        iota = rng.exponential(self.control_prior.iota_scale, len(particles)) * self.froude.impulse
        extra["iota"][particles] = iota
        p = p.copy()
        p[:, self.walker.control_names.index("iota")] = iota
        return p

    def after_strikes(self, extra: dict, struck: np.ndarray, state: WalkerState, shift: np.ndarray,
                      stride_time: np.ndarray, rng: np.random.Generator) -> dict:
        if self.feedback is not None or not struck.any():
            return extra
        extra = dict(extra)
        idx = np.nonzero(struck)[0]
        speed = 3.6 * shift[idx] / np.maximum(stride_time[idx], 1e-3)
        extra["speed_kmh"], extra["step_length"] = extra["speed_kmh"].copy(), extra["step_length"].copy()
        extra["speed_kmh"][idx], extra["step_length"][idx] = speed, shift[idx]
        new = self.draw_stride(speed, shift[idx], rng)
        for key, value in new.items():
            extra[key] = extra[key].copy()
            extra[key][idx] = value
        return extra

    def walker_dof_values(self, x: np.ndarray, stance_left: np.ndarray) -> np.ndarray:
        out = np.full((x.shape[0], len(DOF_NAMES)), np.nan)
        out[:, DOF["torso_side"]] = -x[:, 0]
        stance_knee, swing_knee = x[:, 1] - x[:, 2], x[:, 3] - x[:, 4]
        out[:, DOF["l_knee"]] = np.where(stance_left, stance_knee, swing_knee)
        out[:, DOF["r_knee"]] = np.where(stance_left, swing_knee, stance_knee)
        return out

    # -- initial sets ----------------------------------------------------------------------------
    def scale_controls(self, control: dict[str, float]) -> dict[str, float]:
        """Unit-walker KW controls converted to this walker's size (angles unchanged)."""
        f = self.froude
        factor = {"kK1": f.stiffness, "kK2": f.stiffness, "kH": f.stiffness, "kTo": f.stiffness, "dK1": f.damping,
                  "dK2": f.damping, "dTo": f.damping, "iota": f.impulse}
        return {k: v * factor.get(k, 1.0) for k, v in control.items()}

    def reference_gait(self, speed_kmh: float = 5.0, step_length: float = 0.7) -> tuple[np.ndarray, np.ndarray, float]:
        """(post-impact state, controls, period s) of the committed KW gait file nearest in
        slope (5 km/h, 0.7 m for the unit walker; the speed and step length are not used),
        for this walker's size."""
        with h5py.File(self.gait_file(), "r") as f:
            x0 = f["x0"][()] * np.repeat([1.0, self.froude.rate], self.walker.n_q)
            control = {k: float(v) for k, v in f["control"].attrs.items()}
            period = float(f.attrs["period_s"]) * self.froude.time
        return x0, self.walker.control_vector(self.scale_controls(control)), period

    def gait_file(self) -> Path:
        """The committed KW gait file nearest in slope (results/gaits/kneed_free/: the free
        knee family's gaits, whose post-impact state has no knee locked, as the stride-map
        linearisation of the feedback law assumes; the strike-release gaits of the main
        table start with the stance knee locked)."""
        slope = min(GAIT_FILES, key=lambda s: abs(s - self.slope_deg))
        return RESULTS / KW_GAIT_DIRECTORY / GAIT_FILES[slope]

    def initial(self, n: int, rng: np.random.Generator, position=(0.0, 0.0), heading: float = 0.0,
                speed_kmh: float = 5.0, step_length: float = 0.7, phase: float = 0.0, stance_left: bool = True,
                position_sd: float = 0.0, heading_sd: float = 0.0, speed_sd: float = 0.0,
                step_sd: float = 0.0) -> WalkerState:
        """N particles on the committed KW gait nearest in slope (``gait_file``: its periodic
        post-impact state, ``phase`` (0..1) of its period later under its own controls),
        pelvis ground point ``position`` + N(0, position_sd^2), heading + N(0, heading_sd^2);
        the per-particle speed and step length (around the given values, sd ``speed_sd``,
        ``step_sd``) select the first stride's stiffness prior from the table."""
        x0, gait_p, period = self.reference_gait(speed_kmh, step_length)
        x = np.tile(x0, (n, 1))
        p = np.tile(gait_p, (n, 1))
        if phase > 0:
            act = np.zeros((n, self.stepper.n_limits))
            X, A = self.stepper.settle(x, p, act, np.zeros((n, self.stepper.n_w)))
            x = self.stepper.advance(X, p, A, np.zeros((n, self.stepper.n_w)), duration=phase * period).x
        speed = speed_kmh + speed_sd * rng.standard_normal(n)
        step = step_length + step_sd * rng.standard_normal(n)
        extra = {"eta": np.zeros((n, 5)), "iota": np.full(n, gait_p[-1]), "speed_kmh": speed, "step_length": step,
                 "kappa": np.zeros((n, 3))}
        extra.update(self.draw_stride(speed, step, rng))
        if self.feedback is not None:
            extra["p_stride"] = p.copy()
        pos = np.asarray(position, float)[None, :] + position_sd * rng.standard_normal((n, 2))
        head = heading + heading_sd * rng.standard_normal(n)
        return self.state_from_walker(x, head, pos, np.full(n, stance_left), extra, strike_angle=np.full(n, x0[2]))

