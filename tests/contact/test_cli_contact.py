"""``python -m problems.contact``: outputs, bad input, and real force plates (item 5c)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from dynamics.gravity import STANDARD_GRAVITY
from problems.contact import estimation
from problems.contact.estimation import run
from problems.contact.validation import CRITERIA, score
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).resolve().parents[1] / "data"  # copies of the shared motion files (see its README)
OPENSIM = DATA / "opensim_gait2354_walk.h5"


def _contact(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "problems.contact", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def opensim_run(tmp_path_factory):
    """The command on the OpenSim walk, in process (the subprocess entry point is the
    bad-input tests' below), with the ContactResult it wrote kept for the scores."""
    out = tmp_path_factory.mktemp("contact")
    results = []

    def kept(*args, **kwargs):
        results.append(run(*args, **kwargs))
        return results[-1]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(estimation, "run", kept)
        code = estimation.main([str(OPENSIM), "--out", str(out / "contact.h5"), "--plots", str(out / "plots"),
                                "--quiet"])
    return out, code, results


@pytest.mark.slow
def test_cli_writes_the_documented_layout(opensim_run):
    out, code, _ = opensim_run
    assert code == 0
    with h5py.File(out / "contact.h5") as f:
        assert f.attrs["status"] == "solved"
        assert 0.0 < f.attrs["explained_fraction"] < 1.0
        normal = f["ground"].attrs["normal"]
        assert normal.shape == (3,) and np.linalg.norm(normal) == pytest.approx(1.0, abs=1e-12)
        assert np.isfinite(f["ground"].attrs["offset"])
        for name in ("kN", "dN", "dT"):
            assert np.isfinite(f["contact"].attrs[name])
        T = len(f["t"])
        for side in ("left", "right"):
            assert f[f"grf/{side}/force"].shape == (T, 3)
            assert f[f"grf/{side}/cop"].shape == (T, 3)
        for name in ("root_force", "root_torque", "root_force_no_contact"):
            assert f[name].shape == (T, 3)
        assert f["joint_torques"].shape == (T, len(f["joint_names"])) == (T, 23)
        assert f["contact_forces"].shape == (T, len(f["contact_point_names"]), 3)
        # the forces are those of the model: contact + root = m (a - g) at every frame
        total = f["contact_forces"][:].sum(axis=1)
        assert np.allclose(f["root_force"][:] + total, f["root_force_no_contact"][:], atol=1e-6)
        # the reported forces supply the needed force wherever a foot can touch: the root
        # force left over is < 2 % of body weight on average (the plates' walk has no flight)
        weight = f.attrs["mass_kg"] * STANDARD_GRAVITY
        assert np.mean(np.linalg.norm(f["root_force"][:], axis=1)) < 0.02 * weight
        # groups partition the contact points; the law's own forces are kept beside them
        groups = sum(f[f"groups/{name}/force"][:] for name in f["groups"])
        assert np.allclose(groups, total, atol=1e-9)
        assert f["law/contact_forces"].shape == f["contact_forces"].shape
        for side in ("left", "right"):
            assert f[f"law/grf/{side}/force"].shape == (T, 3)
        spread = f["uncertainty"].attrs
        for name in ("tilt_a_std", "tilt_b_std", "offset_std", "kN_std", "dN_std"):
            assert spread[name] > 0, name
        assert list(spread["at_bound"]) == ["dT"]  # dT sits at its lower bound 0.1 on this walk
        assert spread["correlation_factor"] >= 1.0 and bool(spread["plane_prior"]) in (True, False)
    for name in ("grf.png", "torques.png", "root_force.png", "strip.png"):
        assert (out / "plots" / name).stat().st_size > 10_000


@pytest.fixture(scope="module")
def opensim_scores(opensim_run):
    """The scores of the command's own result (its defaults are run()'s: one solve of the walk)."""
    *_, results = opensim_run
    assert len(results) == 1
    return score("opensim_gait2354_walk", results[0])


@pytest.mark.slow
def test_force_plates_of_the_opensim_walk(opensim_scores):
    """Items 5c (issue 4) and 4-5 (issue 15): per-foot vertical GRF against the force
    plates (correlation >= 0.9, RMS error <= 10 % and swing-phase mean <= 3 % of body
    weight, stance peak within 20 %), mean total vertical force within 5 %, ground normal
    within 2 deg."""
    plates = opensim_scores["force_plates"]
    for side in ("left", "right"):
        assert plates[side]["correlation"] >= 0.9, plates
        assert plates[side]["rms_error_bw"] <= 0.10, plates
        assert plates[side]["swing_mean_bw"] <= 0.03, plates
        assert abs(plates[side]["peak_ratio"] - 1) <= 0.2, plates
    assert abs(plates["mean_vertical_ratio"] - 1) <= 0.05, plates
    assert opensim_scores["normal_error_deg"] <= 2.0, opensim_scores
    assert set(opensim_scores["criteria"]) == set(CRITERIA["opensim_gait2354_walk"])


@pytest.mark.slow
def test_ground_height_of_the_opensim_walk_within_3_cm(opensim_scores):
    """Item 5c: the shoe markers sit 4-8 cm above the floor, so the sole comes from the
    subject's stature (``problems.kinematic_fit``); the ground lands 1.6 cm above it."""
    assert abs(opensim_scores["ground_height_error_m"]) <= 0.03


def _write_motion(path, positions, names, fps=30.0, **attrs):
    with h5py.File(path, "w") as f:
        f.attrs.update(format="motion", version=1, fps=fps, up=[0.0, 0.0, 1.0], source="test", **attrs)
        f["joints/positions"] = positions
        f["joints/names"] = np.array(names, dtype=h5py.string_dtype())


@pytest.mark.parametrize("case", ["missing", "not_hdf5", "wrong_layout", "nan_fps", "unknown_joint", "all_nan",
                                  "out_is_dir", "bad_smoothing"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, case, capsys):
    """Through ``python -m problems.contact`` for the missing file (the entry point), in
    process for the others (the same main, without a new interpreter's imports)."""
    src = tmp_path / "in.h5"
    out = tmp_path / "out.h5"
    names = ["pelvis", "l_hip", "r_hip"]
    good = np.random.default_rng(0).normal(size=(10, 3, 3))
    if case == "not_hdf5":
        src.write_text("this is not hdf5")
    elif case == "wrong_layout":
        _write_motion(src, good[:, :, :2], names)
    elif case == "nan_fps":
        _write_motion(src, good, names, fps=float("nan"))
    elif case == "unknown_joint":
        _write_motion(src, good, ["pelvis", "l_hip", "tail"])
    elif case == "all_nan":
        _write_motion(src, np.full((10, 3, 3), np.nan), names)
    elif case == "out_is_dir":
        _write_motion(src, good, names)
        out = tmp_path / "somedir"
        out.mkdir()
    elif case == "bad_smoothing":
        _write_motion(src, good, names)
    extra = ["--smoothing-hz", "0"] if case == "bad_smoothing" else []
    if case == "missing":
        result = _contact(src, "--out", out, "--quiet", *extra)
        code, stderr = result.returncode, result.stderr
    else:
        with pytest.raises(SystemExit) as exit_:
            estimation.main([str(src), "--out", str(out), "--quiet", *extra])
        code, stderr = exit_.value.code, capsys.readouterr().err
    assert code == 2, (case, stderr)
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), stderr
    assert "Traceback" not in stderr
    if case != "out_is_dir":
        assert not out.exists()


@pytest.fixture(scope="module")
def walk_scores():
    return score("deepmimic_walk", run(read_motion(DATA / "deepmimic_walk.h5"), progress=False))


@pytest.mark.slow
def test_deepmimic_walk_ground_and_weight(walk_scores):
    """Item 5d (walk): ground normal within 2 deg, mean vertical contact force over the
    5 whole cycles within 5 % of body weight; the seams of the looped clip are left out."""
    assert walk_scores["normal_error_deg"] <= 2.0, walk_scores
    assert abs(walk_scores["mean_vertical_bw"] - 1) <= 0.05, walk_scores


@pytest.mark.slow
def test_deepmimic_walk_contact_explains_85_percent(walk_scores):
    """Item 5d (walk): with the poses smoothed at 6 Hz (the gait convention) the contact
    law explains 85.1 % of the root force (84.8 % at the kinematic fit's 16 Hz: the law's
    tangential part only damps sliding, so braking and propulsion of a foot at rest stay
    in the root force)."""
    assert walk_scores["explained_fraction"] >= 0.85


@pytest.mark.slow
def test_pushing_contact_bound_holds_and_binds(walk_scores):
    """The bound on what any pushing contact can explain is at least what the thesis law
    explains (the walk: the law explains 85 %, the bound allows all of it)."""
    assert walk_scores["explained_fraction"] <= walk_scores["pushing_contact_bound"] <= 1.0
    assert walk_scores["pushing_contact_bound"] > 0.99
    assert abs(walk_scores["pushing_contact_bound_mean_vertical_bw"] - 1) <= 0.05


@pytest.fixture(scope="module")
def run_scores():
    return score("deepmimic_run", run(read_motion(DATA / "deepmimic_run.h5"), progress=False))


@pytest.mark.slow
def test_no_pushing_contact_explains_85_percent_of_the_run(run_scores):
    """Item 5d (run) on this recording: the best contact that only pushes explains less
    than 85 % of the root force (the clip needs pulls near the ground: one-frame downward
    accelerations of ~3.8 g at the end of each flight), so no contact law can meet the
    criterion; the thesis law explains less still."""
    assert run_scores["explained_fraction"] <= run_scores["pushing_contact_bound"] < 0.85, run_scores


@pytest.mark.slow
def test_deepmimic_run_reported_forces_meet_impulse_momentum(run_scores):
    """Issue 15 item 1 on the shared run (the +18 % clip): the reported mean force normal to
    the ground is the clip's impulse-momentum balance (the mean needed force, 0.975 m g),
    within 5 % of it and of m g; frame by frame it was 1.184 m g, because the flight frames
    before each touch-down need a pull no pushing contact gives (problems.contact.distribution).
    The frames used by the estimate keep their forces (mean within 0.01 m g of the pushing
    bound's 1.003 there)."""
    momentum = run_scores["impulse_momentum"]
    assert abs(momentum["reported_mean_bw"] - momentum["needed_mean_bw"]) <= 0.05 * momentum["needed_mean_bw"], momentum
    assert abs(momentum["reported_mean_bw"] - momentum["needed_mean_bw"]) <= 1e-4, momentum
    assert abs(run_scores["mean_vertical_bw"] - 1) <= 0.05, run_scores["mean_vertical_bw"]
    assert abs(momentum["reported_mean_bw_estimated_frames"]
               - run_scores["pushing_contact_bound_mean_vertical_bw"]) <= 0.01, run_scores


@pytest.mark.slow
def test_deepmimic_jump_plane_falls_back_on_up_and_meets_impulse_momentum():
    """Issue 15 items 2 and 5 on the shared jump (a flight phase, feet side by side): the
    clip does not determine the tilt (its Laplace tilt std, with the residuals'
    autocorrelation, exceeds 1 deg), so the plane comes from the prior on up and lands
    within 1 deg of the true ground (it was 1.9 deg off before); the reported mean vertical
    force is within 10 % of m g and within 1 % of m g of the clip's impulse-momentum balance
    (the mean of the needed force, m g + m (v_end - v_start) / duration)."""
    scores = score("deepmimic_jump", run(read_motion(DATA / "deepmimic_jump.h5"), progress=False))
    assert scores["uncertainty"]["plane_prior"], scores["uncertainty"]
    assert scores["uncertainty"]["free_tilt_std_deg"] > 1.0
    assert scores["normal_error_deg"] <= 1.0, scores["normal_error_deg"]
    assert abs(scores["mean_vertical_bw"] - 1) <= 0.10
    momentum = scores["impulse_momentum"]
    assert abs(momentum["reported_mean_bw"] - momentum["needed_mean_bw"]) <= 0.01, momentum
