"""The Anthropomorphic Walker prior (thesis 3.3.2, (3.15)-(3.16); SPEC §4).

Two control laws (``control=``):

``"feedback"`` (default; the walker keeps walking): the controls of each stride are
conditioned on the walker's state at the heel strike that starts it, as the thesis
intends ("noise in control parameters which are expected to lie in the vicinity of those
that produce cyclic gaits"). At heel strike the particle's target gait moves one step of
a random walk (``stride_feedback.GaitWalk``: speed + N(0, 0.1^2) km/h, step length = the
step just ended + N(0, 0.01^2) m, unit walker), and the stride's stiffness kbar and the
toe-off impulse's mean are the target gait's controls (bilinear interpolation of the
committed table's grid) plus the LQR feedback of its linearised stride map on the
pre-collision state (``stride_feedback.GaitFeedback``). Then, as (3.15) and the Gamma
impulse: kappa_t ~ N(kbar, sigma_kappa^2) each frame, iota ~ Gamma(mean, 0.05^2). The
target's step length follows the walker's own (the section's step angle is nearly
uncontrollable by kappa and iota in one step: closing the loop on it drives the
controls along a slow mode until the walker falls, measured), so step length varies
freely and speed is held to its walk. sigma_kappa^2 = ``FEEDBACK_SIGMA2_KAPPA`` = 0.05,
not the thesis's 1.0: with 1.0 per frame even the feedback walker loses 10 % of its
walkers in the first second and 97.5 % within 10 s; with 0.05, 0.33 %/s
(``python -m problems.track.priors.falls``, ``--aw-sigma2-kappa 1.0``).

``"thesis"`` ((3.15)-(3.16) as printed): kappa_t ~ N(kbar, sigma_kappa^2) with
sigma_kappa^2 = 1.0, kbar the stride's mean stiffness; at the end of stride s,
kbar_{s+1} ~ N(beta mu_kappa + (1 - beta) kbar_s, sigma_kbar^2) with beta = 0.85,
mu_kappa = 0.7, sigma_kbar^2 = 0.5. kbar is never sampled (Rao-Blackwellised): each
particle keeps the Gaussian N(m, v) of kbar given its own past stiffnesses; kappa_t is
drawn from the predictive N(m, v + sigma_kappa^2), then the conjugate update
v' = 1 / (1/v + 1/sigma_kappa^2), m' = v' (m/v + kappa_t/sigma_kappa^2); at heel strike
m <- beta mu_kappa + (1 - beta) m, v <- (1 - beta)^2 v + sigma_kbar^2. Toe-off impulse
iota ~ Gamma with mean mu_iota(dphi^-) (the bilinear least-squares fit of the committed
AW gait table's impulses on the pre-collision leg velocities, thesis Fig. 3.4;
``tables.bilinear_iota_fit``), variance 0.05^2 (shape mu^2/0.05^2, scale 0.05^2/mu); a
mean below ``MIN_IOTA_MEAN`` (outside the table's velocity range) is raised to it. These
controls are not those of any cyclic gait of this walker (kbar reverts to 0.7, the 5 km/h
gait needs 0.98), so its walkers fall (27 % in the first second unobserved, half by 2 s).

Units: kappa in N m/rad per kg of body mass, iota in N s per kg, as the walker.
Body size (``similarity``): with ``height_m`` the walker is the unit-leg AW scaled to leg
length 0.53 height_m; the table, the fit and the constants above are in unit-walker units
and converted by Froude similarity (kappa x L, iota x sqrt(L), rates / sqrt(L), speeds x
sqrt(L), times x sqrt(L)). ``extra`` keeps kbar_mean/kbar_var (thesis) and
gait_speed/gait_step (feedback: the target gait) in unit units, the applied
kappa/iota/kappa_stride in SI.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker
from problems.track.priors.body_pose import BodyDimensions
from problems.track.priors.similarity import Froude, leg_length, scaled_anthropomorphic
from problems.track.priors.state import WalkerState
from problems.track.priors.stride_feedback import FeedbackWeights, GaitFeedback, GaitWalk, walk_targets
from problems.track.priors.tables import GaitTable, aw_fixed_point, aw_pre_collision, bilinear_iota_fit, read_table
from problems.track.priors.walker_prior import WalkerPrior

MIN_IOTA_MEAN = 1e-3
CONTROLS = ("feedback", "thesis")
FEEDBACK_SIGMA2_KAPPA = 0.05
FEEDBACK_WEIGHTS = FeedbackWeights(z_scale=(1.0, 0.1, 0.1), u_scale=(0.1, 0.03), max_change=(3.0, 0.3))
"""Unit-walker LQR weights of the AW feedback: section (phi2 rad, dphi1, dphi2 rad/s),
controls (kappa, iota), largest control change per step."""


@dataclass(frozen=True)
class StiffnessPrior:
    """(3.15)-(3.16) constants (thesis values)."""

    sigma2_kappa: float = 1.0
    beta: float = 0.85
    mu_kappa: float = 0.7
    sigma2_kbar: float = 0.5
    iota_variance: float = 0.05 ** 2


def kbar_observe(m: np.ndarray, v: np.ndarray, kappa: np.ndarray, sigma2_kappa: float) -> tuple[np.ndarray, np.ndarray]:
    """Posterior (mean, variance) of kbar after observing kappa ~ N(kbar, sigma2_kappa)."""
    v_new = 1.0 / (1.0 / v + 1.0 / sigma2_kappa)
    return v_new * (m / v + kappa / sigma2_kappa), v_new


def kbar_next_stride(m: np.ndarray, v: np.ndarray, prior: StiffnessPrior) -> tuple[np.ndarray, np.ndarray]:
    """Predictive (mean, variance) of the next stride's kbar, (3.16)."""
    return prior.beta * prior.mu_kappa + (1 - prior.beta) * m, (1 - prior.beta) ** 2 * v + prior.sigma2_kbar


