"""The tracker's calibration of the motion priors (not the thesis's Table 3.1): the DOF rows
that replace Table 3.1's when tracking (the heading DOF, the out-of-plane DOFs), the walkers'
stance placement, angle diffusion and time warp, and the AW walker's thigh offset / stance-knee
rest and torso coupling by likelihood. ``pipeline.make_prior`` applies them; each docstring
carries the measurement that chose the value (angles rad, accelerations rad/s^2, lengths m).
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

TRACKING_HEADING_ROW = (0.75, 0.0, 0.0, 30.0)
"""(alpha, k, rest, sigma rad/s^2) of the heading DOF (torso_up) when tracking: Table 3.1's
sigma of 300 rad/s^2 with k = 0 spreads an unobserved heading uniformly within ~1 s, so the
tracker uses 30 rad/s^2 (sd ~0.4 rad after 1 s, track-priors' value)."""


_E = 0.125 * 3.141592653589793
TRACKING_ROWS: Mapping[str, tuple[float, ...]] = MappingProxyType({
    "hip_front": (0.5, 50.0, 0.0, 4.0, -_E, _E), "hip_up": (0.5, 50.0, 0.0, 4.0, -_E, _E),
    "ankle_front": (0.5, 50.0, 0.0, 4.0, -_E, _E), "torso_front": (0.5, 50.0, 0.0, 4.0)})
"""Rows (name -> ``DofParams``: alpha, k, rest, sigma rad/s^2, limits rad) replacing Table
3.1's when tracking: out-of-plane DOFs (hip abduction/rotation, ankle inversion, torso roll)
sigma 4 not 25-50, k 50, alpha 0.5: a side view barely sees them, and Table 3.1's let them
wander over +-pi/8, feet and head 10-15 cm along the ray (walk, kinematic, rel 103 / 86 -> 66 /
57 mm). The AW stance knee's rest is set by likelihood (``TRACKING_LEG_FIX``)."""


TRACKING_ORIGIN_SD = 0.05
"""sd (m) of each walker's horizontal stance placement, drawn at each heel strike (``WalkerPrior.origin_sd``;
moved over the stance by ``moves.PlacementMoves``); it replaced a per-frame origin walk (0.02 m) under which
the stance foot slid (walk MAP sole 0.65 m/s, truth 0.011). 100 frames, 100 particles, abs / rel mm at
0.05 / 0.1 m: walk 98 / 58, 87 / 76; turning 256 / 71, 145 / 79; OpenSim 195 / 135, 235 / 113."""


TRACKING_ANGLE_SD = 0.01
"""sd (rad) per 30-Hz frame of the AW walker's angle diffusion when tracking
(``WalkerPrior.angle_sd``; x 30 / fps; moved in ``moves.WalkerMoves``). 300 particles, abs /
rel mm at 0.01 / 0.005 rad (results/track/04b9567, 442d6bf_angle_sd_0.005): walk lost / 212 /
106; OpenSim 175 / 106, 201 / 130; turning 162 / 92, 195 / 65: 0.01 (the loss: phase noise)."""


TRACKING_PHASE_SD = 0.2
"""sd of each walker's per-frame time warp when tracking (``WalkerPrior.phase_sd``). Why the
walk was lost at 3.0 s (seed 0): its MAP's heel strikes drifted early (frames 50, 61, 68 vs
the truth's 53, 72, 91), then no walker's swing reached its strike and all fell on one frame
(ESS 150-300 of 300 to the end): the phase moved only through the controls and the angle
diffusion. 100 frames, 300 p, seeds 0 / 1 / 2, abs / rel mm, 0 -> 0.2: walk 251 / 154 (lost) ->
69 / 57, 124 / 59 -> 73 / 54, 93 / 62 -> 89 / 59; turning 142 / 68 -> 156 / 67, 150 / 57 -> 96 / 58,
152 / 91 -> 120 / 57. Whole clips: results/track/fdf42d7."""


TRACKING_LEG_LINE = False
"""AW tracker's leg angle = the hip-ankle line (``WalkerPrior.leg_line``, measured there): not used."""
TRACKING_LEG_FIX: Mapping[str, tuple[float, float]] = MappingProxyType({"video": (0.17, 0.15), "keypoints": (0.0, 0.0)})
"""(thigh offset rad: ``WalkerPrior.thigh_offset``, stance-knee rest rad) of the AW tracker by
likelihood: a tracking-prior calibration, not Table 3.1 (rest 0): a person's thighs sit ~10 deg
forward of a straight walker's legs. Keypoints (300 p, 100 frames, abs / rel mm, off -> on, s0 /
s1): walk 69 / 57 -> 54 / 51, 73 / 54 -> 65 / 52; turning 156 / 67 -> 80 / 56, 96 / 58 -> 97 / 50;
OpenSim 126 / 75 -> 168 / 107, 122 / 53 -> 184 / 108 (leg phase lost mid-clip): off. Video (track-
video, 100 p, 60 frames, on / off): walk 169 / 68 vs 371 / 209, turning 214 / 73 vs 657 / 189: on."""


TRACKING_TORSO_COUPLING: Mapping[str, float] = MappingProxyType({"video": 1000.0, "keypoints": 0.0})
"""Spring (1/s^2) of each walker's torso heading towards its plane heading when tracking, by
likelihood (``WalkerPrior.torso_coupling``). Video: ``python -m problems.track.heading_check
--torso-coupling 1000`` (AW, 100 particles, 1 s): pelvis-relative error lower on 5 of 6 runs,
MAP heading error 30-82 -> 9-18 deg. Keypoints 0 (AW, 300 particles, abs / rel mm, K 0 ->
1000): walk s0 lost -> lost, s1 149 / 59 -> 112 / 59; turning s0 162 / 92 -> lost, s1 145 / 56
-> 681 / 133: the hips show the pelvis's yaw, turning within a stance (the plane at strikes)."""
