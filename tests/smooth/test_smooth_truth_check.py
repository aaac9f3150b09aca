"""problems.smooth.truth_check's pieces on hand-made arrays (the full report runs the smoother:
not here) and its bad input."""

from __future__ import annotations

import numpy as np
import pytest

from problems.mocap.motion import JOINT_NAMES
from problems.mocap.motion_file import read_motion
from problems.smooth.corpus import DATA_DIR
from problems.smooth.truth_check import acceleration, default_options, first_seconds, group_lines, main, noise_scale_ml


def test_first_seconds_cuts_positions_and_the_clean_clip():
    m = read_motion(DATA_DIR / "deepmimic_jump.h5")
    cut = first_seconds(m, 0.5)
    assert cut.n_frames == int(round(0.5 * m.fps)) + 1
    assert np.array_equal(cut.positions, m.positions[:cut.n_frames], equal_nan=True)
    assert first_seconds(m, 1e3).n_frames == m.n_frames
    plates = read_motion(DATA_DIR / "opensim_gait2354_walk.h5")
    short = first_seconds(plates, 0.5)
    assert short.reference_grf["left"]["force"].shape == (short.n_frames, 3)
    assert np.array_equal(short.reference_grf["right"]["cop"], plates.reference_grf["right"]["cop"][:short.n_frames],
                          equal_nan=True)


def test_default_options_replace_weights():
    options = default_options(30.0, 5, 1, {"sigma_e": 0.03, "sigma_rtau": 0.1})
    base = default_options(30.0, 5, 1)
    assert options.weights.sigma_e == 0.03 and options.weights.sigma_rtau == 0.1
    assert options.weights.sigma_rf == base.weights.sigma_rf and options.contact == base.contact
    assert dict(options.weights.sigma_dtau) == dict(base.weights.sigma_dtau)


def test_group_lines_by_hand():
    """A result 1 cm off on every joint of the arms with a 2 mm zig-zag: MPJPE 10 mm there,
    acceleration error 8 mm/frame^2 (|(+2) - 2(-2) + (+2)| = 8 mm), 0 elsewhere."""
    T, names = 6, list(JOINT_NAMES)
    clean = np.zeros((T, len(names), 3))
    result = clean.copy()
    arms = [names.index(j) for j in ("l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist")]
    zig = 0.002 * (-1.0) ** np.arange(T)
    result[:, arms, 0] = 0.01
    result[:, arms, 1] = zig[:, None]
    assert acceleration(zig)[0] == pytest.approx(0.008)
    lines = {ln.split("accel")[0].strip(): ln for ln in group_lines(names, clean, clean, result, clean)}
    assert set(lines) == {"pelvis/trunk/head", "arms", "hips/knees", "feet"}
    assert "result   8.00" in lines["arms"] and "MPJPE start   0.0 result  10.2" in lines["arms"]
    assert "result   0.00" in lines["feet"] and "result   0.0" in lines["feet"]


def test_noise_scale_ml_of_gaussian_noise():
    """White Gaussian noise of 2 cm per coordinate on the clean jump (all joints observed): the
    Student-t (n = 150) maximum-likelihood scale is within 3 % of 2 cm; NaN points are left
    out; pelvis-relative: the error of the pelvis-relative positions."""
    from dataclasses import replace
    m = read_motion(DATA_DIR / "deepmimic_jump.h5")
    clean = np.asarray(m.positions)
    m = replace(m, reference_positions=clean)
    noisy = clean + np.random.default_rng(0).normal(0.0, 0.02, clean.shape)
    noisy[::7, 3] = np.nan
    assert noise_scale_ml(replace(m, positions=noisy), 150.0) == pytest.approx(0.02, rel=0.03)
    pelvis = list(m.names).index("pelvis")
    relative = replace(m, positions=noisy - noisy[:, pelvis][:, None], root_relative=True)
    assert noise_scale_ml(relative, 150.0) == pytest.approx(0.02 * np.sqrt(2), rel=0.05)


@pytest.mark.parametrize("argv", [["--case", "nope-global"], ["--case", "deepmimic_run-global", "--seconds", "0"],
                                  ["--case", "deepmimic_run-global", "--threads", "0"],
                                  ["--case", "deepmimic_run-global", "--weight", "sigma_e"],
                                  ["--case", "deepmimic_run-global", "--weight", "sigma_e=abc"],
                                  ["--case", "deepmimic_run-global", "--weight", "sigma_nope=1"],
                                  ["--case", "deepmimic_run-global", "--weight", "sigma_dtau=1"],
                                  ["--case", "deepmimic_run-global", "--weight", "sigma_e=-0.01"]])
def test_bad_input_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2 and capsys.readouterr().err.startswith("error: ")
