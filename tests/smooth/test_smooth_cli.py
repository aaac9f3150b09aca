"""``python -m problems.smooth``: bad input (exit 2, one line, nothing written), the format
round trip (out.h5 is a motion file that the reader, problems.contact and the smoother take
again; --baselines writes strict JSON) and a
non-converged solve (written with status "failed", exit 1)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion, write_motion
from problems.smooth.__main__ import main

DATA = Path(__file__).resolve().parents[1] / "data"


def _clip(tmp_path: Path, frames: int, name: str = "in.h5", keep=None) -> Path:
    """The first ``frames`` of the DeepMimic walk (``keep``: mask of points kept), its clean
    positions as /reference/joints."""
    m = read_motion(DATA / "deepmimic_walk.h5")
    p = np.array(m.positions[:frames])
    clean = p.copy()
    if keep is not None:
        p[~keep] = np.nan
    path = tmp_path / name
    write_motion(path, Motion(m.fps, m.up, m.source, m.names, p, subject=m.subject,
                              reference_ground=m.reference_ground, reference_positions=clean))
    return path


def _run_bad(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    return err


def test_the_command_polishes_with_the_exact_hessian_by_default():
    from problems.smooth.__main__ import _parser
    assert _parser().parse_args(["in.h5"]).polish == "exact"
    assert _parser().parse_args(["in.h5", "--polish", "none"]).polish == "none"
    from problems.smooth.smoother import SmoothOptions
    assert SmoothOptions().polish is None              # the library's default: no polish


def test_no_fill_foot_gaps_reaches_the_smoother(tmp_path, monkeypatch):
    """The command passes the gap fill's switch to SmoothOptions: on by default (the library's
    default), off with --no-fill-foot-gaps; and --end-frames N (default 0) as end_frames (the
    solve itself is stopped at once)."""
    import problems.smooth.__main__ as cli
    from problems.smooth.smoother import SmoothOptions

    seen = []

    class _Stop(Exception):
        pass

    def stop(motion, options, progress=None):
        seen.append((options.fill_foot_gaps, options.end_frames))
        raise _Stop

    monkeypatch.setattr(cli, "smooth_motion", stop)
    path = _clip(tmp_path, 20)
    for extra in ([], ["--no-fill-foot-gaps"], ["--end-frames", "2"]):
        with pytest.raises(_Stop):
            main([str(path), "--out", str(tmp_path / "out.h5"), *extra])
    default = SmoothOptions()
    assert seen == [(default.fill_foot_gaps, 0), (False, 0), (True, 2)] and default.fill_foot_gaps is True
    assert default.end_frames == 0                     # --end-frames: a measured option, off by default
    assert not (tmp_path / "out.h5").exists()


def test_bad_input_exit_2_nothing_written(tmp_path, capsys):
    out = tmp_path / "out.h5"
    _run_bad(capsys, [str(tmp_path / "missing.h5"), "--out", str(out)])
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    assert "not an HDF5 file" in _run_bad(capsys, [str(junk), "--out", str(out)])
    assert "too short" in _run_bad(capsys, [str(_clip(tmp_path, 3)), "--out", str(out)])
    keep = np.zeros((20, 22), bool)
    keep[:3] = True
    assert "too sparse" in _run_bad(capsys, [str(_clip(tmp_path, 20, "sparse.h5", keep)), "--out", str(out)])
    assert "--rate" in _run_bad(capsys, [str(_clip(tmp_path, 8)), "--rate", "-5", "--out", str(out)])
    assert "--threads" in _run_bad(capsys, [str(tmp_path / "in.h5"), "--threads", "0", "--out", str(out)])
    assert "--polish-iterations" in _run_bad(capsys, [str(tmp_path / "in.h5"), "--polish", "exact",
                                                      "--polish-iterations", "0", "--out", str(out)])
    assert "--continuation-iterations" in _run_bad(capsys, [str(tmp_path / "in.h5"), "--continuation-iterations", "0",
                                                            "--out", str(out)])
    assert "is a directory" in _run_bad(capsys, [str(tmp_path / "in.h5"), "--out", str(tmp_path)])
    assert "overwrite the input" in _run_bad(capsys, [str(tmp_path / "in.h5"), "--out", str(tmp_path / "in.h5")])
    (tmp_path / "file").write_text("")
    assert "not a directory" in _run_bad(capsys, [str(tmp_path / "in.h5"), "--out", str(out),
                                                  "--plots", str(tmp_path / "file")])
    (tmp_path / "file").unlink()
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.h5", "junk.h5", "sparse.h5"]


FRAMES = 10           # the fewest problems.contact takes


@pytest.mark.slow
def test_format_round_trip_and_failed_status(tmp_path, capsys):
    source = _clip(tmp_path, FRAMES)
    out = tmp_path / "out.h5"
    # 3 iterations (and no polish: the command's default polish is exact) cannot converge:
    # written, status failed, exit 1
    assert main([str(source), "--out", str(out), "--rate", "30", "--max-iterations", "3", "--polish", "none",
                 "--continuation-iterations", "2", "--baselines"]) == 1
    err = capsys.readouterr().err
    assert f"stage 1: 30 Hz, {FRAMES} frames" in err
    scores = json.loads(out.with_suffix(".scores.json").read_text())       # strict JSON: n/a is null
    assert sorted(scores) == ["butterworth", "gcv_spline", "moving_average", "smoother"]
    assert scores["smoother"]["plane"] == "estimated" and scores["smoother"]["float_sole_mm"] is not None
    assert scores["butterworth"]["ground_angle_deg"] is None and scores["butterworth"]["mpjpe_mm"] > 0
    motion = read_motion(out)
    assert motion.fps == 30 and motion.n_frames == FRAMES and len(motion.names) == 22
    assert np.all(np.isfinite(motion.positions))
    with h5py.File(out) as f:
        g = f["smooth"]
        assert g.attrs["status"] == "failed" and "Maximum_Iterations" in g.attrs["reason"]
        assert g["q"].shape == (FRAMES, 35) and g["joint_torques"].shape == (FRAMES, 23)
        assert g["grf/left"].shape == (FRAMES, 3) and g["cop/right"].shape == (FRAMES, 3)
        assert abs(np.linalg.norm(g["ground_normal"][()]) - 1) < 1e-9
        assert set(g["energy"].attrs) >= {"data", "root", "torque_smooth", "slide", "penetration", "gravity"}
        # one stage, solved twice: the continuation pass with flatter contact gates at
        # --continuation-iterations 2, then at the defaults at 3 (SmoothOptions.continuation_zeta)
        assert list(g["stages/iterations"][()]) == [2 + 3]
    # the output is an input of problems.contact and of the smoother itself
    from problems.contact.__main__ import main as contact_main
    assert contact_main([str(out), "--out", str(tmp_path / "contact.h5"), "--quiet"]) == 0
    assert (tmp_path / "contact.h5").stat().st_size > 0
    # ... and of the smoother: what its CLI does with a file before the solve (which does not
    # depend on the file: read, plausibility, the smoother's input check, its kinematic fit);
    # running the whole CLI on it again cost two more stage builds (15-20 s under load)
    from problems.mocap.kinematic_fit import fit_motion
    from problems.mocap.plausibility import check_motion
    from problems.smooth.smoother import INIT_SMOOTHNESS_S, check_input
    back = read_motion(out)
    check_motion(back, "smooth", out)
    check_input(back)
    fit = fit_motion(back, smoothness=INIT_SMOOTHNESS_S)
    assert fit.q.shape == (FRAMES, 35) and np.all(np.isfinite(fit.q))
