"""The synthetic round trip of ``tests/smooth/test_smooth_roundtrip.py`` with each last-stage
polish side by side (issue 12 item 1): ``python -m bench.smooth_polish_roundtrip none exact``.

The case as the test builds it: one cycle (39 frames at 30 Hz) of the DeepMimic walk in a world
tilted by 3 deg about x, 1.5 cm of Gaussian noise per coordinate (seed 0), frames 5, 11 and 17
dropped, the left foot missing over frames 8-13; smoothed at 30 Hz, one thread. Prints per
polish mode: status and reason, iterations, wall and CPU s, the joints' mean error against the
clean cycle and the input's (mm), and the ground normal's angle (deg), its offset at the
pelvis's ground point (cm) and the gravity direction's angle (deg) against the tilted truth.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth.smoother import SmoothOptions, smooth_motion
from problems.smooth.stage import POLISHES

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a) / np.linalg.norm(a), np.asarray(b) / np.linalg.norm(b)
    return math.degrees(math.acos(float(np.clip(a @ b, -1, 1))))


def case() -> tuple[Motion, np.ndarray, np.ndarray, np.ndarray]:
    """(the corrupted motion, its clean positions (T, J, 3) m, the noisy ones, the true ground normal)."""
    m = read_motion(DATA / "deepmimic_walk.h5")
    R = Rotation.from_rotvec([math.radians(3.0), 0.0, 0.0]).as_matrix()
    clean = m.positions[:39] @ R.T
    noisy = clean + np.random.default_rng(0).normal(0.0, 0.015, clean.shape)
    noisy[[5, 11, 17]] = np.nan
    for name in ("l_ankle", "l_heel", "l_toe", "l_mtp"):
        noisy[8:14, m.names.index(name)] = np.nan
    return Motion(m.fps, m.up, "synthetic", m.names, noisy, subject=m.subject), clean, noisy, R @ np.array([0, 0, 1.0])


def main(argv: Sequence[str] | None = None) -> int:
    modes = list(sys.argv[1:] if argv is None else argv) or ["none", "exact"]
    if any(mode not in (*POLISHES, "none") for mode in modes):
        print(f"error: polish modes are none or {', '.join(POLISHES)}, got {' '.join(modes)}", file=sys.stderr)
        return 2
    motion, clean, noisy, normal = case()
    pelvis = clean[:, motion.names.index("pelvis")]
    foot = pelvis - np.outer(pelvis @ normal, normal)
    for mode in modes:
        wall, cpu = time.perf_counter(), time.process_time()
        r = smooth_motion(motion, SmoothOptions(rate_hz=30.0, threads=1, polish=None if mode == "none" else mode),
                          progress=print)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        cols = [r.joint_names.index(n) for n in motion.names]
        err = np.nanmean(np.linalg.norm(r.joints[:, cols] - clean, axis=2))
        err_in = np.nanmean(np.linalg.norm(noisy - clean, axis=2))
        offset = np.abs(foot @ r.ground_normal - r.ground_offset).max()
        print(f"polish {mode}: {r.status} {r.reason!r}; {r.iterations} iterations; wall {wall:.1f} s CPU {cpu:.1f} s; "
              f"joints {1000 * err:.1f} mm vs input {1000 * err_in:.1f} ({err / err_in:.2f}); ground "
              f"{_angle_deg(r.ground_normal, normal):.2f} deg / {100 * offset:.2f} cm, gravity "
              f"{_angle_deg(-np.asarray(r.gravity_direction), normal):.2f} deg", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
