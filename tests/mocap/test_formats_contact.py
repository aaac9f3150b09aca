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


@pytest.fixture(scope="module")
def contact_run(tmp_path_factory):
    """``_run`` once per converted file in this module (the c3d run serves two tests)."""
    runs = {}

    def get(which):
        if which not in runs:
            runs[which] = _run(tmp_path_factory.mktemp(which), which)
        return runs[which]
    return get


@pytest.mark.slow
@pytest.mark.parametrize("which", sorted(RUNS))
def test_converted_file_runs_through_contact(contact_run, which):
    _, out, done = contact_run(which)
    print(done.stdout)
    assert done.returncode == 0, done.stderr
    assert "status        solved" in done.stdout
    with h5py.File(out) as f:
        assert f.attrs["status"] == "solved"


# The frames where the plates carry all the support ("where the feet are on them"): a foot
# loaded on its plate (> 50 N) while the other foot swings (its lowest point, heel or mtp,
# more than 2 cm above its own lowest level). A foot counts as wholly on its plate from the
# plate's onset only if its heel struck the plate: the COP where the plate first reads
# 200 N lies in the rear half of the heel-to-mtp line. walking2's left foot did not: its
# heel is down from 0.40 s (output time, 2.09 s in the file) while plate 2 reads nothing
# until 0.56 s, and then its COP is at 0.75 of the heel-to-mtp line (right foot: 0.28), so
# the left heel stood off the plate and only the forefoot was on it; the left foot's frames
# count once its heel is more than 2 cm above its lowest level (the load on the forefoot).
# An earlier rule (the other heel more than 10 cm up) took those half-measured frames and
# gave the physics bound below as 0.73 (0.23 over the left stance, 0.99 over the right).
def _plate_frames(motion, frames):
    """(mask over ``frames``, total plate Fz) where every foot in contact is wholly on a plate."""
    plates = {s: motion.reference_grf[s]["force"][frames, 2] for s in ("left", "right")}
    cop = {s: motion.reference_grf[s]["cop"][frames] for s in plates}
    point = {s: {p: motion.joint(f"{s[0]}_{p}")[frames] for p in ("heel", "mtp")} for s in plates}
    low = {s: np.minimum(point[s]["heel"][:, 2], point[s]["mtp"][:, 2]) for s in plates}
    on = np.zeros(len(frames), bool)
    for side, other in (("left", "right"), ("right", "left")):
        loaded = plates[side] > 50
        k = np.flatnonzero(plates[side] > 200)[0]
        heel, mtp = point[side]["heel"][k, :2], point[side]["mtp"][k, :2]
        along = np.dot(cop[side][k, :2] - heel, mtp - heel) / np.sum((mtp - heel) ** 2)
        if along > 0.5:  # the heel struck off the plate: only the forefoot is on it
            heel_z = point[side]["heel"][:, 2]
            loaded &= heel_z > np.min(heel_z) + 0.02
        on |= loaded & (low[other] > np.min(low[other]) + 0.02)
    return on, plates["left"] + plates["right"]


def _centre_of_mass(motion):
    """(T, 3) whole-body centre of mass (m) from the converted joint centres and de Leva's
    (1996) male segment masses and CM positions (dynamics.anthropometry): thighs hip-knee,
    shanks knee-ankle, feet heel-mtp, the trunk neck-pelvis, head and neck half a head length
    above the neck along the trunk, the arms (no markers) a quarter of the way down from the
    neck; 100 % of the mass."""
    from dynamics.anthropometry import MASS_DISTRIBUTION, SEGMENT_LENGTHS, Sex
    table, joint = MASS_DISTRIBUTION[Sex.MALE], motion.joint
    on = lambda a, b, fraction: joint(a) + fraction * (joint(b) - joint(a))
    parts = []
    for s in "lr":
        parts += [(table["thigh"].mass, on(f"{s}_hip", f"{s}_knee", table["thigh"].cm / 100)),
                  (table["shank"].mass, on(f"{s}_knee", f"{s}_ankle", table["shank"].cm / 100)),
                  (table["foot"].mass, on(f"{s}_heel", f"{s}_mtp", table["foot"].cm / 100))]
    head_over_trunk = SEGMENT_LENGTHS["head_neck"].male / SEGMENT_LENGTHS["trunk"].male
    arms = 2 * (table["upper_arm"].mass + table["forearm"].mass + table["hand"].mass)
    parts += [(table["trunk"].mass, on("neck", "pelvis", table["trunk"].cm / 100)),
              (table["head_neck"].mass, on("neck", "pelvis", -0.5 * head_over_trunk)), (arms, on("neck", "pelvis", 0.25))]
    assert abs(sum(m for m, _ in parts) - 100) < 0.05
    return sum(m * p for m, p in parts) / sum(m for m, _ in parts)