class AnthropomorphicPrior(WalkerPrior):
    """AW + conditional 3D kinematics for N particles (``interfaces.MotionPrior``).

    ``fps`` frame rate (Hz), ``substeps`` RK4 steps per frame; ``table`` the AW gait table
    (default the committed one) for the impulse fit, the feedback's gaits and the initial
    gaits; ``control`` "feedback" or "thesis" (module docstring); ``stiffness`` the
    (3.15)-(3.16) constants (default: the thesis's, with sigma_kappa^2 =
    ``FEEDBACK_SIGMA2_KAPPA`` for "feedback"); ``gait_walk``/``weights`` the feedback's
    target walk and LQR weights.
    """

    foot_index = 0
    leg_indices = (0, 1)

    def __init__(self, fps: float = 30.0, substeps: int = 8, height_m: float | None = None,
                 params: AnthropomorphicParams | None = None, table: GaitTable | None = None,
                 stiffness: StiffnessPrior | None = None, dims: BodyDimensions | None = None,
                 fixed_controls=None, dof_rows=None, compile_c: bool = True, control: str = "feedback",
                 gait_walk: GaitWalk = GaitWalk(), weights: FeedbackWeights = FEEDBACK_WEIGHTS):
        if control not in CONTROLS:
            raise ValueError(f"control must be one of {CONTROLS}, got {control!r}")
        if params is None:
            params = AnthropomorphicParams() if height_m is None else scaled_anthropomorphic(leg_length(height_m))
        self.froude = Froude(params.leg_length)
        super().__init__(AnthropomorphicWalker(params), fps, substeps, dims=dims, fixed_controls=fixed_controls,
                         dof_rows=dof_rows, compile_c=compile_c)
        self.table = table if table is not None else read_table("anthropomorphic")
        self.iota_fit = bilinear_iota_fit(self.table)
        if stiffness is None:
            stiffness = StiffnessPrior(sigma2_kappa=FEEDBACK_SIGMA2_KAPPA) if control == "feedback" else StiffnessPrior()
        self.stiffness = stiffness
        self.control = control
        self.gait_walk = gait_walk
        self.feedback = self._feedback(weights) if control == "feedback" else None

    def _feedback(self, weights: FeedbackWeights) -> GaitFeedback:
        t, f = self.table, self.froude
        rows = np.arange(len(t.speed))
        x_minus = np.array([aw_pre_collision(self.walker, t.step_length[r] * f.length, t.pre_impact[r] * f.rate)
                            for r in rows])
        z_si = np.array([1.0, f.rate, f.rate])
        u_si = np.array([f.stiffness, f.impulse])
        si = FeedbackWeights(tuple(np.multiply(weights.z_scale, z_si)), tuple(np.multiply(weights.u_scale, u_si)),
                             tuple(np.multiply(weights.max_change, u_si)))
        return GaitFeedback(self.stepper, x_minus[:, 1:4], self.gait_controls(rows), t.period * f.time,
                            section=lambda x, p: x[:, 1:4], start=self._aw_start, control_columns=(0, 1), weights=si)

    def _aw_start(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Post-impact state of the pre-collision section state z = (phi2, dphi1, dphi2)
        (phi1 = -phi2: both feet down) with controls p."""
        x_minus = np.stack([-z[:, 0], z[:, 0], z[:, 1], z[:, 2]], axis=1)
        return self.stepper._call("impact", x_minus, p)[0]

    def iota_mean(self, pre_impact: np.ndarray) -> np.ndarray:
        """mu_iota (N,) in unit-walker units of this walker's pre-collision velocities
        (N, 2) (stance, swing; rad/s, SI)."""
        v1, v2 = (pre_impact / self.froude.rate).T
        c = self.iota_fit
        return np.maximum(c[0] + c[1] * v1 + c[2] * v2 + c[3] * v1 * v2, MIN_IOTA_MEAN)

    def sample_controls(self, state: WalkerState, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict]:
        s = self.stiffness
        if self.feedback is not None:
            kappa = state.extra["kappa_stride"] + np.sqrt(s.sigma2_kappa) * self.froude.stiffness * rng.standard_normal(state.n)
            p = np.stack([kappa, np.zeros(state.n)], axis=1)
            return p, np.zeros((state.n, 0)), dict(state.extra, kappa=kappa)
        m, v = state.extra["kbar_mean"], state.extra["kbar_var"]
        kappa = m + np.sqrt(v + s.sigma2_kappa) * rng.standard_normal(state.n)
        m, v = kbar_observe(m, v, kappa, s.sigma2_kappa)
        kappa = kappa * self.froude.stiffness
        extra = dict(state.extra, kbar_mean=m, kbar_var=v, kappa=kappa)
        p = np.stack([kappa, np.zeros(state.n)], axis=1)
        return p, np.zeros((state.n, 0)), extra

    def strike_controls(self, extra: dict, particles: np.ndarray, x_minus: np.ndarray, p: np.ndarray,
                        rng: np.random.Generator) -> np.ndarray:
        var = self.stiffness.iota_variance
        if self.feedback is None:
            mean = self.iota_mean(x_minus[:, 2:4])
        else:
            f = self.froude
            now_step = self.stepper._call("impact", x_minus, p)[1][:, 0] / f.length
            speed, step = walk_targets(extra["gait_speed"][particles], now_step, self.gait_walk, self.table, rng)
            rows, weights = self.table.grid_weights(speed, step)
            u = self.feedback.controls(rows, weights, x_minus[:, 1:4])
            extra["gait_speed"][particles], extra["gait_step"][particles] = speed, step
            frame = p.copy()
            frame[:, 0] += u[:, 0] - extra["kappa_stride"][particles]
            extra["kappa_stride"][particles] = u[:, 0]
            mean = np.maximum(u[:, 1] / self.froude.impulse, MIN_IOTA_MEAN)
            iota = (rng.gamma(mean ** 2 / var, var / mean) if var > 0 else mean) * self.froude.impulse
            extra["iota"][particles] = iota
            return np.stack([p[:, 0], iota], axis=1), frame
        iota = rng.gamma(mean ** 2 / var, var / mean) * self.froude.impulse
        extra["iota"][particles] = iota
        return np.stack([p[:, 0], iota], axis=1)

    def after_strikes(self, extra: dict, struck: np.ndarray, state: WalkerState, shift: np.ndarray,
                      stride_time: np.ndarray, rng: np.random.Generator) -> dict:
        if self.feedback is not None:
            return extra
        m, v = kbar_next_stride(extra["kbar_mean"], extra["kbar_var"], self.stiffness)
        return dict(extra, kbar_mean=np.where(struck, m, extra["kbar_mean"]),
                    kbar_var=np.where(struck, v, extra["kbar_var"]))

    # -- initial sets ----------------------------------------------------------------------------
    def gait_controls(self, rows: np.ndarray) -> np.ndarray:
        """(len(rows), 2) SI (kappa, iota) of table rows for this walker's size."""
        t, f = self.table, self.froude
        return t.kappa_iota(rows) * np.array([f.stiffness, f.impulse])

    def gait_states(self, rows: np.ndarray) -> np.ndarray:
        """(len(rows), 4) periodic post-impact states (SI) of table rows for this walker's size."""
        t, f = self.table, self.froude
        unique, inverse = np.unique(rows, return_inverse=True)
        controls = self.gait_controls(unique)
        states = np.array([aw_fixed_point(self.walker, t.step_length[r] * f.length, t.pre_impact[r] * f.rate, c)
                           for r, c in zip(unique, controls)])
        return states[inverse.ravel()]

    def nearest_gaits(self, speed_kmh: np.ndarray, step_length: np.ndarray) -> np.ndarray:
        """(N,) table rows nearest to SI speeds (km/h) and step lengths (m) of this walker."""
        f = self.froude
        return self.table.nearest(np.asarray(speed_kmh) / f.speed, np.asarray(step_length) / f.length, 0.0)[:, 0]

    def initial(self, n: int, rng: np.random.Generator, position=(0.0, 0.0), heading: float = 0.0,
                speed_kmh: float = 5.0, step_length: float = 0.7, phase: float = 0.0, stance_left: bool = True,
                position_sd: float = 0.0, heading_sd: float = 0.0, speed_sd: float = 0.0,
                step_sd: float = 0.0) -> WalkerState:
        """N particles on committed cyclic gaits.

        Each particle draws its speed (km/h) and step length (m) from Gaussians around the
        given values (sd ``speed_sd``, ``step_sd``) and walks the nearest solved gait of the
        table (Froude-scaled to this walker's size); it starts ``phase`` (0..1) of that gait's step period after heel strike
        (the deterministic walker with the gait's controls simulated that far), with the
        pelvis's ground point at ``position`` (x, y) m + N(0, position_sd^2) per axis,
        heading ``heading`` rad + N(0, heading_sd^2), stance leg left (or right), the 3D
        DOFs at their Table 3.1 rest values. kbar starts at N(gait kappa, sigma_kbar^2).
        """
        speed = speed_kmh + speed_sd * rng.standard_normal(n)
        step = step_length + step_sd * rng.standard_normal(n)
        rows = self.nearest_gaits(speed, step)
        x0 = self.gait_states(rows)
        controls = self.gait_controls(rows)
        if phase > 0:
            x0 = self.stepper.advance(x0, controls, np.zeros((n, 0)), np.zeros((n, 0)),
                                      duration=phase * self.table.period[rows] * self.froude.time).x
        extra = {"kappa": controls[:, 0].copy(), "iota": controls[:, 1].copy()}
        if self.feedback is None:
            extra.update(kbar_mean=controls[:, 0] / self.froude.stiffness, kbar_var=np.full(n, self.stiffness.sigma2_kbar))
        else:
            self.feedback.prepare(self.table.grid_weights(self.table.speed[rows], self.table.step_length[rows])[0])
            extra.update(kappa_stride=controls[:, 0].copy(), gait_speed=self.table.speed[rows].copy(),
                         gait_step=self.table.step_length[rows].copy())
        pos = np.asarray(position, float)[None, :] + position_sd * rng.standard_normal((n, 2))
        head = heading + heading_sd * rng.standard_normal(n)
        return self.state_from_walker(x0, head, pos, np.full(n, stance_left), extra, strike_angle=self._strike_angles(rows))

    def _strike_angles(self, rows: np.ndarray) -> np.ndarray:
        return self.gait_states(rows)[:, self.foot_index]

    def reference_gait(self, speed_kmh: float, step_length: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(post-impact state, controls, period s) of the table gait nearest to the SI speed
        and step length, for this walker's size."""
        row = self.nearest_gaits(np.array([speed_kmh]), np.array([step_length]))
        return self.gait_states(row)[0], self.gait_controls(row)[0], float(self.table.period[row[0]]) * self.froude.time
