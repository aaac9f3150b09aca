"""problems.smooth.start_check: the start plane and the start's COM path against the clean clip."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.body3d import Body3D
from problems.mocap.motion import JOINT_NAMES, Motion
from problems.smooth.start_check import com_line, com_path, main, plane_line


def _standing(body: Body3D, T: int = 6, lift: float = 0.0) -> tuple[np.ndarray, Motion]:
    """T frames of the reference pose standing still on z = 0, as poses and as a clean clip."""
    q = np.tile(body.reference_q(), (T, 1))
    L = np.asarray(body.landmarks.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    p = L[:, [body.landmark_names.index(n) for n in JOINT_NAMES]]
    m = Motion(fps=30.0, up=(0, 0, 1), source="t", names=JOINT_NAMES, positions=p, reference_positions=p,
               reference_ground=(np.array([0.0, 0.0, 1.0]), -lift))
    return q, m


def test_the_start_plane_of_a_body_standing_on_the_true_ground_is_exact(body):
    q, m = _standing(body)
    line = plane_line("x", body, q, m)
    assert "plane 0.00 deg" in line and "offset error 0.0 mm" in line and "median 0.0 mm" in line
    q, m = _standing(body, lift=0.03)                         # the true ground 3 cm under the soles
    assert "offset error 30.0 mm" in plane_line("x", body, q, m) and "median 30.0 mm" in plane_line("x", body, q, m)


def test_com_path_of_a_parabola_and_the_comparison_line(body):
    q = np.tile(body.reference_q(), (7, 1))
    t = np.arange(7) / 30.0
    q[:, 2] += 0.5 * 2.0 * t ** 2                             # the whole body accelerating up at 2 m/s^2
    z, ma = com_path(body, q, np.array([0.0, 0.0, 1.0]), 30.0)
    np.testing.assert_allclose(ma, body.total_mass * 2.0, rtol=1e-9)
    np.testing.assert_allclose(np.diff(z), np.diff(q[:, 2]), atol=1e-12)
    k = np.arange(5.0)
    line = com_line("x", z + 0.1, ma + 3.0 + 0.5 * k, z, ma + k)      # differences 3, 2.5, .. 1 N
    assert "error about its mean RMS 0.0 mm" in line and "RMS difference 2 N" in line and "r 1.00" in line


@pytest.mark.parametrize("argv", [["--case", "nope-global"], ["--case", "deepmimic_walk-sideways"],
                                  ["--case", "deepmimic_jump-global", "--seeds", "a"],
                                  ["--case", "deepmimic_jump-relative", "--seeds", "1"]])
def test_bad_input_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and len(err) == 1 and err[0].startswith("error: ")
