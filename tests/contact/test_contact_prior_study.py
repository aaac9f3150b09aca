"""The two alternatives to the tilt prior's gate (problems.contact.prior_study): the product
of two Gaussians, and the support plane with one height offset per foot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import ContactData, tilt_angles
from problems.contact.prior_study import SYSTEMATIC_DEG, combine, plane_with_foot_offsets
from problems.contact.support_plane import support_plane


def test_combine_is_the_product_of_the_two_gaussians():
    """Support std s with the systematic error, up std u: the centre moves towards up by
    the precision ratio, the std is that of the product."""
    centre = np.radians([2.0, -1.0])
    s, u = 0.5, 1.0
    support = s ** 2 + SYSTEMATIC_DEG ** 2
    expected = centre * u ** 2 / (u ** 2 + support)
    got, std = combine(centre, s, u)
    assert np.allclose(got, expected, rtol=1e-12)
    assert std == pytest.approx(math.sqrt(support * u ** 2 / (support + u ** 2)), rel=1e-12)


def _two_feet(left_raised: float, frames: int = 40, seed: int = 2) -> tuple[ContactData, list[str]]:
    """Two resting feet (4 sole corners each, 30 cm apart across x) on the level plane z = 0,
    the left foot's points ``left_raised`` m higher, standing in two places 0.8 m apart
    along x; 1 mm noise; the motion needs a push of m g on every frame."""
    rng = np.random.default_rng(seed)
    names, corners = [], []
    for foot, y0, raised in (("l_foot", 0.15, left_raised), ("r_foot", -0.15, 0.0)):
        for end, x in (("heel", -0.05), ("toe", 0.15)):
            for side, dy in (("medial", -0.03), ("lateral", 0.03)):
                names.append(f"{foot}_{end}_{side}")
                corners.append([x, y0 + dy, raised])
    points = np.repeat(np.array(corners)[None], frames, 0) + 0.001 * rng.standard_normal((frames, len(corners), 3))
    points[frames // 2:, :, 0] += 0.8
    root0 = np.zeros((frames, 6))
    root0[:, 2] = 60.0 * STANDARD_GRAVITY
    data = ContactData(np.arange(frames) / 60.0, root0, np.zeros((frames, 6, 3 * len(corners))), points,
                       0.01 * rng.standard_normal(points.shape), 60.0, np.array([0.0, 0.0, 1.0]),
                       np.arange(len(corners)))
    return data, names


def test_foot_offsets_absorb_a_raised_foot_and_a_tight_prior_keeps_the_plain_plane():
    """The left foot 6 mm higher rolls the plain support plane by about atan(6 / 300) = 1.1
    deg; with a loose prior (20 mm) on per-foot offsets the plane is level within 0.15 deg
    and the offsets differ by the 6 mm; with a tight one (0.01 mm) it is the plain plane."""
    data, names = _two_feet(0.006)
    plain = support_plane(data)
    assert math.degrees(abs(tilt_angles(plain.normal, data.up)[0])) == pytest.approx(1.15, abs=0.2)
    loose, offsets = plane_with_foot_offsets(data, names, 0.02)
    assert math.degrees(math.acos(loose[2])) < 0.15
    assert offsets[0] - offsets[1] == pytest.approx(0.006, abs=0.001)
    tight, _ = plane_with_foot_offsets(data, names, 1e-5)
    assert math.degrees(math.acos(min(1.0, tight @ plain.normal))) < 0.05


@pytest.mark.parametrize("case", ["out_is_dir", "missing_data"])
def test_cli_refuses_bad_input_in_one_line(case, tmp_path, capsys):
    """Bad input: exit 2 with one line on stderr, nothing written."""
    from problems.contact.prior_study import main

    out = tmp_path if case == "out_is_dir" else tmp_path / "prior.json"
    args = ["--out", str(out), "--only", "deepmimic_jump"]
    if case == "missing_data":
        args += ["--data", str(tmp_path / "missing")]
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
