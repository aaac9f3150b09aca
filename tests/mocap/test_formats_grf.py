"""Force plates -> /reference/grf: the Gait2354 .mot against the shared file, walking2's plates."""

from pathlib import Path

import numpy as np
import pytest

from problems.mocap.formats.c3d import read_c3d
from problems.mocap.formats.common import up_rotation
from problems.mocap.formats.conversion import Options, markers_to_motion
from problems.mocap.formats.grf import Plate, foot_points, resample, to_feet
from problems.mocap.formats.markersets import joint_centres, load_markerset
from problems.mocap.formats.opensim_mot import force_sets, read_storage
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).parents[1] / "data"
F = DATA / "formats"
H5 = DATA / "opensim_gait2354_walk.h5"


def test_storage_time_is_the_uniform_grid_the_rounded_column_prints():
    grf = read_storage(F / "subject01_walk1_grf.mot")
    assert grf.data.shape == (1501, 18)
    np.testing.assert_allclose(grf.time, np.arange(1501) / 600, atol=1e-15)  # printed 0, 0.0017, 0.0033, ...
    sets = force_sets(grf)
    assert [s.name for s in sets] == ["ground_force", "1_ground_force"]
    assert np.all(sets[0].cop[:, 1] == -0.0075)  # COP height, the plate surface


def test_mot_grf_equals_the_shared_reference_at_its_frame_times():
    """The shared file interpolated the GRF at the IK file's printed times (0.41666667, ...):
    at those times the reader's force equals /reference/grf to 1e-6 N and the COP (after the
    belt shift) to 1e-6 m, with each set given to a foot by the nearest-foot rule."""
    ref = read_motion(H5)
    v = float(ref.reference_attrs["belt_speed_mps"])
    times = read_storage(F / "subject01_walk1_ik.mot").printed_time
    assert len(times) == ref.n_frames
    R = up_rotation("y")
    plates = [Plate(s.name, s.time, s.force @ R.T, s.cop @ R.T, "set") for s in force_sets(read_storage(F / "subject01_walk1_grf.mot"))]
    got = to_feet(plates, times, foot_points(ref.names, ref.positions - [[[v * k / 60, 0, 0]] for k in range(ref.n_frames)]))
    for side in ("left", "right"):
        assert np.abs(got[side]["force"] - ref.reference_grf[side]["force"]).max() <= 1e-6
        cop = got[side]["cop"].copy()
        cop[:, 0] += v * np.arange(ref.n_frames) / 60
        expected = ref.reference_grf[side]["cop"]
        assert np.array_equal(np.isnan(cop[:, 0]), np.isnan(expected[:, 0]))
        assert np.nanmax(np.abs(cop - expected)) <= 1e-6


def test_converted_trial_carries_the_grf_at_the_trc_frame_times():
    """Through the converter the GRF is sampled at the TRC frames (k / 60 s exactly, one
    600 Hz sample each). The shared file sampled at the IK file's times, printed to 8
    decimals (3.3e-9 s off), so the two differ by up to 2.4e-5 N there: the difference is
    the shared file's time rounding, shown here with the reader at both time sets."""
    motion = markers_to_motion(F / "subject01_walk1.trc", Options(static=F / "subject01_static.trc",
                                                                  grf=F / "subject01_walk1_grf.mot"))
    grf = read_storage(F / "subject01_walk1_grf.mot")
    exact = {s.name: s.force @ up_rotation("y").T for s in force_sets(grf)}
    np.testing.assert_array_equal(motion.reference_grf["right"]["force"], exact["ground_force"][::10])
    np.testing.assert_array_equal(motion.reference_grf["left"]["force"], exact["1_ground_force"][::10])
    ref = read_motion(H5)
    gap = max(np.abs(motion.reference_grf[s]["force"][24:97] - ref.reference_grf[s]["force"]).max() for s in ("left", "right"))
    ik_times = read_storage(F / "subject01_walk1_ik.mot").printed_time
    rounding = max(np.abs(resample(grf.time, f, ik_times) - f[240:970:10]).max() for f in exact.values())
    assert gap == pytest.approx(rounding, rel=1e-6)
    assert gap < 3e-5


def test_walking2_plates_go_to_the_documented_feet():
    markers, plates = read_c3d(F / "walking2.c3d")
    names, P = joint_centres(markers, load_markerset(str(F / "walking2_markerset.toml")))
    t = markers.t0 + np.arange(markers.n_frames) / markers.rate
    grf = to_feet(plates, t, foot_points(names, P))
    # shared data README: plate 2 carries the left foot 2.251-2.751 s, plate 1 the right 2.674-3.244 s
    for side, start, stop, peak in (("left", 2.251, 2.751, 747), ("right", 2.674, 3.244, 951)):
        loaded = t[grf[side]["force"][:, 2] > 50]
        assert abs(loaded[0] - start) < 0.02 and abs(loaded[-1] - stop) < 0.02, (side, loaded[[0, -1]])
        # the unloaded offset (-14 N, -20 N) is removed, so the peak rises by it
        assert 0 < grf[side]["force"][:, 2].max() - peak < 25
        cop = grf[side]["cop"][grf[side]["force"][:, 2] > 50]
        assert np.all(np.abs(cop[:, 2]) < 1e-3)  # on the plate surface, z = 0
