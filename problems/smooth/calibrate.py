"""``python -m problems.smooth.calibrate``: the deviations of the smoothing energy estimated
on ONE training clip (issue 12: weights calibrated on a training clip, not on the test
clips), printed as the values :data:`problems.smooth.weights.CALIBRATED` holds.

Why. At the truth, Table 6.1's deviations make the energy's torque-smoothness term huge
(clean first walk cycle, 30 Hz: 7.4e7, of which 95 % ankle pronation and 4 % shoulders at
sigma_dtau 0.001 N m/kg per frame) and the tangential-speed term 1.4e4, against a data
term of 1.3e3: the optimum is then far from the truth, the solver flattens torques by
distorting poses, and the result is rougher than a 6 Hz filter. Each deviation is set
here to its maximum-likelihood value under the energy's own Gaussian form, on the
training clip's truth:

* sigma_dtau per joint (``SIGMA_DTAU_BY_JOINT``'s keys; a ball joint's components share
  one): RMS of the per-frame differences of tau / m at the truth (N m/kg per frame);
* sigma_pdot: sqrt(sum shat |v_t|^2 / (2 sum shat)) over the sole points (m/s);
* sigma_e: RMS per coordinate of the training input's noise (m).

The smoother takes sigma_e, sigma_pdot and the mean of the two ankle pronations'
sigma_dtau (``CALIBRATED_SIGMA_E``, ``CALIBRATED_SIGMA_PDOT``, ``CALIBRATED_SIGMA_DTAU_PRON``
of :mod:`problems.smooth.smoother`, which says why those) and the left/right means of the
shoulders' and elbows' (:data:`problems.smooth.weights.CALIBRATED_SIGMA_DTAU_ARMS`, which
says why not the others); the other torques keep Table 6.1's.

The training clip: the first cycle (39 frames, 30 Hz) of the clean DeepMimic walk and its
round-trip corruption (1.5 cm white noise, seed 0; ``tests/smooth/test_smooth_roundtrip.py``).
Its truth is the first 1.27 s of the clean clip behind the corpus clips
``deepmimic_walk-global`` / ``-relative``, so those two are not independent of the
calibration; the other six corpus clips are. The truth's poses: the kinematic fit of the
clean cycle at 12 Hz; forces by the distributed contact model at the true ground.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import casadi as ca
import numpy as np

from problems.common.cli import Parser
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion_file import read_motion
from problems.smooth.energy import build_energy
from problems.smooth.smoother import FEET
from problems.smooth.weights import SIGMA_DTAU_BY_JOINT, TABLE_RATE_HZ, Weights

DATA = Path(__file__).resolve().parents[2] / "tests" / "data"
TRAINING_CLIP = "deepmimic_walk"
TRAINING_FRAMES = 39
TRAINING_NOISE_M = 0.015
TRUTH_SMOOTHING_HZ = 12.0


def calibrate() -> dict[str, object]:
    """The maximum-likelihood deviations on the training clip (module docstring):
    {"sigma_dtau": {joint: N m/kg}, "sigma_pdot": m/s, "sigma_e": m}."""
    m = read_motion(DATA / f"{TRAINING_CLIP}.h5")
    if abs(m.fps - TABLE_RATE_HZ) > 1e-9:
        raise ValueError(f"the training clip must be at {TABLE_RATE_HZ:g} Hz, got {m.fps:g}")
    clean = m.__class__(m.fps, m.up, m.source, m.names, np.array(m.positions[:TRAINING_FRAMES]),
                        subject=m.subject, reference_ground=m.reference_ground)
    noise = np.random.default_rng(0).normal(0.0, TRAINING_NOISE_M, clean.positions.shape)
    fit = fit_motion(clean, smoothness=1.0 / (2 * math.pi * TRUTH_SMOOTHING_HZ))
    body, q, T = fit.body, fit.q, TRAINING_FRAMES
    fns = build_energy(body, clean.names, clean.up, clean.fps, Weights(), contact_segments=FEET)
    normal, offset = clean.reference_ground
    theta = np.array([0.0, 0.0, float(offset), 0.0, 0.0, 0.0, 0.0, 0.0])
    if not np.allclose(normal, clean.up):
        raise ValueError("the training clip's ground must be level")
    Q = ca.DM(q.T)
    out = fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta)
    tau = np.asarray(out[2]).T / body.total_mass                           # (T-2, 23) N m/kg
    diff = np.diff(tau, axis=0)
    names = body.joint_torque_names
    sigma_dtau = {}
    for joint in SIGMA_DTAU_BY_JOINT:
        cols = [i for i, n in enumerate(names) if n == joint or n.rsplit("_", 1)[0] == joint]
        sigma_dtau[joint] = float(np.sqrt(np.mean(diff[:, cols] ** 2)))
    slide_sq, weight = _slide_moments(fns, Q, theta, T)
    return {"sigma_dtau": sigma_dtau, "sigma_pdot": float(np.sqrt(slide_sq / (2 * weight))),
            "sigma_e": float(np.sqrt(np.mean(noise**2)))}


def _slide_moments(fns, Q, theta, T: int) -> tuple[float, float]:
    """(sum shat |v_t|^2, sum shat) over the sole points and frames 0..T-2, both from the
    slide term (6.13)-(6.14), which is sum shat |v_t|^2 / (2 sigma_pdot^2): once on the
    poses, once on each frame paired with itself moved 1 m/s along the (level) ground, so
    that every point has |v_t| = 1 m/s and the same shat."""
    sigma = Weights().sigma_pdot
    slide = np.asarray(fns.pair.map(T - 1)(Q[:, :-1], Q[:, 1:], theta)).ravel()
    shift = ca.DM.zeros(Q.shape[0], 1)
    shift[0] = fns.dt
    still = np.asarray(fns.pair.map(T - 1)(Q[:, :-1], Q[:, :-1] + ca.repmat(shift, 1, T - 1), theta)).ravel()
    return float(slide.sum()) * 2 * sigma**2, float(still.sum()) * 2 * sigma**2


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m problems.smooth.calibrate", description=__doc__.splitlines()[0])
    p.parse_args(argv)
    values = calibrate()
    print(f"training clip: first {TRAINING_FRAMES} frames of {TRAINING_CLIP} (truth: kinematic fit at "
          f"{TRUTH_SMOOTHING_HZ:g} Hz; noise {100 * TRAINING_NOISE_M:g} cm, seed 0); values at {TABLE_RATE_HZ:g} Hz")
    print("sigma_dtau (N m/kg per frame): " + ", ".join(f"{k} {v:.4g}" for k, v in values["sigma_dtau"].items()))
    print(f"sigma_pdot {values['sigma_pdot']:.4g} m/s, sigma_e {values['sigma_e']:.4g} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
