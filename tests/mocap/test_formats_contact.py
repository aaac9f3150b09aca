"""Each converted real file through ``python -m problems.contact`` end to end (slow), and
walking2's plates against the estimated vertical GRF."""

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.signal import butter, filtfilt

from problems.convert import main as convert
from problems.mocap.motion_file import read_motion

F = Path(__file__).parents[1] / "data" / "formats"

RUNS = {
    "trc": [str(F / "subject01_walk1.trc"), "--static", str(F / "subject01_static.trc"), "--grf",
            str(F / "subject01_walk1_grf.mot"), "--belt-speed", "1.1275", "--mass-kg", "72.6", "--height-m", "1.832"],
    # the 414 frames where every point is seen, at 50 Hz (every 5th of 250 Hz) to keep the run short
    "c3d": [str(F / "walking2.c3d"), "--markerset", str(F / "walking2_markerset.toml"), "--frames", "423:837:5"],
    # frame 0 is the conversion's reference pose; 30 Hz (every 4th of 120 Hz)
    "bvh": [str(F / "cmu_12_01_walk.bvh"), "--frames", "1::4"],
}


def _run(tmp_path, which):
    motion = tmp_path / f"{which}.h5"
    assert convert([RUNS[which][0], str(motion), *RUNS[which][1:]]) == 0
    out = tmp_path / f"{which}_contact.h5"
    done = subprocess.run([sys.executable, "-m", "problems.contact", str(motion), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=600)
    return motion, out, done


@pytest.mark.slow
@pytest.mark.parametrize("which", sorted(RUNS))
def test_converted_file_runs_through_contact(tmp_path, which):
    _, out, done = _run(tmp_path, which)
    print(done.stdout)
    assert done.returncode == 0, done.stderr
    assert "status        solved" in done.stdout
    with h5py.File(out) as f:
        assert f.attrs["status"] == "solved"


# The frames where the plates carry all the support: one foot loaded on a plate (> 50 N)
# while the other foot's heel is more than 10 cm up (swing). Measured (50 Hz run, Davis
# hips): 31 frames, correlation -0.04 (per foot over all frames 0.38 / 0.47). The converted
# kinematics carry the signal: m (g + the pelvis's vertical acceleration, 6 Hz low-pass)
# correlates 0.74 with the same plate frames. The estimate's stance force stays within
# 364-561 N while the plates go 138-962 N, and a foot in mid-swing (heel over 32 cm up,
# mtp 9-12 cm above the plates) still gets 15-91 N from the soft contact law (the plane
# comes out 2.5 cm above the plates), so the shortfall lies in the contact estimation, not
# in the conversion. (One-off: the Gait2354 trial converted here gives 0.46 by the same measure,
# 0.83 / 0.78 per foot.)
def _plate_frames(motion, frames):
    """Frames (of ``frames``) where one foot is loaded on a plate and the other swings."""
    plates = {s: motion.reference_grf[s]["force"][frames, 2] for s in ("left", "right")}
    swing = {"left": motion.joint("r_heel")[frames, 2] > 0.1, "right": motion.joint("l_heel")[frames, 2] > 0.1}
    on = ((plates["left"] > 50) & swing["left"]) | ((plates["right"] > 50) & swing["right"])
    return on, plates["left"] + plates["right"]


def test_walking2_kinematics_carry_the_vertical_force(tmp_path):
    """Independent of the contact estimation: m (g + the pelvis's vertical acceleration,
    6 Hz Butterworth low-pass, central differences) from the converted trial follows the
    plates over the same frames (correlation 0.74; mass-free)."""
    motion_path = tmp_path / "c3d.h5"
    assert convert([RUNS["c3d"][0], str(motion_path), *RUNS["c3d"][1:]]) == 0
    motion = read_motion(motion_path)
    b, a = butter(2, 6 / (motion.fps / 2))
    z = filtfilt(b, a, motion.joint("pelvis")[:, 2])
    accel = np.gradient(np.gradient(z, 1 / motion.fps), 1 / motion.fps)
    frames = np.arange(motion.n_frames)
    on, plates = _plate_frames(motion, frames)
    r = np.corrcoef(9.81 + accel[on], plates[on])[0, 1]
    print(f"pelvis-acceleration model vs plates: correlation {r:.3f} over {on.sum()} frames")
    assert r >= 0.7


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="walking2: estimated total vertical GRF correlates -0.04 with the plates "
                                       "where the feet are on them (see the comment above)")
def test_walking2_plates_correlate_with_the_estimated_vertical_grf(tmp_path):
    motion_path, out, done = _run(tmp_path, "c3d")
    assert done.returncode == 0, done.stderr
    motion = read_motion(motion_path)
    with h5py.File(out) as f:
        frames = f["frames"][()]
        feet = {s: f[f"grf/{s}/force"][()][:, 2] for s in ("left", "right")}
    on, plates = _plate_frames(motion, frames)
    assert on.sum() >= 10
    estimated = feet["left"] + feet["right"]
    for side in ("left", "right"):  # the numbers of the comment above, printed with -s
        stance = on & (motion.reference_grf[side]["force"][frames, 2] > 50)
        mid_swing = motion.joint(f"{side[0]}_heel")[frames, 2] > 0.32
        print(f"{side}: estimated stance {feet[side][stance].min():.0f}-{feet[side][stance].max():.0f} N, plate "
              f"{motion.reference_grf[side]['force'][frames, 2][stance].min():.0f}-"
              f"{motion.reference_grf[side]['force'][frames, 2][stance].max():.0f} N; mid-swing "
              f"{feet[side][mid_swing].min():.0f}-{feet[side][mid_swing].max():.0f} N")
    r = np.corrcoef(estimated[on], plates[on])[0, 1]
    print(f"correlation {r:.3f} over {on.sum()} frames")
    assert r >= 0.8
