"""What both walker priors share: one frame of the walker for all particles, the leg swap
and the stance origin carried in the world, the 3D DOFs of (3.17) conditioned on the
walker, the body pose, and the initial particle sets.

Per frame (thesis 3.4, (3.19)): the subclass samples the controls of every particle
(``sample_controls``); the walker is integrated over the frame (``WalkerStepper``), the
subclass drawing the toe-off impulse at each heel strike from the pre-collision state
(``strike_controls``) and updating its per-stride statistics after it (``after_strikes``);
then the 3D DOFs are sampled given the new walker state. Heel strike moves the stance
origin forward by the walker's ``origin_shift`` along the plane's heading and sideways to
where the swing foot was (``foot_spacing``: the 3D feet are a hip width apart); the plane then
turns to the torso's current yaw (DOF torso_up) about the new contact point: a walker
turns by placing its steps, its planted stance foot does not rotate. Between strikes the
torso yaw turns the upper body and the hip line relative to the plane.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from problems.track.priors import dofs3d
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions, Pose3D, joints_on_contact, plane_axes
from problems.track.priors.pose_fit import fit_walker_pose
from problems.track.priors.state import DOF, DOF_NAMES, WalkerState
from problems.track.priors.step_turn import strike_heading
from problems.track.priors.walker_step import WalkerStepper


INITIAL_KNEE_MAX = 1.1
"""Largest initial knee flexion (rad), about the peak swing-knee flexion of human walking."""


class WalkerPrior:
    """Base of the AW and KW priors (``interfaces.MotionPrior``).

    ``foot_index``: coordinate of the stance foot's rolling angle; ``leg_indices``: the
    stance and swing thigh coordinates; ``walker_dofs``: 3D DOFs set by the walker
    (not sampled); ``fixed_controls``: when given, every particle uses these controls on
    every frame and at every heel strike (no control noise: the deterministic walker).
    """

    joint_names: tuple[str, ...] = JOINT_NAMES
    foot_index: int = 0
    leg_indices: tuple[int, int] = (0, 1)
    walker_dofs: tuple[str, ...] = ()
    origin_sd: float = 0.0
    """sd (m) of a horizontal Gaussian displacement of the new stance foot's placement at
    each heel strike (0: none, the walker's own gait): the stance origin moves by it on the
    frame of the strike only, so between strikes the stance foot's contact stays where it
    was put (it rolls, it never slides: a known ground and the foot's 2D keypoint then fix
    its 3D position). The tracker sets it (``tracking_calibration.TRACKING_ORIGIN_SD``) so that a gait
    whose step length or heading differs from the person's does not carry the whole body
    away: the Metropolis moves re-anchor each new foot placement (``moves.WalkerMoves``).
    (Before, this was a per-frame random walk of the origin: the stance foot slid ~0.75 m/s
    in the tracking prior, the MAP's ~0.65 m/s on the walk against the truth's 0.01 m/s.)"""
    angle_sd: float = 0.0
    """sd (rad) of a Gaussian displacement of each upright walker's angles ``x[:, :n_q]`` per
    frame, drawn after the frame's dynamics and 3D DOFs (0: none, the walker's own gait; the
    velocities are not displaced). The tracker sets it (``tracking_calibration.TRACKING_ANGLE_SD``) so
    that the walker's phase is part of what the Metropolis moves re-anchor on the
    observations (``moves.WalkerMoves``): without it the walker's own state is the
    deterministic image of its controls, resampling narrows it to a few ancestors and one
    lineage's fall loses the whole track."""
    phase_sd: float = 0.0
    """sd (dimensionless) of a per-frame time warp of each upright walker: its dynamics are
    integrated over dt (1 + e) s, e ~ N(0, phase_sd^2) clipped to [-0.9, 2], while the world
    clock (3D DOFs, stride times) advances by dt (0: none). Not in the thesis: a person's
    cadence varies, and the walker's phase (when its heel strikes) otherwise changes only
    through its controls; re-timing its own motion searches the phase without leaving the
    walker's states. The tracker sets it (``tracking_calibration.TRACKING_PHASE_SD``)."""
    leg_line: bool = False
    """Whether the walker's leg angle is the 3D leg's hip-to-ankle line (True) or its thigh
    (False: the thesis's "hip X rotation = the walker's leg angle"). The walker's leg is
    straight from hip to foot; a human swing leg flexes its knee, so its thigh leads the
    hip-ankle line by atan2(shank sin(knee), thigh + shank cos(knee)) (~10 deg at 40 deg of
    knee flexion). With the thigh convention the keypoints pull the walker's swing leg ahead
    of the person's, its heel strikes come early (walk, seed 0: strikes at frames 50, 61, 68
    against the truth's 53, 72, 91), the steps shorten and every walker falls (3.0 s);
    ``initial_from_pose`` then matches the walker's phase to the pose's hip-ankle lines.
    Measured (keypoints, first 100 frames, 300 particles, seeds 0 / 1 / 2, abs / rel mm,
    thigh -> line): walk 251 / 154 (lost) -> 70 / 52, 124 / 59 -> 151 / 105, 93 / 62 -> 103 /
    67; turning walk 142 / 68 -> lost, 150 / 57 -> 89 / 60, 152 / 91 -> lost; with the phase
    noise (``phase_sd`` 0.2, thigh -> line): 69 / 57 -> 294 / 184 (lost), 73 / 54 -> 58 / 51,
    89 / 59 -> 82 / 52; 156 / 67 -> 144 / 80 (90 frames), 96 / 58 -> 83 / 55, 120 / 57 -> 121 / 58. The
    tracker keeps the thigh (``tracking_calibration.TRACKING_LEG_LINE``)."""
    thigh_offset: float = 0.0
    """Constant (rad, forward positive) added to both thighs' sagittal angles over the
    walker's leg angles (0: the thesis's "hip X rotation = the walker's leg angle"). Not in the
    thesis: the walker's straight legs swing symmetrically about the vertical, while a
    person's thighs sit forward of it on average (walking, thigh to vertical: about +25 deg at
    heel strike, -10 to -15 deg at toe-off; the renders' truth: stance / swing thigh means
    +8.8 / +10.9 deg, the tracker's walker ~0) because the flexed knee puts the foot behind
    the thigh's line. The tracker sets it by likelihood (``tracking_calibration.TRACKING_LEG_FIX``)."""
    pre_swing_s: float = 0.0
    """s after each heel strike during which the trailing knee keeps the stance-knee row (0: the
    roles swap at the strike, Table 3.1). Not in the thesis: the walker's double support is
    instantaneous, a person's trailing foot stays down to toe-off (~10 % of the gait cycle), its
    knee not yet swinging (results/track/aa9b721/diagnosis/support.txt). At 0.1 s with the refinement's
    ground term (results/track/preswing-000bc18/ground): occlusion criterion on seeds 0-3 (seed 2 24 -> 52 %).
    The tracker sets it by likelihood (``pipeline.TRACKING_PRE_SWING_S``: keypoints 0.1, video 0)."""
    torso_coupling: float = 0.0
    """Spring (1/s^2) of the torso heading (DOF torso_up) towards the walker's plane heading
    (``WalkerState.heading`` of the state stepped from) in its (3.17) row (0: the row as
    given, Table 3.1's k 0: the torso may turn without bound against the plane the walker
    steps in). Not in the thesis; physics: a walker walks where it faces, its pelvis and
    torso turn with its steps. Without it the torso yaw drifts within a stance (it moves the
    hips by half the hip width times its sine with the stance foot pinned, standing in for
    the walker's phase) and the next heel strike snaps the plane to it. The tracker sets it
    (``tracking_calibration.TRACKING_TORSO_COUPLING``)."""

    step_turn: float = 0.0
    """Gain of the heading turn set by each new step's placement (``step_turn.strike_heading``; 0: none)."""

    def __init__(self, walker, fps: float, substeps: int, torque_map: np.ndarray | None = None,
                 dims: BodyDimensions | None = None, fixed_controls: Sequence[float] | None = None,
                 dof_rows: dict[str, dofs3d.DofParams] | None = None, compile_c: bool = True):
        self.walker = walker
        self.fps = float(fps)
        self.dt = 1.0 / self.fps
        self.stepper = WalkerStepper(walker, fps, substeps, torque_map=torque_map, compile_c=compile_c)
        self.dims = dims if dims is not None else BodyDimensions.for_leg_length(walker.params.leg_length)
        self.slope = float(walker.params.slope)
        self.fixed_controls = None if fixed_controls is None else np.asarray(fixed_controls, dtype=float)
        self.rows = dict(dofs3d.TABLE_3_1, **(dof_rows or {}))
        self.free = np.array([name not in self.walker_dofs for name in DOF_NAMES])
        self.fall_height = 0.5 * float(walker.params.leg_length)

    # -- subclass hooks ------------------------------------------------------------------------
    def sample_controls(self, state: WalkerState, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict]:
        """(controls (N, np), extra torques (N, n_w), updated extra) for this frame."""
        raise NotImplementedError

    def strike_controls(self, extra: dict, particles: np.ndarray, x_minus: np.ndarray, p: np.ndarray,
                        rng: np.random.Generator) -> np.ndarray:
        """Controls of the heel strikes of ``particles`` (may record draws in ``extra``)."""
        raise NotImplementedError

    def after_strikes(self, extra: dict, struck: np.ndarray, state: WalkerState, shift: np.ndarray,
                      stride_time: np.ndarray, rng: np.random.Generator) -> dict:
        """Per-stride statistics after the heel strikes flagged in ``struck`` (N,)."""
        return extra

    # -- one frame -------------------------------------------------------------------------------
    def step(self, state: WalkerState, rng: np.random.Generator) -> WalkerState:
        """Sample every particle's state one frame (1/fps s) later."""
        alive = np.nonzero(~state.fallen)[0]
        if self.fixed_controls is None:
            p, w, extra = self.sample_controls(state, rng)
            extra = {k: v.copy() for k, v in extra.items()}
            hook = lambda idx, xm, pp: self.strike_controls(extra, alive[idx], xm, pp, rng)  # noqa: E731
        else:
            p = np.tile(self.fixed_controls, (state.n, 1))
            w, extra, hook = np.zeros((state.n, self.stepper.n_w)), state.extra, None
        duration = np.full(alive.size, self.dt)
        if self.phase_sd > 0 and alive.size:
            duration *= 1.0 + np.clip(self.phase_sd * rng.standard_normal(alive.size), -0.9, 2.0)
        with np.errstate(over="ignore", invalid="ignore"):
            res = self.stepper.advance(state.x[alive], p[alive], state.active[alive], w[alive], strike_controls=hook,
                                       duration=duration)
        x, active = state.x.copy(), state.active.copy()
        strikes, shift, strike_time = np.zeros(state.n, int), np.zeros(state.n), np.zeros(state.n)
        x[alive], active[alive], strikes[alive], shift[alive], strike_time[alive] = (
            res.x, res.active, res.strikes, res.shift, res.strike_time * (self.dt / duration))  # world time
        with np.errstate(invalid="ignore"):
            fell = ~np.all(np.isfinite(x), axis=1) | ~(self.stepper.hip_height(x) >= self.fall_height)
        fell &= ~state.fallen
        x[fell], active[fell], strikes[fell], shift[fell] = state.x[fell], state.active[fell], 0, 0.0
        x[fell, self.stepper.n_q:] = 0.0
        fallen = state.fallen | fell
        axes_old = plane_axes(state.heading, self.slope)
        forward_old = axes_old[:, :, 0]
        origin = state.origin + shift[:, None] * forward_old
        origin = origin + self.foot_spacing(state, strikes % 2 == 1)[:, None] * axes_old[:, :, 1]
        struck = strikes > 0
        stance_left = np.where(strikes % 2 == 1, ~state.stance_left, state.stance_left)
        strike_angle = np.where(struck, x[:, self.foot_index], state.strike_angle)
        since = np.where(struck, self.dt - strike_time, state.stride_time + self.dt)
        stride_time = state.stride_time + np.where(struck, strike_time, 0.0)
        if self.fixed_controls is None:
            extra = self.after_strikes(extra, struck, state, shift, stride_time, rng)
        psi = self._sample_dofs(state, x, stance_left, since, rng)
        psi[fallen] = state.psi[fallen]
        drift = np.zeros((state.n, 2))
        placed = struck & ~fallen  # the new stance foot is placed (with noise) at its strike only
        if self.origin_sd > 0 and placed.any():
            drift[placed] = self.origin_sd * rng.standard_normal((int(np.sum(placed)), 2))
        up = strike_heading(psi[:, DOF["torso_up"]], drift, shift, axes_old, self.step_turn)
        heading = np.where(struck, up, state.heading)
        forward_new = plane_axes(heading, self.slope)[:, :, 0]
        origin = origin + self.stepper.contact_x(x)[:, None] * (forward_old - forward_new)
        psi_prev = np.where(fallen[:, None], state.psi_prev, state.psi)
        origin = origin + np.pad(drift, ((0, 0), (0, 1)))  # the placement (0 where not placed)
        angle_drift = np.zeros((state.n, self.stepper.n_q))
        if self.angle_sd > 0:
            x = self._diffuse_angles(x, active, fallen, angle_drift, rng)
            psi[:, ~self.free] = self.walker_dof_values(x, stance_left)[:, ~self.free]
        placement = np.where(placed[:, None], drift, state.placement)
        return WalkerState(x, active, stance_left, origin, heading, strike_angle, psi, psi_prev, since, fallen, extra,
                           drift, angle_drift, placement)

    def foot_spacing(self, state: WalkerState, swapped: np.ndarray) -> np.ndarray:
        """(N,) lateral offset (m, along the plane's left axis) of the swing heel from the
        stance heel in ``state``, for the particles flagged in ``swapped`` (0 elsewhere).

        The 2D walker's feet share one line; the 3D body's feet are a hip width apart. At a
        heel strike the legs swap, and the new stance foot is put where the swing foot was:
        the stance origin moves by this offset sideways (with the walker's step forward), so
        the body does not jump sideways by a hip width at every step (a jump along the
        viewing ray of a side camera). It uses the state before the frame (its DOFs are the
        particle's history, fixed in the Metropolis moves of ``moves.WalkerMoves``)."""
        out = np.zeros(state.n)
        rows = np.nonzero(swapped)[0]
        if rows.size:
            sub = state.take(rows)
            joints = self.joints(sub)
            left, right = joints[:, JOINT_NAMES.index("l_heel")], joints[:, JOINT_NAMES.index("r_heel")]
            swing_minus_stance = np.where(sub.stance_left[:, None], right - left, left - right)
            out[rows] = np.einsum("nk,nk->n", swing_minus_stance, plane_axes(sub.heading, self.slope)[:, :, 1])
        return out

    def _diffuse_angles(self, x: np.ndarray, active: np.ndarray, fallen: np.ndarray, angle_drift: np.ndarray,
                        rng: np.random.Generator, tries: int = 50) -> np.ndarray:
        """x with ``angle_sd`` Gaussian displacements of the upright walkers' angles, written
        into ``angle_drift`` (N, n_q): the Gaussian truncated to states the walker can reach
        (``WalkerStepper.past_strike`` False), drawn by rejection (a draw left past the strike
        after ``tries`` keeps the walker's own angles)."""
        nq = self.stepper.n_q
        todo = np.nonzero(~fallen)[0]
        out = x.copy()
        for _ in range(tries):
            if not todo.size:
                break
            draw = self.angle_sd * rng.standard_normal((todo.size, nq))
            trial = x[todo].copy()
            trial[:, :nq] += draw
            bad = self.stepper.past_strike(trial, active[todo])
            good = todo[~bad]
            out[good], angle_drift[good] = trial[~bad], draw[~bad]
            todo = todo[bad]
        return out

    def _sample_dofs(self, state: WalkerState, x: np.ndarray, stance_left: np.ndarray, since: np.ndarray,
                     rng: np.random.Generator) -> np.ndarray:
        arrays = self.couple_torso(self.dof_arrays(x, stance_left, since), state.heading)
        psi = dofs3d.second_order_step(state.psi, state.psi_prev, self.dt, rng=rng, **arrays)
        psi[:, ~self.free] = self.walker_dof_values(x, stance_left)[:, ~self.free]
        return psi

    def dof_arrays(self, x: np.ndarray, stance_left: np.ndarray,
                   since: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """(N, 13) Table 3.1 parameters per particle: the knee rows follow each leg's role,
        the swing knee's rest is 5 psi_hip (stance minus swing thigh angle); both knees take
        the stance row while ``since`` (N,) s since the heel strike < ``pre_swing_s``."""
        n = x.shape[0]
        pre = np.zeros(n, bool) if since is None or not self.pre_swing_s > 0 else np.asarray(since) < self.pre_swing_s
        names = {"torso_side": "torso_side", "torso_front": "torso_front", "torso_up": "torso_up"}
        rows = [self.rows[names.get(d, d[2:])] if d not in ("l_knee", "r_knee") else None for d in DOF_NAMES]
        out = {}
        stance, swing = self.rows["stance_knee"], self.rows["swing_knee"]
        psi_hip = x[:, self.leg_indices[0]] - x[:, self.leg_indices[1]]
        for key in ("alpha", "k", "rest", "sigma", "lower", "upper"):
            value = lambda r: r.alpha_at(self.dt) if key == "alpha" else getattr(r, key)  # noqa: E731
            column = np.array([value(r) if r is not None else np.nan for r in rows])
            table = np.tile(column, (n, 1))
            for j, left in ((DOF["l_knee"], True), (DOF["r_knee"], False)):
                is_stance = (stance_left == left) | pre
                swing_value = (dofs3d.SWING_KNEE_REST_GAIN * psi_hip) if key == "rest" else value(swing)
                table[:, j] = np.where(is_stance, value(stance), swing_value)
            out[key] = table
        return out

    def couple_torso(self, arrays: dict[str, np.ndarray], heading: np.ndarray) -> dict[str, np.ndarray]:
        """``arrays`` (``dof_arrays``) with the torso_up row's spring ``torso_coupling`` (1/s^2)
        and rest ``heading`` (N,) rad, the plane heading of the state stepped from (unchanged
        when ``torso_coupling`` is 0)."""
        if not self.torso_coupling > 0:
            return arrays
        out = dict(arrays)
        up = DOF["torso_up"]
        out["k"], out["rest"] = arrays["k"].copy(), arrays["rest"].copy()
        out["k"][:, up] = self.torso_coupling
        out["rest"][:, up] = heading
        return out

    def walker_dof_values(self, x: np.ndarray, stance_left: np.ndarray) -> np.ndarray:
        """(N, 13) the DOFs the walker sets (others NaN); none for the AW."""
        return np.full((x.shape[0], len(DOF_NAMES)), np.nan)

    # -- pose ---------------------------------------------------------------------------------
    def leg_angles(self, x: np.ndarray, stance_left: np.ndarray) -> np.ndarray:
        """(N, 2) [left, right] thigh sagittal angles from the walker (rad)."""
        a, b = x[:, self.leg_indices[0]], x[:, self.leg_indices[1]]
        return np.stack([np.where(stance_left, a, b), np.where(stance_left, b, a)], axis=1)

    def pose(self, state: WalkerState) -> Pose3D:
        psi = state.psi
        pair = lambda a, b: psi[:, [DOF[a], DOF[b]]]  # noqa: E731
        legs, knee = self.leg_angles(state.x, state.stance_left) + self.thigh_offset, pair("l_knee", "r_knee")
        if self.leg_line:  # the thigh leads the hip-ankle line by the knee's flexion
            legs = legs + np.arctan2(self.dims.shank * np.sin(knee), self.dims.thigh + self.dims.shank * np.cos(knee))
        return Pose3D(heading=state.heading, torso_yaw=psi[:, DOF["torso_up"]] - state.heading,
                      torso_side=psi[:, DOF["torso_side"]], torso_front=psi[:, DOF["torso_front"]], leg_angle=legs,
                      hip_front=pair("l_hip_front", "r_hip_front"), hip_up=pair("l_hip_up", "r_hip_up"),
                      knee=knee, ankle_side=pair("l_ankle_side", "r_ankle_side"),
                      ankle_front=pair("l_ankle_front", "r_ankle_front"))

    def contact(self, state: WalkerState) -> np.ndarray:
        """(N, 3) world position (m) of each particle's stance-foot ground contact."""
        forward = plane_axes(state.heading, self.slope)[:, :, 0]
        return state.origin + self.stepper.contact_x(state.x)[:, None] * forward

    def joints(self, state: WalkerState) -> np.ndarray:
        """World joint positions (N, len(joint_names), 3) in m."""
        along = self.walker.foot_radius * (state.strike_angle - state.x[:, self.foot_index])
        return joints_on_contact(self.pose(state), self.dims, state.stance_left, self.contact(state), along,
                                 self.slope)

    # -- initial sets ---------------------------------------------------------------------------
    def state_from_walker(self, x: np.ndarray, heading: np.ndarray, position: np.ndarray, stance_left: np.ndarray,
                          extra: dict[str, np.ndarray], strike_angle: np.ndarray | None = None,
                          psi: np.ndarray | None = None) -> WalkerState:
        """Particles with walker states ``x`` (N, nx), headings (N,) rad (plane and torso yaw),
        the pelvis's ground point at ``position`` (N, 2) m (world x, y), the 3D DOFs at their
        Table 3.1 rest values (knees at most ``INITIAL_KNEE_MAX``: the swing knee's rest
        5 psi_hip is a spring target, up to pi) unless ``psi`` (N, 13) is given (then its
        torso_up is replaced by heading)."""
        n = x.shape[0]
        x = np.asarray(x, dtype=float)
        active = np.zeros((n, self.stepper.n_limits))
        if self.stepper.n_limits:
            x, active = self.stepper.settle(x, np.tile(self._nominal_p(), (n, 1)), active,
                                            np.zeros((n, self.stepper.n_w)))
        stance_left = np.asarray(stance_left, dtype=bool)
        if psi is None:
            arrays = self.dof_arrays(x, stance_left)
            psi = np.clip(np.nan_to_num(arrays["rest"]), arrays["lower"], arrays["upper"])
            knees = [DOF["l_knee"], DOF["r_knee"]]
            psi[:, knees] = np.minimum(psi[:, knees], INITIAL_KNEE_MAX)
        psi = np.array(psi, dtype=float)
        psi[:, DOF["torso_up"]] = heading
        psi[:, ~self.free] = self.walker_dof_values(x, stance_left)[:, ~self.free]
        angle = x[:, self.foot_index] if strike_angle is None else strike_angle
        heading = np.broadcast_to(np.asarray(heading, float), (n,)).copy()
        state = WalkerState(x, active, stance_left, np.zeros((n, 3)), heading, np.asarray(angle, float), psi,
                            psi.copy(), np.zeros(n), np.zeros(n, dtype=bool), extra)
        pelvis = self.joints(state)[:, JOINT_NAMES.index("pelvis")]
        origin = np.zeros((n, 3))
        origin[:, :2] = np.asarray(position, float) - pelvis[:, :2]
        return dataclasses.replace(state, origin=origin)

    def initial(self, n: int, rng: np.random.Generator, **options) -> WalkerState:
        """N particles (see the subclasses)."""
        raise NotImplementedError

    def reference_gait(self, speed_kmh: float, step_length: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(post-impact state (nx,), controls (np,), period s) of the gait ``initial`` uses."""
        raise NotImplementedError

    def initial_from_pose(self, joints: np.ndarray, names, n: int, rng: np.random.Generator,
                          speed_kmh: float = 5.0, step_length: float = 0.7, **spread) -> WalkerState:
        """N particles matching a 3D pose (joints (J, 3) m with ``names``, z up): heading
        from the hip line, pelvis ground point, stance leg = the leg with the lower ankle,
        the phase of the reference gait whose leg angles best match the pose's thighs less
        ``thigh_offset`` (hip-ankle lines with ``leg_line``; searched
        on its step every 1/(fps substeps) s), the pose's torso lean and knee flexion where
        the walker does not set them; ``spread`` as ``initial``'s *_sd keywords."""
        fit = fit_walker_pose(np.asarray(joints, float), list(names), self.slope)
        lines = (fit.stance_line, fit.swing_line) if self.leg_line else (fit.stance_angle, fit.swing_angle)
        angles = tuple(a - self.thigh_offset for a in lines)
        phase = self._best_phase(*angles, speed_kmh, step_length)
        state = self.initial(n, rng, position=fit.position, heading=fit.heading, speed_kmh=speed_kmh,
                             step_length=step_length, phase=phase, stance_left=fit.stance_left, **spread)
        psi = state.psi.copy()
        psi[:, DOF["torso_side"]] = fit.torso_lean
        psi[:, [DOF["l_knee"], DOF["r_knee"]]] = fit.knees
        return self.state_from_walker(state.x, psi[:, DOF["torso_up"]], np.tile(fit.position, (n, 1)),
                                      state.stance_left, state.extra, state.strike_angle, psi=psi)

    def _best_phase(self, stance: float, swing: float, speed_kmh: float, step_length: float) -> float:
        x0, p, period = self.reference_gait(speed_kmh, step_length)
        nw = np.zeros((1, self.stepper.n_w))
        x, active = self.stepper.settle(x0[None], p[None], np.zeros((1, self.stepper.n_limits)), nw)
        h = self.dt / self.stepper.substeps
        best, best_err, time = 0.0, np.inf, 0.0
        i, j = self.leg_indices
        while time < period:
            err = (x[0, i] - stance) ** 2 + (x[0, j] - swing) ** 2
            if err < best_err:
                best, best_err = time / period, err
            r = self.stepper.advance(x, p[None], active, nw, duration=h)
            if r.strikes[0]:
                break
            x, active, time = r.x, r.active, time + h
        return best

    def _nominal_p(self) -> np.ndarray:
        return self.fixed_controls if self.fixed_controls is not None else np.zeros(self.stepper.n_p)
