"""Tracking = a motion prior + a likelihood + the SMC engine; and the track file.

``TrackerModel`` adapts any ``interfaces.MotionPrior`` and ``interfaces.Likelihood`` to the
engine's ``smc.SMCModel``: the particle state carries the prior's state together with the
world joints (N, J, 3) m of this frame and of the previous one (the image likelihood's
optical-flow term compares them), so each frame's joints are computed once, in the prior.

On keypoints the MAP path is then refined as a whole (``map_refine``: the tracker's body
fitted to the keypoints near the MAP, with smooth parameter paths; ``TRACKING_REFINE``).
``make_prior`` builds the priors with the tracker's calibration (``tracking_calibration``).

``write_track`` writes the MAP 3D trajectory as a FORMATS.md motion file (so
``python -m problems.smooth track.h5`` smooths the track) plus a ``/track`` group: per frame
ESS, cumulative log-evidence, resampling flags, the posterior-mean joints, (walker priors)
the fraction of fallen walkers and (refined) the filter's own MAP path
(``smc_map_positions``); attributes with the status ("failed" when every walker fell: the
track is lost, ``lost_at_frame``), prior, particle count, resampling settings,
log-likelihood and timings (s).
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

import h5py
import numpy as np

from problems.common.atomic import atomic_path
from problems.mocap.motion import Motion
from problems.mocap.motion_file import write_motion
from problems.track.interfaces import Likelihood, MotionPrior, ParticleState
from problems.track.map_refine import refined_path
from problems.track.moves import PlacementMoves, StanceHistory, moves_for
from problems.track.smc import Annealing, SMCConfig, SMCResult, run_smc
from problems.track.tracking_calibration import (TRACKING_ANGLE_SD, TRACKING_HEADING_ROW, TRACKING_LEG_FIX,
                                                 TRACKING_LEG_LINE, TRACKING_ORIGIN_SD, TRACKING_PHASE_SD,
                                                 TRACKING_ROWS, TRACKING_TORSO_COUPLING)


@dataclass(frozen=True)
class TrackState:
    """The prior's particle state with its world joints now and one frame before (m), and
    the prior's state one frame before (``before``: the history the moves condition on);
    ``stance``: the joints of the walker's earlier frames of its current stance (the
    placement moves, ``moves.PlacementMoves``; None without them)."""

    inner: ParticleState
    joints: np.ndarray
    previous: np.ndarray | None
    before: ParticleState | None = None
    stance: StanceHistory | None = None

    @property
    def n(self) -> int:
        return self.inner.n

    def take(self, indices: np.ndarray) -> "TrackState":
        return TrackState(self.inner.take(indices), self.joints[indices],
                          None if self.previous is None else self.previous[indices],
                          None if self.before is None else self.before.take(indices),
                          None if self.stance is None else self.stance.take(indices))


@dataclass(frozen=True)
class TrackerModel:
    """``smc.SMCModel`` of a prior, a likelihood and an initial sampler ``initial_state(n, rng)``."""

    prior: MotionPrior
    likelihood: Likelihood
    initial_state: Callable[[int, np.random.Generator], ParticleState]
    n_frames: int
    moves: Callable | None = None
    """``moves.moves_for(prior)`` for the annealed update (None: no moves)."""
    fallen_fraction: dict[int, float] = field(default_factory=dict)
    """Per frame, the fraction of particles whose walker had fallen at its last observation
    (the filter's own pass comes after any look-ahead of the same frame, so it is the
    filter's); filled while running."""
    laplace: bool = True
    """Also move by ``laplace.laplace_move`` (Gauss-Newton independence proposals) when the
    likelihood has ``residuals`` (keypoints)."""
    acceptance: dict[int, list] = field(default_factory=dict)
    """Per frame, the Metropolis acceptance rate of each annealing stage's moves."""
    placement: PlacementMoves | None = None
    """Moves of each walker's stance placement over its stance so far (``placement_moves``);
    the records then carry each particle's origin and stance length (``track`` uses them)."""

    def initial(self, n: int, rng: np.random.Generator) -> TrackState:
        inner = self.initial_state(n, rng)
        stance = None
        if self.placement is not None:  # the first stance is placed as every later one (the moves' prior)
            placement = self.prior.origin_sd * rng.standard_normal((n, 2))
            origin = inner.origin.copy()
            origin[:, :2] += placement
            inner = dataclasses.replace(inner, origin=origin, placement=placement)
        joints = np.asarray(self.prior.joints(inner), dtype=float)
        if self.placement is not None:
            stance = StanceHistory.empty(n, int(np.ceil(STANCE_BUFFER_S * self.prior.fps)), joints.shape[1])
        return TrackState(inner, joints, None, stance=stance)

    def propagate(self, state: TrackState, frame: int, rng: np.random.Generator) -> TrackState:
        inner = self.prior.step(state.inner, rng)
        stance = None
        if state.stance is not None:
            struck = ~np.isclose(inner.stride_time, state.inner.stride_time + self.prior.dt)
            stance = state.stance.advance(state.joints, struck)
        return TrackState(inner, np.asarray(self.prior.joints(inner), dtype=float), state.joints, state.inner, stance)

    def move(self, frame: int, state: TrackState, log_g: np.ndarray, beta: float, n_moves: int,
             rng: np.random.Generator) -> tuple[TrackState, np.ndarray]:
        """Metropolis moves (``moves``) of the frame's DOFs for the annealed update; none at
        frame 0 (no history to condition on: the initial set is only reweighted)."""
        if state.before is None or self.moves is None:
            return state, log_g

        def likelihood(joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
            previous = None if state.previous is None else state.previous[rows]
            return np.asarray(self.likelihood.log_likelihood(frame, joints, self.prior.joint_names,
                                                             previous=previous), dtype=float)

        def residuals(joints: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            previous = None if state.previous is None else state.previous[rows]
            return self.likelihood.residuals(frame, joints, self.prior.joint_names, previous=previous)

        use = self.laplace and has_residuals(self.likelihood)
        inner, log_g, rate = self.moves(state.before, state.inner, log_g, beta, n_moves, likelihood, rng,
                                        residuals=residuals if use else None)
        self.acceptance.setdefault(frame, []).append(rate)
        joints, stance = np.asarray(self.prior.joints(inner), dtype=float), state.stance
        if self.placement is not None and stance is not None:
            inner, joints, stance, log_g = self.placement(frame, inner, joints, stance, log_g, beta, n_moves, rng)
        return TrackState(inner, joints, state.previous, state.before, stance), log_g

    def observe(self, frame: int, state: TrackState) -> tuple[np.ndarray, np.ndarray]:
        """Likelihood of each particle; a walker that fell (``fallen``, frozen by the prior)
        gets weight zero unless every particle fell."""
        log_g = np.asarray(self.likelihood.log_likelihood(frame, state.joints, self.prior.joint_names,
                                                          previous=state.previous), dtype=float)
        fallen = getattr(state.inner, "fallen", None)
        if fallen is not None:
            self.fallen_fraction[frame] = float(np.mean(fallen))
            if not np.all(fallen):
                log_g = np.where(fallen, -np.inf, log_g)
        record = state.joints
        if state.stance is not None:  # + the origin and the stance's earlier frames (``track``)
            count = np.zeros((state.n, 1, 3))
            count[:, 0, 0] = state.stance.count
            record = np.concatenate([record, state.inner.origin[:, None], count], axis=1)
        return log_g, record.astype(np.float32)


def has_residuals(likelihood: Likelihood) -> bool:
    """Whether ``likelihood`` gives Gauss-Newton residuals (keypoints, possibly with the
    ground-contact term), as ``laplace`` needs."""
    from problems.track.ground_contact import GroundContact

    inner = likelihood.likelihood if isinstance(likelihood, GroundContact) else likelihood
    return hasattr(inner, "residuals")


PRIORS = ("anthropomorphic", "kneed", "kinematic")

ANNEALING = Annealing(ess_fraction=0.5, moves=2, max_stages=12)
"""The tracker's annealed update (``smc.Annealing``, Metropolis moves of ``moves``): each
tempering stage keeps half the N_eff, two sweeps of block moves per stage. Walk render, 500
particles (``python -m problems.track.floors``): without it the kinematic/AW per-frame N_eff
is 4/12 of 500, rel 123/203 mm; with it N_eff ~430/390 and 94/82 mm."""


def tracking_likelihood(prior_name: str, likelihood: Likelihood) -> Likelihood:
    """The likelihood the tracker weights with: the kinematic prior's body also has its
    lowest sole on the ground (``ground_contact``); a walker stands on its stance foot."""
    from problems.track.ground_contact import GroundContact

    return GroundContact(likelihood) if prior_name == "kinematic" else likelihood


TRACKING_REFINE = True
"""Refine the MAP path on keypoints (``map_refine.refine_path``; not in the thesis). AW, 300
particles, seed 0, rel / abs mm, filter's MAP -> refined (interactive, on the cases of
results/track/fdf42d7): walk 56 / 61 -> 42 / 47, OpenSim 75 / 126 -> 31 / 51, turning 62 / 178
-> 45 / 166; with the lateral balance term (987f7a2, results/track/51e4676): 34 / 45, 32 / 52,
38 / 166; with the centroid's depth along the ray free (aa9b721, ``map_refine.DEPTH_SD``,
results/track/aa9b721): 34 / 42, 36 / 40, 37 / 51. Video: not refined (no per-keypoint residuals)."""


TRACKING_PRE_SWING_S: Mapping[str, float] = MappingProxyType({"video": 0.0, "keypoints": 0.1})
"""The AW tracker's ``WalkerPrior.pre_swing_s`` (s) by likelihood: for that long after a heel strike
the trailing knee keeps the stance-knee row (the person's foot is down until toe-off, ~10 % of the
gait cycle; not tuned). Keypoints 0.1 since session 14, with ``map_refine.GROUND_SD``: measured in
results/track/preswing-000bc18/ground (occlusion criterion on seeds 0-3, seed 2 24.9 -> 52.5 %;
the six cases within both targets). Video 0 (not measured there: the video path unchanged)."""


def make_prior(name: str, fps: float, height_m: float | None = None, dims: Any = None,
               likelihood: str = "keypoints", knee_max: float | None = None) -> tuple[MotionPrior, dict[str, Any]]:
    """The motion prior called ``name`` (one of ``PRIORS``) at ``fps`` Hz for a person of
    stature ``height_m`` (Froude-scaled walkers; default: leg length 1 m), with the heading
    row ``TRACKING_HEADING_ROW``, and the extra keywords its ``initial`` needs (the
    kinematic prior starts from an AW initial set of the same body); ``dims``
    (``body_pose.BodyDimensions``): the 3D body's segment lengths (default: de Leva
    fractions of the stature; ``body_fit.keypoint_body`` fits them to keypoints);
    ``likelihood`` ("keypoints" or "video"): the walkers' ``TRACKING_TORSO_COUPLING``, ``TRACKING_LEG_FIX``,
    the AW's ``TRACKING_PRE_SWING_S``;
    ``knee_max`` (rad; None: Table 3.1's pi): the knee flexion limit of every knee row (the
    walkers' stance and swing knee, the kinematic prior's knee), a lever measured in
    results/track/levers-9fd7282 (not used by default)."""
    from problems.track.priors.dofs3d import DofParams

    if likelihood not in TRACKING_TORSO_COUPLING:
        raise ValueError(f"unknown likelihood {likelihood!r}; choose from {', '.join(TRACKING_TORSO_COUPLING)}")

    from problems.track.priors.dofs3d import SWING_KNEE
    from problems.track.priors.kinematic import KNEE

    rows = {"torso_up": DofParams(*TRACKING_HEADING_ROW), **{k: DofParams(*v) for k, v in TRACKING_ROWS.items()}}
    upper = np.pi if knee_max is None else float(knee_max)
    if knee_max is not None:
        rows = {**rows, "swing_knee": dataclasses.replace(SWING_KNEE, upper=upper),
                "stance_knee": DofParams(0.75, 20.0, 0.0, 50.0, 0.0, upper)}
    if name == "anthropomorphic":
        from problems.track.priors.anthropomorphic import AnthropomorphicPrior
        offset, knee = TRACKING_LEG_FIX[likelihood]
        knee_row = DofParams(0.75, 20.0, knee, 50.0, 0.0, upper)  # Table 3.1's stance knee, rest ``knee``
        prior = AnthropomorphicPrior(fps=fps, height_m=height_m, dof_rows={**rows, "stance_knee": knee_row}, dims=dims)
        prior.origin_sd = TRACKING_ORIGIN_SD
        prior.torso_coupling = TRACKING_TORSO_COUPLING[likelihood]
        prior.leg_line, prior.phase_sd, prior.thigh_offset = TRACKING_LEG_LINE, TRACKING_PHASE_SD, offset
        prior.angle_sd = TRACKING_ANGLE_SD * 30.0 / fps
        prior.pre_swing_s = TRACKING_PRE_SWING_S[likelihood]
        return prior, {}
    if name == "kneed":
        from problems.track.priors.kneed import KneedPrior
        prior = KneedPrior(fps=fps, height_m=height_m, dof_rows=rows, dims=dims)
        prior.origin_sd = TRACKING_ORIGIN_SD
        prior.torso_coupling = TRACKING_TORSO_COUPLING[likelihood]
        return prior, {}
    if name == "kinematic":
        from problems.track.priors.anthropomorphic import AnthropomorphicPrior
        from problems.track.priors.kinematic import KinematicPrior
        knee_rows = {} if knee_max is None else {"knee": dataclasses.replace(KNEE, upper=upper)}
        return (KinematicPrior(fps=fps, height_m=height_m, dof_rows={**rows, **knee_rows}, dims=dims),
                {"walker_prior": AnthropomorphicPrior(fps=fps, height_m=height_m, dof_rows=rows, dims=dims)})
    raise ValueError(f"unknown prior {name!r}; choose from {', '.join(PRIORS)}")


@dataclass(frozen=True)
class TrackResult:
    """MAP joints (T, J, 3) m (the path of the particle with the largest final weight; on
    keypoints refined by ``map_refine``, the filter's own path in ``smc_joints``),
    posterior-mean joints (T, J, 3), the engine's per-frame output, and run metadata;
    ``seconds``: the filter and the refinement (``refine_seconds``)."""

    names: tuple[str, ...]
    fps: float
    joints: np.ndarray
    mean_joints: np.ndarray
    smc: SMCResult
    prior: str
    config: SMCConfig
    seconds: float
    info: Mapping[str, Any] = field(default_factory=dict)
    fallen_fraction: np.ndarray | None = None
    smc_joints: np.ndarray | None = None
    """The filter's MAP path (T, J, 3) m before ``map_refine`` (None: not refined)."""
    refine_seconds: float = 0.0

    @property
    def lost_at(self) -> int | None:
        """First frame at which every particle's walker had fallen (the track is lost: the
        frozen walkers cannot follow the person), None if never."""
        if self.fallen_fraction is None:
            return None
        lost = np.nonzero(self.fallen_fraction >= 1.0)[0]
        return int(lost[0]) if lost.size else None

    @property
    def status(self) -> str:
        """"ok", or "failed" when the track was lost (``lost_at``)."""
        return "ok" if self.lost_at is None else "failed"

    @property
    def fps_achieved(self) -> float:
        """Frames tracked per second of wall time."""
        return self.joints.shape[0] / self.seconds


def track(prior: MotionPrior, likelihood: Likelihood,
          initial_state: Callable[[int, np.random.Generator], ParticleState], config: SMCConfig,
          rng: np.random.Generator, prior_name: str, n_frames: int | None = None,
          progress: Callable[[int, float], None] | None = None,
          info: Mapping[str, Any] | None = None, laplace: bool = True, placement: bool = True,
          refine: bool = TRACKING_REFINE) -> TrackResult:
    """Track over the likelihood's frames (or the first ``n_frames``); ``laplace``: with the
    Gauss-Newton moves (``TrackerModel.laplace``); ``placement``: with the walkers' stance
    placement moves (``placement_moves``); ``refine``: the MAP path refined on keypoints
    (``refined_path``)."""
    frames = likelihood.n_frames if n_frames is None else min(int(n_frames), likelihood.n_frames)
    moves = None if config.annealing is None else moves_for(prior)
    model = TrackerModel(prior, likelihood, initial_state, frames, moves=moves, laplace=laplace,
                         placement=placement_moves(prior, likelihood) if placement and moves is not None else None)
    start = time.perf_counter()
    result = run_smc(model, config, rng, progress)
    seconds = time.perf_counter() - start
    fallen = (np.array([model.fallen_fraction.get(k, np.nan) for k in range(frames)])
              if model.fallen_fraction else None)
    n_joints = len(prior.joint_names)
    path = result.map_path.astype(np.float64)
    if model.placement is not None:
        path = stance_path(path[:, :n_joints], path[:, n_joints], path[:, n_joints + 1, 0])
    smc_path, refine_start = None, time.perf_counter()
    if refine and (refined := refined_path(prior, likelihood, path)) is not None:  # keypoints only
        smc_path, path = path, refined
    refine_seconds = time.perf_counter() - refine_start if smc_path is not None else 0.0
    return TrackResult(names=tuple(prior.joint_names), fps=float(prior.fps), joints=path,
                       mean_joints=result.means[:, :n_joints], smc=result, prior=prior_name, config=config,
                       seconds=seconds + refine_seconds, info=dict(info or {}), fallen_fraction=fallen,
                       smc_joints=smc_path, refine_seconds=refine_seconds)



STANCE_BUFFER_S = 1.0
"""Longest stance (s) whose placement the placement moves still move (``moves.StanceHistory``)."""


def placement_moves(prior: MotionPrior, likelihood: Likelihood) -> PlacementMoves | None:
    """``moves.PlacementMoves`` for a walker prior with a stance placement (``origin_sd`` > 0)
    and a likelihood of keypoints (its earlier frames are re-evaluated at every move, cheap for
    keypoints; the image likelihood's optical flow would also need each frame's previous
    joints): None otherwise."""
    if getattr(prior, "origin_sd", 0.0) <= 0 or not has_residuals(likelihood) or hasattr(prior, "transition_arrays"):
        return None
    names = prior.joint_names
    return PlacementMoves(prior, lambda frame, joints: np.asarray(likelihood.log_likelihood(frame, joints, names),
                                                                   dtype=float))


def stance_path(joints: np.ndarray, origin: np.ndarray, count: np.ndarray) -> np.ndarray:
    """The MAP particle's path with each stance at its final placement: ``joints`` (T, J, 3)
    as recorded frame by frame, ``origin`` (T, 3) the recorded walker origins, ``count`` (T,)
    the stance's earlier frames (0: a stance starts on that frame). The placement moves
    (``moves.PlacementMoves``) translate a stance's earlier frames together with its origin,
    so frame s of a stance ending at frame e is at joints[s] + origin[e] - origin[s]."""
    out = joints.copy()
    starts = np.r_[np.nonzero(count == 0)[0], len(joints)]
    if starts[0] != 0:
        starts = np.r_[0, starts]
    for a, b in zip(starts[:-1], starts[1:]):
        out[a:b] += (origin[b - 1] - origin[a:b])[:, None, :]
    return out


def track_motion(result: TrackResult, source: str) -> Motion:
    """The MAP trajectory as a Motion (world frame of the camera file, z up)."""
    return Motion(fps=result.fps, up=np.array([0.0, 0.0, 1.0]), source=source,
                  names=result.names, positions=result.joints)


def write_track(path: str | os.PathLike[str], result: TrackResult, source: str) -> None:
    """Motion file of the MAP trajectory + the ``/track`` group, written atomically."""
    smc = result.smc
    with atomic_path(path) as tmp:
        write_motion(tmp, track_motion(result, source))
        with h5py.File(tmp, "a") as f:
            g = f.create_group("track")
            g.attrs["prior"] = result.prior
            g.attrs["status"] = result.status
            g.attrs["lost_at_frame"] = np.int64(-1 if result.lost_at is None else result.lost_at)
            g.attrs["n_particles"] = np.int64(result.config.n_particles)
            g.attrs["ess_fraction"] = np.float64(result.config.ess_fraction)
            g.attrs["resampling"] = result.config.scheme.name
            la = result.config.lookahead
            g.attrs["lookahead_tau"] = np.int64(-1 if la is None else la.tau)
            g.attrs["lookahead_gamma"] = np.float64(0.0 if la is None else la.gamma)
            g.attrs["log_likelihood"] = np.float64(smc.log_likelihood)
            g.attrs["seconds_total"] = np.float64(result.seconds)
            g.attrs["frames_per_second"] = np.float64(result.fps_achieved)
            for key, value in smc.timings.items():
                g.attrs[f"seconds_{key}" if key != "simulated_frames" else key] = np.float64(value)
            for key, value in result.info.items():
                g.attrs[key] = value
            g["ess"] = smc.ess
            g["log_evidence"] = smc.log_evidence
            g["resampled"] = smc.resampled.astype(np.int8)
            g["mean_positions"] = result.mean_joints
            if result.fallen_fraction is not None:
                g["fallen_fraction"] = result.fallen_fraction
            if result.smc_joints is not None:
                g["smc_map_positions"] = result.smc_joints
                g.attrs["seconds_refine"] = np.float64(result.refine_seconds)
