"""The smoother's START plane (problems.smooth.foot_compare.start_plane_error: the 3 Hz kinematic
fit's robust sole plane) against /reference/ground, with the body's foot geometry as
problems.mocap.lengths estimates it and with its rest depths dropped (heel/toe/mtp heights 0,
the landmarks taken to be on the sole; monkeypatched, measurement only).
usage: python results/smooth_feet/a01c0d8/foot_causes/rest_depths_check.py CORPUS CASE[,CASE...]"""
import sys
from pathlib import Path

from problems.mocap import lengths
from problems.mocap.motion_file import read_motion
from problems.smooth import foot_compare

original = lengths._rest_depths
for case in sys.argv[2].split(","):
    motion = read_motion(Path(sys.argv[1]) / f"{case}.h5")
    for label, rule in (("estimated rest depths", original), ("rest depths dropped", lambda m: {})):
        lengths._rest_depths = rule
        angle, offset = foot_compare.start_plane_error(motion)
        foot = lengths.estimate_lengths(motion)
        print(f"{case} [{label}]: start plane {angle:.2f} deg, offset error {offset:.1f} mm; ankle height "
              + ", ".join(f"{k} {1000 * foot.get(k, 0.0):.0f}" for k in ("ankle_height", "heel_height", "toe_height",
                                                                            "mtp_height")) + " mm", flush=True)
lengths._rest_depths = original