def _converted_walking2(tmp_path):
    motion_path = tmp_path / "c3d.h5"
    assert convert([RUNS["c3d"][0], str(motion_path), *RUNS["c3d"][1:]]) == 0
    return read_motion(motion_path)


def test_walking2_left_heel_struck_off_its_plate(tmp_path):
    """The finding behind _plate_frames: where each plate first reads 200 N, its COP along
    the foot's heel-to-mtp line (0 heel, 1 mtp), and how long the foot was already down."""
    motion = _converted_walking2(tmp_path)
    for side, along_expect, late_expect in (("left", 0.75, 0.18), ("right", 0.28, None)):
        f = motion.reference_grf[side]["force"][:, 2]
        k = np.flatnonzero(f > 200)[0]
        heel, mtp = motion.joint(f"{side[0]}_heel")[k, :2], motion.joint(f"{side[0]}_mtp")[k, :2]
        along = np.dot(motion.reference_grf[side]["cop"][k, :2] - heel, mtp - heel) / np.sum((mtp - heel) ** 2)
        assert along == pytest.approx(along_expect, abs=0.01), (side, along)
        if late_expect:
            heel_z = motion.joint(f"{side[0]}_heel")[:, 2]
            down = np.flatnonzero(heel_z[:k] < np.min(heel_z) + 0.02)  # heel within 2 cm of its lowest
            assert (np.flatnonzero(f > 50)[0] - down[0]) / motion.fps == pytest.approx(late_expect, abs=0.021)


def test_walking2_kinematics_carry_the_vertical_force(tmp_path):
    """The physics bound: any estimate whose total force obeys Newton is m (g + a_com,z);
    from the converted trial (whole-body COM of _centre_of_mass, 6 Hz Butterworth low-pass,
    central differences) it correlates 0.978 with the plates over the frames of
    _plate_frames (27 at 50 Hz; mass-free), and its regression slope is a body mass of
    64 kg. No contact estimate can correlate better than about this."""
    motion = _converted_walking2(tmp_path)
    b, a = butter(2, 6 / (motion.fps / 2))
    z = filtfilt(b, a, _centre_of_mass(motion)[:, 2])
    accel = np.gradient(np.gradient(z, 1 / motion.fps), 1 / motion.fps)
    on, plates = _plate_frames(motion, np.arange(motion.n_frames))
    r = np.corrcoef(9.81 + accel[on], plates[on])[0, 1]
    slope = np.polyfit(9.81 + accel[on], plates[on], 1)[0]
    print(f"m (g + a_com,z) vs plates: correlation {r:.3f} over {on.sum()} frames, slope {slope:.1f} kg")
    assert on.sum() == 27 and r == pytest.approx(0.978, abs=0.002) and 55 < slope < 75


# Measured (50 Hz run, Davis hips): the estimate correlates 0.981 with the plates over the 27
# frames of _plate_frames, so the issue's >= 0.8 holds and the estimate sits at the physics
# bound above (0.978). Over the frames of the earlier rule it correlates 0.720 (31 frames):
# those include the left foot's off-plate heel stance, where the plates see only part of the
# load, not a failure of the estimation.
@pytest.mark.slow
def test_walking2_plates_correlate_with_the_estimated_vertical_grf(contact_run):
    motion_path, out, done = contact_run("c3d")
    assert done.returncode == 0, done.stderr
    motion = read_motion(motion_path)
    with h5py.File(out) as f:
        frames = f["frames"][()]
        feet = {s: f[f"grf/{s}/force"][()][:, 2] for s in ("left", "right")}
    on, plates = _plate_frames(motion, frames)
    estimated = feet["left"] + feet["right"]
    grf = {s: motion.reference_grf[s]["force"][frames, 2] for s in ("left", "right")}
    earlier = ((grf["left"] > 50) & (motion.joint("r_heel")[frames, 2] > 0.1)) | \
              ((grf["right"] > 50) & (motion.joint("l_heel")[frames, 2] > 0.1))  # the earlier rule (comment above)
    print(f"earlier frames: correlation {np.corrcoef(estimated[earlier], plates[earlier])[0, 1]:.3f} over {earlier.sum()}")
    r = np.corrcoef(estimated[on], plates[on])[0, 1]
    print(f"correlation {r:.3f} over {on.sum()} frames")
    assert on.sum() == 27 and r >= 0.8
