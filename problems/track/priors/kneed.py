"""The Kneed Walker prior (thesis 4.1.4; SPEC §3 last item).

Fixed controls (4.1.4): knee damping dK1 = dK2 = 0.05, swing-knee stiffness kK2 = 0 (so its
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
from problems.track.priors.tables import RESULTS, GaitTable, read_table
from problems.track.priors.walker_prior import WalkerPrior
from problems.track.priors.walker_step import generalized_torque_matrix

STIFFNESSES = ("kK1", "kH", "kTo")
NOISE_PARTS = ((1, 2), (1, 3), (3, 4), (0, 1), (2, None))
"""(on, against) parts of the noise torques stance_knee, hip, swing_knee, torso, ground (in
this order), as the walker's own joint torques; ground: on the stance shank only."""
GAIT_FILES = MappingProxyType({4.3: "gait_slope_+4.3.h5", 0.0: "gait_slope_+0.0.h5", -4.3: "gait_slope_-4.3.h5"})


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
                 fixed_controls=None, dof_rows=None, compile_c: bool = True, control: str = "thesis"):
        if control != "thesis":
            raise ValueError(f"the KW prior has only the 'thesis' control law (4.1.4), got {control!r}")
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
        kbar = state.extra["kbar"]
        kappa = np.maximum(kbar + c.within_sd * np.abs(kbar) * rng.standard_normal(kbar.shape), 0.0) * f.stiffness
        eta = np.asarray(c.eta_beta) * state.extra["eta"] + np.asarray(c.eta_scale) * rng.standard_cauchy((n, 5))
        eta = np.clip(eta, -c.eta_max, c.eta_max)
        p = np.zeros((n, self.stepper.n_p))
        names = self.walker.control_names
        p[:, names.index("kK1")], p[:, names.index("kH")], p[:, names.index("kTo")] = kappa.T
        p[:, names.index("dK1")] = p[:, names.index("dK2")] = c.dK * f.damping
        p[:, names.index("phi0K2")] = state.extra["phi0K2"]
        p[:, names.index("phi0To")] = -self.walker.params.slope / 3.0
        p[:, names.index("dTo")] = c.dTo * f.damping
        return p, eta * f.torque, dict(state.extra, eta=eta, kappa=kappa)

    def strike_controls(self, extra: dict, particles: np.ndarray, x_minus: np.ndarray, p: np.ndarray,
                        rng: np.random.Generator) -> np.ndarray:
        iota = rng.exponential(self.control_prior.iota_scale, len(particles)) * self.froude.impulse
        extra["iota"][particles] = iota
        p = p.copy()
        p[:, self.walker.control_names.index("iota")] = iota
        return p

    def after_strikes(self, extra: dict, struck: np.ndarray, state: WalkerState, shift: np.ndarray,
                      stride_time: np.ndarray, rng: np.random.Generator) -> dict:
        if not struck.any():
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
        """The committed KW gait file nearest in slope (results/gaits/kneed/)."""
        slope = min(GAIT_FILES, key=lambda s: abs(s - self.slope_deg))
        return RESULTS / "kneed" / GAIT_FILES[slope]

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
        pos = np.asarray(position, float)[None, :] + position_sd * rng.standard_normal((n, 2))
        head = heading + heading_sd * rng.standard_normal(n)
        return self.state_from_walker(x, head, pos, np.full(n, stance_left), extra, strike_angle=np.full(n, x0[2]))

