"""problems.track.heading_check: the hip-axis heading, angle wrapping and bad input (the
tracking run itself takes ~30 s and is not repeated here)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.heading_check import hip_heading, main, wrapped_deg

NAMES = ("pelvis", "l_hip", "r_hip")


@pytest.mark.parametrize("heading", [0.0, 0.5, -2.0, 3.0])
def test_hip_heading_is_the_facing_direction(heading: float) -> None:
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left = np.cross([0.0, 0.0, 1.0], forward)
    X = np.stack([np.zeros(3), 0.09 * left + [0, 0, 1.0], -0.09 * left + [0, 0, 1.0]]) + [2.0, -1.0, 0.0]
    assert hip_heading(X, NAMES) == pytest.approx(heading, abs=1e-12)
    assert hip_heading(np.stack([X, X]), NAMES) == pytest.approx([heading] * 2, abs=1e-12)


def test_wrapped_deg() -> None:
    assert wrapped_deg(np.radians([0.0, 190.0, -190.0, 360.0 + 30.0])) == pytest.approx([0.0, -170.0, 170.0, 30.0])


@pytest.mark.parametrize("argv", [["--particles", "5"], ["--frames", "1"], ["--clip", "opensim_walk"], ["--every", "0"],
                                  ["--torso-coupling", "-1"], ["--prior", "kinematic", "--torso-coupling", "100"]])
def test_bad_input_is_one_line_exit_2(argv, tmp_path, capsys) -> None:
    out = tmp_path / "r.json"
    with pytest.raises(SystemExit) as e:
        main(argv + ["--json", str(out)])
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()


def test_unwritable_json_is_exit_2(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--json", str(tmp_path)])
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


class _FakePrior:
    """dof_arrays / _sample_dofs with the walker prior's signatures: returns the arrays it sees."""

    def dof_arrays(self, x, stance_left):
        n = len(x)
        return {"k": np.zeros((n, 13)), "rest": np.zeros((n, 13)), "alpha": np.ones((n, 13))}

    def _sample_dofs(self, state, x, stance_left, rng):
        return self.dof_arrays(x, stance_left)


def test_torso_coupling_springs_torso_up_to_the_plane_heading() -> None:
    from types import SimpleNamespace

    from problems.track.heading_check import TorsoCoupling
    from problems.track.priors.state import DOF

    prior = _FakePrior()
    coupling = TorsoCoupling(prior, 1000.0)
    x, heading = np.zeros((3, 4)), np.array([0.1, -0.2, 0.3])
    plain = prior.dof_arrays(x, None)  # outside a step: Table 3.1's row
    assert not plain["k"].any() and not plain["rest"].any()
    stepped = prior._sample_dofs(SimpleNamespace(heading=heading), x, None, None)
    up = DOF["torso_up"]
    assert stepped["k"][:, up] == pytest.approx([1000.0] * 3) and stepped["rest"][:, up] == pytest.approx(heading)
    others = np.delete(np.arange(13), up)
    assert not stepped["k"][:, others].any() and not stepped["rest"][:, others].any()
    seen = coupling.moves(lambda before, state: prior.dof_arrays(x, None))(SimpleNamespace(heading=-heading), None)
    assert seen["rest"][:, up] == pytest.approx(-heading)
    assert coupling.heading is None and not prior.dof_arrays(x, None)["k"].any()
