"""The motivating example of thesis section 5.2: what a bouncing ball's motion says about
the surface it bounces on.

A ball (a point mass whose contact point is its lowest point, ``radius`` below the centre
along the plane normal; no rotation) is dropped onto a hard and onto a soft surface. Its
motion is simulated with the continuous contact law of :mod:`dynamics.contact` at known
``(kN, dN, dT)`` and a known plane (by default tilted 10 degrees, offset 5 cm, so the ball
also slides; and the level case), with ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-11),
and sampled at a mocap-like rate. The estimation then sees only the sampled positions,
as in the thesis:

1. velocities and accelerations by forward differences, ``v_k = (p_{k+1} - p_k) / dt``,
   ``a_k = (v_{k+1} - v_k) / dt``;
2. the root force ``f_root = m a - m g - m f_c(p, v; theta)``, the part of the measured
   force that neither gravity nor the contact model explains;
3. ``theta = (kN, dN, dT)`` (and optionally the plane) minimising ``sum ||f_root||^2`` within
   the SPEC bounds, a small casadi NLP solved by IPOPT with exact derivatives.

Where the difference quotients are evaluated (``alignment``)
-----------------------------------------------------------
``a_k`` is a second-order estimate of the acceleration at frame ``k + 1``, and
``v_k`` of the velocity at ``k + 1/2``. The thesis pairs ``a_k`` with the model evaluated
at ``(p_k, v_k)`` ("euler"): that is exactly consistent with explicit-Euler re-integration,
but on samples of a continuous motion it compares the force at frame ``k + 1`` with the
model a frame earlier. Inside contact the force changes within a few frames, and the lag
``dt * v`` in the distance acts like extra damping: dN comes out too large by an amount
proportional to ``dt`` (measured, tilted plane: hard surface +166 % at 100 Hz, +85 % at
200 Hz, +34 % at 500 Hz, +17 % at 1000 Hz; soft +40 % / +21 % / +9 % / +4 %), while kN and
dT stay within 0.7 %. The default ``alignment="centred"`` keeps the same forward
differences but evaluates the model where they belong: position ``p_{k+1}`` and velocity
``(v_k + v_{k+1}) / 2`` (the central difference); the errors are then second order (dN
-0.7 % at 100 Hz, -0.17 % at 200 Hz, -0.04 % at 400 Hz on the hard surface). Both are
offered; the tests pin both orders.

Numbers
-------
The thesis reports stiffnesses of about 24 (table) and 15 (mouse pad) for its ball tracked
in video, outside the SPEC's kN bound of 20 for the table. Here the truth lies inside the
bounds: hard kN = 18, dN = 1.5; soft kN = 12, dN = 2 (slightly more damped, as the thesis
found); dT = 2 for both. Per unit mass these laws push with at most about kN (1 - d), i.e.
~2 g at the surface, so the ball's lowest point sinks 10-20 cm into even the "hard" surface
before it rebounds: it is the law of the thesis, not a model of a table.

The differences and their alignment are :func:`ocp.differences.aligned`, and an estimated
plane is parametrised by two tilt angles of the up direction
(:func:`problems.contact.data.plane_normal`), as for the body. The study over surfaces and
planes and its CLI (``python -m problems.bouncing_ball``) are in
:mod:`problems.contact.ball_study`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from dynamics.contact import DN_BOUNDS, DT_BOUNDS, KN_BOUNDS, THESIS, ContactLaw
from dynamics.gravity import STANDARD_GRAVITY
from ocp.differences import PoseLayout, aligned
from ocp.layout import Layout
from ocp.solve import NLP, Solver, SolverOptions
from problems.contact.data import plane_normal

UP = np.array([0.0, 0.0, 1.0])
"""The scenes' up direction (gravity along -z)."""
MAX_TILT = math.pi / 4
"""Bound on each tilt angle of an estimated plane (rad)."""
ACCEPTED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small")
"""IPOPT outcomes taken as converged. On noiseless data the optimum's cost is a small
non-zero remainder (the difference quotients' own error), and IPOPT may stop there with
"search direction too small" at a point that is the minimiser to many digits."""


# -- scene ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Surface:
    """Contact parameters of one surface (per unit mass; SPEC bounds enforced)."""

    name: str
    kN: float
    dN: float
    dT: float

    def __post_init__(self) -> None:
        for key, (lo, hi) in (("kN", KN_BOUNDS), ("dN", DN_BOUNDS), ("dT", DT_BOUNDS)):
            value = getattr(self, key)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f"surface {self.name!r}: {key} must lie in [{lo:g}, {hi:g}], got {value!r}")

    @property
    def theta(self) -> np.ndarray:
        return np.array([self.kN, self.dN, self.dT])


HARD = Surface("hard", kN=18.0, dN=1.5, dT=2.0)
SOFT = Surface("soft", kN=12.0, dN=2.0, dT=2.0)


