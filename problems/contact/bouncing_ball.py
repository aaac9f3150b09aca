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

CLI: ``python -m problems.bouncing_ball --out DIR`` prints true vs estimated parameters
per plane and surface, and writes ``DIR/bouncing_ball.json`` and one figure per plane,
``DIR/bouncing_ball_<plane>.png`` (height over time and the force decomposition for both
surfaces).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from dataclasses import dataclass, field
from typing import Sequence

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from dynamics.contact import DN_BOUNDS, DT_BOUNDS, KN_BOUNDS, THESIS, ContactLaw
from ocp.layout import Layout
from ocp.solve import NLP, Solver, SolverOptions
from problems.common.atomic import atomic_path
from problems.common.cli import FAILED, Parser, fail

G = 9.81
ALIGNMENTS = ("centred", "euler")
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
    gravity: float = G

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
def forward_differences(positions: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocities (T-1, 3) and accelerations (T-2, 3) of positions (T, 3) by forward
    differences (thesis 5.3.2)."""
    p = np.asarray(positions, float)
    v = np.diff(p, axis=0) / dt
    return v, np.diff(v, axis=0) / dt


def model_samples(positions: np.ndarray, dt: float, alignment: str = "centred"):
    """(times index, positions, velocities, accelerations) paired for the root force:
    ``a_k`` with the model at ``(p_{k+1}, (v_k + v_{k+1})/2)`` ("centred") or at
    ``(p_k, v_k)`` ("euler", the thesis). Returns the frame index each row belongs to."""
    if alignment not in ALIGNMENTS:
        raise ValueError(f"alignment must be one of {ALIGNMENTS}, got {alignment!r}")
    p = np.asarray(positions, float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 3:
        raise ValueError("positions must be (T, 3) with T >= 3")
    v, a = forward_differences(p, dt)
    if alignment == "centred":
        return np.arange(1, len(p) - 1), p[1:-1], 0.5 * (v[:-1] + v[1:]), a
    return np.arange(len(p) - 2), p[:-2], v[:-1], a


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


def _plane_normal(tilt):
    """Unit normal (a, b, 1) / |(a, b, 1)|: any plane within 45 degrees of level."""
    raw = ca.vertcat(tilt[0], tilt[1], 1.0)
    return raw / ca.norm_2(raw)


def estimate(positions: np.ndarray, fps: float, scene: Scene, *, estimate_plane: bool = False,
             alignment: str = "centred", law: ContactLaw = THESIS,
             options: SolverOptions = SolverOptions(tol=1e-12)) -> Estimate:
    """theta minimising sum_k ||f_root,k||^2 (per unit mass) from sampled ball centres.

    The plane is the scene's unless ``estimate_plane``; then its normal (two slopes, the
    normal within 45 degrees of +z) and offset are unknowns too, started level at the
    lowest observed contact point. Gravity and the radius are known.
    """
    dt = 1.0 / fps
    _, p, v, a = model_samples(positions, dt, alignment)
    n_rows = len(a)
    layout = Layout()
    layout.add("kN", (1, 1), *KN_BOUNDS)
    layout.add("dN", (1, 1), *DN_BOUNDS)
    layout.add("dT", (1, 1), *DT_BOUNDS)
    if estimate_plane:
        layout.add("slopes", (2, 1), -1.0, 1.0)
        layout.add("offset", (1, 1))
    w, parts = layout.symbols()
    data = ca.MX.sym("data", 9 * n_rows)
    P = ca.reshape(data[: 3 * n_rows], 3, n_rows)
    V = ca.reshape(data[3 * n_rows: 6 * n_rows], 3, n_rows)
    A = ca.reshape(data[6 * n_rows:], 3, n_rows)
    if estimate_plane:
        normal, offset = _plane_normal(parts["slopes"]), parts["offset"]
    else:
        normal, offset = ca.DM(scene.plane.n), scene.plane.offset
    contact = law.function(n_rows)(P - ca.repmat(scene.radius_m * normal, 1, n_rows), V, normal, offset,
                                   parts["kN"], parts["dN"], parts["dT"])
    root = A - ca.repmat(ca.DM(scene.g), 1, n_rows) - contact
    nlp = NLP(layout, w, data, ca.sumsqr(root), ca.MX(0, 1), np.zeros(0), np.zeros(0),
              {"normal": normal, "offset": offset})
    guess = {"kN": np.array([[10.0]]), "dN": np.array([[1.0]]), "dT": np.array([[1.0]])}
    if estimate_plane:
        guess["slopes"] = np.zeros((2, 1))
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


# -- the study -----------------------------------------------------------------------------
@dataclass(frozen=True)
class SurfaceResult:
    surface: Surface
    t: np.ndarray
    centres: np.ndarray
    heights: np.ndarray        # lowest point above the true plane, m
    estimate: Estimate
    decomposition: Decomposition


@dataclass(frozen=True)
class Study:
    name: str
    scene: Scene
    fps: float
    results: tuple[SurfaceResult, ...]


def build(scene: Scene = TILTED, surfaces: Sequence[Surface] = (HARD, SOFT), fps: float = 200.0, *,
          name: str = "tilted", estimate_plane: bool = False, alignment: str = "centred",
          law: ContactLaw = THESIS) -> Study:
    """Simulate, sample at ``fps`` and estimate for each surface (pure: no files).

    200 Hz by default: the fastest change in the contact force is the ball's passage
    through the distance sigmoid's band (h(-60 d) from 0.88 to 0.12 over 3.3 cm), which at
    the impact speed from a 10 cm drop (1.4 m/s) takes ~24 ms, about 5 frames at 200 Hz;
    contact itself lasts 0.2-0.4 s. The centred second difference's error is then ~0.2 %
    in dN (1 % at 100 Hz).
    """
    results = []
    for surface in surfaces:
        trajectory = simulate(scene, surface, law)
        t, centres = sample(trajectory, fps)
        est = estimate(centres, fps, scene, estimate_plane=estimate_plane, alignment=alignment, law=law)
        heights = centres @ scene.plane.n - scene.plane.offset - scene.radius_m
        results.append(SurfaceResult(surface, t, centres, heights, est, decompose(centres, fps, scene, est, law)))
    return Study(name, scene, fps, tuple(results))


def summary(study: Study) -> dict:
    """JSON-ready numbers of a study."""
    rows = []
    for r in study.results:
        e = r.estimate
        true_n = study.scene.plane.n
        angle = math.degrees(math.acos(min(1.0, float(e.plane.n @ true_n))))
        rows.append({
            "surface": r.surface.name,
            "true": {"kN": r.surface.kN, "dN": r.surface.dN, "dT": r.surface.dT},
            "estimated": {"kN": e.kN, "dN": e.dN, "dT": e.dT},
            "relative_error": {k: getattr(e, k) / getattr(r.surface, k) - 1 for k in ("kN", "dN", "dT")},
            "plane_estimated": e.plane_estimated,
            "plane_angle_error_deg": angle,
            "plane_offset_error_m": e.plane.offset - study.scene.plane.offset,
            "explained": r.decomposition.explained,
            "max_penetration_m": float(-np.min(r.heights)),
            "cost": e.cost, "status": e.status, "iterations": e.iterations,
        })
    return {"plane": study.name, "normal": list(study.scene.plane.normal), "offset": study.scene.plane.offset,
            "fps": study.fps, "alignment": study.results[0].estimate.alignment if study.results else None,
            "surfaces": rows}


def plot(study: Study, path) -> None:
    """Height over time (top) and the force decomposition along the plane normal (bottom),
    one column per surface; written atomically."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = study.scene.plane.n
    fig, axes = plt.subplots(2, len(study.results), figsize=(5.5 * len(study.results), 6.5),
                             sharex=True, squeeze=False)
    for col, r in enumerate(study.results):
        e, dec = r.estimate, r.decomposition
        ax = axes[0, col]
        ax.plot(r.t, 100 * r.heights, color="k")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_title(f"{r.surface.name}: kN {r.surface.kN:g} -> {e.kN:.2f}, dN {r.surface.dN:g} -> {e.dN:.2f}")
        ax.set_ylabel("lowest point above plane (cm)")
        ax = axes[1, col]
        ax.plot(dec.t, dec.net @ n, color="k", lw=1.0, label="net m a")
        ax.plot(dec.t, dec.gravity @ n, color="tab:green", label="gravity")
        ax.plot(dec.t, dec.measured_contact @ n, color="tab:blue", label="contact (m a - m g)")
        ax.plot(dec.t, dec.model_contact @ n, color="tab:red", ls="--", label="contact model")
        ax.plot(dec.t, dec.root @ n, color="tab:purple", lw=0.8, label="root force")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("force along the normal (N)")
        if col == 0:
            ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Bouncing ball, {study.name} plane (n = {np.round(n, 3).tolist()}, offset "
                 f"{study.scene.plane.offset:g} m), {study.fps:g} Hz, {study.results[0].estimate.alignment} differences")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"must be positive and finite, got {text}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.bouncing_ball",
                    description="Bouncing ball on a hard and a soft surface (thesis 5.2): simulate, "
                                "then estimate stiffness and damping from the sampled positions.")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--fps", default="200", help="sample rate of the positions, Hz (default 200)")
    parser.add_argument("--plane", choices=("tilted", "level", "both"), default="both",
                        help="tilted: 10 deg, offset 5 cm; level: z = 0 (default both)")
    parser.add_argument("--estimate-plane", action="store_true",
                        help="estimate the plane's normal and offset too")
    parser.add_argument("--alignment", choices=ALIGNMENTS, default="centred",
                        help="where the forward differences are evaluated (default centred; euler = thesis)")
    args = parser.parse_args(argv)
    try:
        fps = _positive(args.fps)
    except ValueError as exc:
        fail(f"--fps {exc}")
    if fps < 10:
        fail(f"--fps must be at least 10 Hz to see a bounce, got {args.fps}")
    names = ("tilted", "level") if args.plane == "both" else (args.plane,)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        fail(f"--out {out} exists and is not a directory")
    report = []
    ok = True
    print(f"{'plane':7s} {'surface':7s} {'kN true':>8s} {'kN est':>8s} {'dN true':>8s} {'dN est':>8s} "
          f"{'dT true':>8s} {'dT est':>8s} {'explained':>9s}  status")
    for name in names:
        study = build(SCENES[name], fps=fps, name=name, estimate_plane=args.estimate_plane,
                      alignment=args.alignment)
        report.append(summary(study))
        for r in study.results:
            e, s = r.estimate, r.surface
            ok &= e.converged
            print(f"{name:7s} {s.name:7s} {s.kN:8.3f} {e.kN:8.3f} {s.dN:8.3f} {e.dN:8.3f} {s.dT:8.3f} "
                  f"{e.dT:8.3f} {r.decomposition.explained:9.5f}  {e.status}")
        plot(study, out / f"bouncing_ball_{name}.png")
    with atomic_path(out / "bouncing_ball.json") as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out / 'bouncing_ball.json'} and {len(names)} figure(s) in {out}")
    if not ok:
        print("error: an estimate did not converge", file=sys.stderr)
        return FAILED
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
