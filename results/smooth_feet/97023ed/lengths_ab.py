"""One corpus case (seed 0, whole clip, the evaluation's options at 60 Hz) smoothed with the
body lengths of problems.mocap.lengths as committed ('now', a8e579c's noisy-foot rule) or of
a23bf18's lengths.py ('a23bf18': the stature's ankle height on a noisy foot, rest frames in
the ankle-height band), read with git show. Measurement only (issue 12 item 5, smooth-feet
session 12: is the OpenSim walk's stance-peak change 15.8/17.6 -> 23.0/21.4 % the lengths'?).

usage: python results/smooth_feet/97023ed/lengths_ab.py now|a23bf18 CASE [CASE ...]
       python results/smooth_feet/97023ed/lengths_ab.py --foot CASE [CASE ...]
         (no solve: the foot keys of both rules on the noisy track and on its clean reference)
"""
import subprocess
import sys
import time
import types
from dataclasses import replace
from pathlib import Path

import numpy as np

from problems.mocap import kinematic_fit, lengths
from problems.smooth import case_solve
from problems.smooth.metrics import output_of_result, score

FOOT = ("foot", "ankle_height", "heel_height", "toe_height", "mtp_height")
KEYS = ("mpjpe_mm", "accel_mm", "skate_mm", "penetration_mm", "float_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct")


def rule_of(name: str):
    if name == "now":
        return lengths.estimate_lengths
    src = subprocess.run(["git", "show", f"{name}:problems/mocap/lengths.py"], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parents[3]).stdout
    module = types.ModuleType(f"lengths_{name}")
    exec(compile(src, f"lengths_{name}", "exec"), module.__dict__)
    return module.estimate_lengths


def main(rule: str, cases: list[str]) -> None:
    estimate = rule_of(rule)
    lengths.estimate_lengths = kinematic_fit.estimate_lengths = estimate  # body_for and fit_motion read these
    for case in cases:
        clip = case_solve.build_case(case)
        foot = estimate(clip.motion)
        t0, c0 = time.time(), time.process_time()
        result, head = case_solve.solve(clip, 60.0, 1)
        row = score(output_of_result(result, clip.motion), clip.motion, clip.root_relative)
        print(f"{rule} {case}: " + " ".join(f"{k} {1000 * foot[k]:.1f}" for k in FOOT if k in foot) + " mm")
        print(f"{rule} {head}")
        print(f"{rule} {case}: " + ", ".join(f"{k} {row[k]:.2f}" for k in KEYS if k in row)
              + f"; {time.time() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU", flush=True)


def foot(cases: list[str]) -> None:
    for case in cases:
        m = case_solve.build_case(case).motion
        clean = replace(m, positions=np.asarray(m.reference_positions), confidence=None)
        for rule in ("now", "a23bf18"):
            for label, motion in (("noisy", m), ("clean", clean)):
                keys = rule_of(rule)(motion)
                print(f"{rule} {case} {label}: " + " ".join(f"{k} {1000 * keys[k]:.1f}" if k in keys else f"{k} 0 (absent)"
                                                            for k in FOOT) + " mm", flush=True)


if __name__ == "__main__":
    foot(sys.argv[2:]) if sys.argv[1] == "--foot" else main(sys.argv[1], sys.argv[2:])