@dataclass(frozen=True)
class Plane:
    """The ground n . p = offset, n a unit normal (pointing out of the ground)."""

    normal: tuple[float, float, float]
    offset: float

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=float)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or abs(np.linalg.norm(n) - 1) > 1e-9:
            raise ValueError(f"plane normal must be a finite unit 3-vector, got {self.normal!r}")
        if not math.isfinite(self.offset):
            raise ValueError(f"plane offset must be finite, got {self.offset!r}")

    @classmethod
    def tilted(cls, tilt_deg: float, offset: float, azimuth_deg: float = 0.0) -> "Plane":
        """The level plane rotated by ``tilt_deg`` about the horizontal axis perpendicular
        to the azimuth direction (azimuth 0: the normal leans towards +x)."""
        t, a = math.radians(tilt_deg), math.radians(azimuth_deg)
        return cls((math.sin(t) * math.cos(a), math.sin(t) * math.sin(a), math.cos(t)), offset)

    @property
    def n(self) -> np.ndarray:
        return np.asarray(self.normal, dtype=float)


@dataclass(frozen=True)
class Scene:
    """Everything but the surface: plane, ball, release state, duration, gravity (-z)."""

    plane: Plane = field(default_factory=lambda: Plane.tilted(10.0, 0.05))
    mass_kg: float = 0.058
    radius_m: float = 0.033
    drop_height_m: float = 0.1
    horizontal_velocity: tuple[float, float] = (0.3, 0.2)
    duration_s: float = 3.0
    gravity: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        checks = (("mass_kg", self.mass_kg > 0), ("radius_m", self.radius_m >= 0),
                  ("drop_height_m", self.drop_height_m > 0), ("duration_s", self.duration_s > 0),
                  ("gravity", self.gravity > 0))
        for name, ok in checks:
            value = getattr(self, name)
            if not (math.isfinite(value) and ok):
                raise ValueError(f"scene {name} out of range: {value!r}")
        if len(self.horizontal_velocity) != 2 or not all(map(math.isfinite, self.horizontal_velocity)):
            raise ValueError("scene horizontal_velocity must be two finite numbers")

    @property
    def g(self) -> np.ndarray:
        return np.array([0.0, 0.0, -self.gravity])

    def initial_state(self) -> np.ndarray:
        """Centre above the origin, its lowest point ``drop_height_m`` above the plane."""
        n = self.plane.n
        z = (self.plane.offset + self.drop_height_m + self.radius_m) / n[2]
        return np.array([0.0, 0.0, z, *self.horizontal_velocity, 0.0])


LEVEL = Scene(plane=Plane((0.0, 0.0, 1.0), 0.0))
TILTED = Scene()
SCENES = {"tilted": TILTED, "level": LEVEL}


# -- simulation ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Trajectory:
    """A simulated ball: ``sol(t)`` gives the state (centre, velocity), 6 x len(t)."""

    scene: Scene
    surface: Surface
    sol: object
    t_end: float

    def centres(self, t: np.ndarray) -> np.ndarray:
        return np.asarray(self.sol(np.asarray(t, float)))[:3].T


def simulate(scene: Scene, surface: Surface, law: ContactLaw = THESIS) -> Trajectory:
    """Integrate m c'' = m g + m f_c(c - r n, c'; theta) with tight tolerances."""
    n, offset, g, r = scene.plane.n, scene.plane.offset, scene.g, scene.radius_m

    def rhs(_t, x):
        return np.concatenate([x[3:], g + law.numpy(x[:3] - r * n, x[3:], n, offset,
                                                     surface.kN, surface.dN, surface.dT)])

    result = solve_ivp(rhs, (0.0, scene.duration_s), scene.initial_state(), method="DOP853",
                       rtol=1e-11, atol=1e-12, dense_output=True)
    if not result.success:  # pragma: no cover - DOP853 does not fail on this smooth ODE
        raise RuntimeError(f"simulation failed: {result.message}")
    return Trajectory(scene, surface, result.sol, scene.duration_s)


