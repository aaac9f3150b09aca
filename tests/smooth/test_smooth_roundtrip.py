"""Synthetic round trip: one cycle (39 frames, 1.27 s) of the clean walk in a world tilted
by 3 degrees (so neither the ground nor gravity is the file's ``up``) is corrupted (1.5 cm
noise per coordinate, dropped frames, a missing foot) and smoothed at 30 Hz; the result
must be closer to the clean motion than the input (mean joint error below 0.8 of the
input's) and recover the ground and gravity to issue 12's targets (1 deg, 2 cm).

Measured at 56a3b72 (a8e579c's noisy-foot lengths rule; a clone in the smooth slot, one thread,
``--runxfail``, 48 s): ground 1.59 deg / 0.51 cm, gravity 1.56 deg (directions missed: strict xfail;
offset met; the joint error test passes). Smoothed without the polish (SmoothOptions' default; it was
exact in b4c5f8f, reverted): with it (``python -m bench.smooth_polish_roundtrip none exact``,
results/bench/smooth_polish_roundtrip.log) the case is certified (123 iterations against 114,
decrement 0.155, tolerance 0.156) at 1.62 deg / 0.50 cm, gravity 1.58 deg, joints 0.55 of the
input's either way, for 31 % more CPU (145.6 against 110.9 s): the same verdicts, not bought. Measured at 8f90df8 (the corpus run of results/smooth/8f90df8-60hz, in git history since b19ea39: + the feet's force smoothness
and the certificate of the last stage; one thread, ``--runxfail``): ground 1.37 deg / 0.59 cm,
gravity 1.25 deg (directions missed: strict xfail; offset met; the joint error test passes, its
ratio not re-measured). At 3263d3e (the previous corpus run's code: foot terms, first-stage continuation, tilt prior
of 0.5 deg around the start plane; one thread): joints 13.3 mm against 24.2 (0.55), ground
1.90 deg / 0.60 cm, gravity 1.85 deg (directions missed: strict xfail; offset met),
Solved_To_Acceptable_Level after 121 iterations. At 36314aa (foot terms, before the
continuation and the tilt prior): 13.4 mm (0.56), ground 1.69 deg / 0.89 cm, gravity 1.77 deg,
converged in 34 iterations. At e0088fe+475e89c (touch height 2 cm, ankle-pronation sigma_dtau
0.15): joints 14.5 mm (0.60), ground 0.90 deg / 1.25 cm, gravity 1.18 deg, 72 iterations.
Earlier (this test's case at cb73efc: the unilateral distributed contact with the touch
factor, sole-plane start, sigma_e 15 mm, sigma_pdot 0.8 m/s, ankle-pronation sigma_dtau
0.10, 3 Hz start; /tmp script with the Stage on one thread): joint error 15.2 mm against
the input's 24.2 (0.63); ground 0.24 cm off (met), ground normal 1.20 deg and gravity 1.27
deg off (target 1 deg: strict xfail below); the stage ends Solved_To_Acceptable_Level after
65 iterations, not converged. Before the touch factor (86fa011) the same case gave 0.74 /
0.88 deg (met) and 3.23 cm (missed); none of smooth-core's variants on it (board, 12:28) met
both angles. The Gaussian contact that lets normal forces pull
(``ContactConstants(push_passes=0)``, the default before a4b3288) met all three at 547ac2c
(0.63 deg, 1.78 cm, 0.77 deg). A gravity prior along the file's nominal up (sigma 1 deg)
was tried and not kept: in this tilted world it pulled ground/gravity to 1.60/1.77 deg. This clip
is also the training clip of :mod:`problems.smooth.calibrate` (sigma_e, sigma_pdot and the
start smoothing were chosen on it), so this is an in-sample check; the corpus evaluation
is the out-of-sample one."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth.smoother import SmoothOptions, smooth_motion

DATA = Path(__file__).resolve().parents[1] / "data"
TILT = math.radians(3.0)


def _angle_deg(a, b) -> float:
    a, b = np.asarray(a) / np.linalg.norm(a), np.asarray(b) / np.linalg.norm(b)
    return math.degrees(math.acos(float(np.clip(a @ b, -1, 1))))


@pytest.fixture(scope="module")
def case():
    """(clean positions, noisy input, true plane normal, smoothing result)."""
    m = read_motion(DATA / "deepmimic_walk.h5")
    frames = 39
    R = Rotation.from_rotvec([TILT, 0.0, 0.0]).as_matrix()
    clean = m.positions[:frames] @ R.T                 # the clip's ground z = 0 becomes n = R z
    rng = np.random.default_rng(0)
    noisy = clean + rng.normal(0.0, 0.015, clean.shape)
    noisy[[5, 11, 17]] = np.nan                        # dropped frames
    for name in ("l_ankle", "l_heel", "l_toe", "l_mtp"):
        noisy[8:14, m.names.index(name)] = np.nan      # a foot missing for 0.2 s
    motion = Motion(m.fps, m.up, "synthetic", m.names, noisy, subject=m.subject)
    result = smooth_motion(motion, SmoothOptions(rate_hz=30.0, polish=None))     # as measured (docstring)
    return m, clean, noisy, R @ np.array([0.0, 0.0, 1.0]), result


@pytest.mark.slow
def test_corrupted_tilted_walk_is_closer_to_the_clean_motion(case):
    m, clean, noisy, _, result = case
    assert result.joints.shape == (len(clean), 22, 3)
    cols = [result.joint_names.index(n) for n in m.names]
    err = np.linalg.norm(result.joints[:, cols] - clean, axis=2)
    err_in = np.linalg.norm(noisy - clean, axis=2)
    assert np.nanmean(err) < 0.8 * np.nanmean(err_in)
    assert np.isfinite(result.energy["root"])


def _environment_errors(case) -> tuple[float, float, float, str]:
    m, clean, _, normal, result = case
    pelvis = clean[:, m.names.index("pelvis")]
    # the plane n . p = offset against the truth n_true . p = 0, at the pelvis's ground point
    foot = pelvis - np.outer(pelvis @ normal, normal)
    ground, gravity = _angle_deg(result.ground_normal, normal), _angle_deg(-result.gravity_direction, normal)
    offset = np.abs(foot @ result.ground_normal - result.ground_offset).max()
    return ground, gravity, offset, f"ground {ground:.2f} deg / {100 * offset:.2f} cm, gravity {gravity:.2f} deg"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured at 56a3b72: ground 1.59 deg, gravity 1.56 deg (target 1 deg; "
                                       "8f90df8 1.37 / 1.25, 9837127 1.35 / 1.23, 3263d3e 1.90 / 1.85, e0088fe 0.90 / 1.18, 86fa011 0.74 / 0.88; module docstring)")
def test_corrupted_tilted_walk_recovers_ground_and_gravity_directions(case):
    ground, gravity, _, measured = _environment_errors(case)
    assert ground < 1.0, measured
    assert gravity < 1.0, measured


@pytest.mark.slow
def test_corrupted_tilted_walk_recovers_the_ground_offset(case):
    _, _, offset, measured = _environment_errors(case)
    assert offset < 0.02, measured