def sample(trajectory: Trajectory, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame times k / fps over the simulated span and the ball centres there, (T, 3)."""
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps!r}")
    t = np.arange(int(math.floor(trajectory.t_end * fps + 1e-9)) + 1) / fps
    return t, trajectory.centres(t)


# -- estimation ----------------------------------------------------------------------------
def model_samples(positions: np.ndarray, dt: float, alignment: str = "centred"):
    """(frame index, positions, velocities, accelerations) paired for the root force:
    ``a_k`` with the model at ``(p_{k+1}, (v_k + v_{k+1})/2)`` ("centred") or at
    ``(p_k, v_k)`` ("euler", the thesis); :func:`ocp.differences.aligned`."""
    p = np.asarray(positions, float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 3:
        raise ValueError("positions must be (T, 3) with T >= 3")
    at = aligned(p, dt, PoseLayout(3), alignment)
    return at.frames, at.q, at.v, at.vdot


@dataclass(frozen=True)
class Estimate:
    """Fitted contact parameters and plane, with the solver's verdict."""

    kN: float
    dN: float
    dT: float
    plane: Plane
    plane_estimated: bool
    alignment: str
    cost: float
    status: str
    iterations: int

    @property
    def theta(self) -> np.ndarray:
        return np.array([self.kN, self.dN, self.dT])

    @property
    def converged(self) -> bool:
        return self.status in ACCEPTED_STATUSES


def estimate(positions: np.ndarray, fps: float, scene: Scene, *, estimate_plane: bool = False,
             alignment: str = "centred", law: ContactLaw = THESIS,
             options: SolverOptions = SolverOptions(tol=1e-12)) -> Estimate:
    """theta minimising sum_k ||f_root,k||^2 (per unit mass) from sampled ball centres.

    The plane is the scene's unless ``estimate_plane``; then its normal (two tilt angles of
    +z, each within ``MAX_TILT``) and offset are unknowns too, started level at the lowest
    observed contact point. Gravity and the radius are known.
    """
    dt = 1.0 / fps
    _, p, v, a = model_samples(positions, dt, alignment)
    n_rows = len(a)
    layout = Layout()
    layout.add("kN", (1, 1), *KN_BOUNDS)
    layout.add("dN", (1, 1), *DN_BOUNDS)
    layout.add("dT", (1, 1), *DT_BOUNDS)
    if estimate_plane:
        layout.add("tilt", (2, 1), -MAX_TILT, MAX_TILT)
        layout.add("offset", (1, 1))
    w, parts = layout.symbols()
    data = ca.MX.sym("data", 9 * n_rows)
    P = ca.reshape(data[: 3 * n_rows], 3, n_rows)
    V = ca.reshape(data[3 * n_rows: 6 * n_rows], 3, n_rows)
    A = ca.reshape(data[6 * n_rows:], 3, n_rows)
    if estimate_plane:
        normal, offset = plane_normal(parts["tilt"][0], parts["tilt"][1], UP), parts["offset"]
    else:
        normal, offset = ca.DM(scene.plane.n), scene.plane.offset
    contact = law.function(n_rows)(P - ca.repmat(scene.radius_m * normal, 1, n_rows), V, normal, offset,
                                   parts["kN"], parts["dN"], parts["dT"])
    root = A - ca.repmat(ca.DM(scene.g), 1, n_rows) - contact
    nlp = NLP.unconstrained(layout, w, data, ca.sumsqr(root), {"normal": normal, "offset": offset})
    guess = {"kN": np.array([[10.0]]), "dN": np.array([[1.0]]), "dT": np.array([[1.0]])}
    if estimate_plane:
        guess["tilt"] = np.zeros((2, 1))
        guess["offset"] = np.array([[float(np.min(positions[:, 2])) - scene.radius_m]])
    values = np.concatenate([p.T.ravel(order="F"), v.T.ravel(order="F"), a.T.ravel(order="F")])
    solution = Solver(nlp, options).solve(layout.pack(guess), values)
    vals = solution.values
    normal_hat = np.asarray(vals["normal"], float).ravel()
    plane = Plane(tuple(normal_hat / np.linalg.norm(normal_hat)), float(np.asarray(vals["offset"]).ravel()[0]))
    return Estimate(float(vals["kN"][0, 0]), float(vals["dN"][0, 0]), float(vals["dT"][0, 0]), plane,
                    estimate_plane, alignment, solution.cost, solution.status, solution.iterations)


@dataclass(frozen=True)
class Decomposition:
    """Forces on the ball (N, rows = frames ``index``): the measured net force m a, gravity,
    the measured contact force m a - m g, the model's contact force at the estimate, and
    the root force (measured - gravity - model)."""

    index: np.ndarray
    t: np.ndarray
    net: np.ndarray
    gravity: np.ndarray
    measured_contact: np.ndarray
    model_contact: np.ndarray
    root: np.ndarray

    @property
    def explained(self) -> float:
        """1 - sum ||f_root||^2 / sum ||m a - m g||^2: the share of the non-gravitational
        force (its squared norm) that the fitted contact model explains."""
        return 1.0 - float(np.sum(self.root ** 2) / np.sum(self.measured_contact ** 2))


def decompose(positions: np.ndarray, fps: float, scene: Scene, est: Estimate,
              law: ContactLaw = THESIS) -> Decomposition:
    """The force decomposition of thesis Fig. 5.2 with the estimated parameters."""
    index, p, v, a = model_samples(positions, 1.0 / fps, est.alignment)
    n = est.plane.n
    m = scene.mass_kg
    model = law.numpy((p - scene.radius_m * n).T, v.T, n, est.plane.offset, est.kN, est.dN, est.dT).T
    gravity = np.broadcast_to(m * scene.g, a.shape).copy()
    net = m * a
    return Decomposition(index, index / fps, net, gravity, net - gravity, m * model, net - gravity - m * model)
