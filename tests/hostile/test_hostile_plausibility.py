"""Files that parse but cannot be a body (issue 14 item 3): refused (exit 2, one line) or
reported ``failed`` with the reason, never ``solved``; and no real file is refused."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import h5py
import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion, write_motion
from problems.mocap.plausibility import (MAX_FIT_RMS_M, ImplausibleMotion, check_keypoints, check_motion,
                                         fit_problem, segment_ratios)

DATA = Path(__file__).resolve().parents[1] / "data"
FORMATS = DATA / "formats"


def _write(path: Path, positions: np.ndarray, names: list[str], fps: float = 30.0) -> Path:
    with h5py.File(path, "w") as f:
        f.attrs.update(format="motion", version=1, fps=fps, up=[0.0, 0.0, 1.0], source="test")
        f["joints/positions"] = positions
        f["joints/names"] = np.array(names, dtype=h5py.string_dtype())
    return path


def _walk(frames: int = 40) -> Motion:
    m = read_motion(DATA / "deepmimic_walk.h5")
    return Motion(m.fps, m.up, m.source, m.names, m.positions[:frames], m.confidence[:frames], m.subject)


def _run(module: str, argv: list[str]) -> tuple[int, str, str]:
    import importlib

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = importlib.import_module(module).main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def _refused(code: int, err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (code, err)
    for word in words:
        assert word in lines[0], lines[0]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("implausible")
    walk = _walk()
    return {
        "two_hips": _write(d / "two_hips.h5", np.random.default_rng(0).normal(size=(5, 2, 3)), ["l_hip", "r_hip"]),
        "two_hips_long": _write(d / "two_hips_long.h5", np.random.default_rng(0).normal(size=(40, 2, 3)),
                                ["l_hip", "r_hip"]),
        "huge": _write(d / "huge.h5", walk.positions + 1e12, list(walk.names)),
        "ten_times": _write(d / "ten_times.h5", walk.positions * 10, list(walk.names)),
        "millimetres": _write(d / "millimetres.h5", walk.positions * 1000, list(walk.names)),
        "one_frame": _write(d / "one_frame.h5", walk.positions[:1], list(walk.names)),
        "fps_1e9": _write(d / "fps_1e9.h5", walk.positions, list(walk.names), fps=1e9),
    }


@pytest.mark.parametrize("name, words", [("two_hips", ["5 frame(s)"]), ("two_hips_long", ["needs a lower body"]),
                                         ("huge", ["1e+12 m"]), ("ten_times", ["de Leva"]),
                                         ("millimetres", ["993.33 x de Leva"]), ("one_frame", ["1 frame(s)"]),
                                         ("fps_1e9", ["1e+09 Hz"])])
def test_contact_refuses_what_cannot_be_a_body(files, tmp_path, name, words):
    out = tmp_path / "c.h5"
    code, _, err = _run("problems.contact.estimation", [str(files[name]), "--out", str(out), "--quiet"])
    _refused(code, err, str(files[name]), *words)
    assert not out.exists()


@pytest.mark.parametrize("name", ["two_hips", "two_hips_long", "huge", "ten_times", "one_frame", "fps_1e9"])
def test_kinematic_fit_refuses_what_cannot_be_a_body(files, name):
    _refused(*_run("problems.mocap.kinematic_fit", [str(files[name])])[::2])


@pytest.mark.parametrize("name", ["two_hips_long", "huge", "ten_times", "fps_1e9"])
def test_smooth_refuses_what_cannot_be_a_body(files, tmp_path, name):
    out = tmp_path / "s.h5"
    _refused(*_run("problems.smooth.__main__", [str(files[name]), "--out", str(out)])[::2])
    assert not out.exists()


@pytest.fixture(scope="module")
def random_legs(tmp_path_factory) -> Path:
    """A lower body at random positions: it passes the joint and segment checks (random
    segment lengths of 0.3-0.7 m) but no body fits it."""
    d = tmp_path_factory.mktemp("random")
    p = np.random.default_rng(1).uniform(-0.4, 0.4, size=(20, 6, 3)) + [0.0, 0.0, 0.9]
    path = _write(d / "random_legs.h5", p, ["l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle"])
    check_motion(read_motion(path), "contact")
    return path


@pytest.mark.slow
def test_contact_reports_a_fit_it_cannot_trust_as_failed_with_the_reason(random_legs, tmp_path):
    out = tmp_path / "c.h5"
    code, stdout, _ = _run("problems.contact.estimation", [str(random_legs), "--out", str(out), "--quiet"])
    assert code == 1 and "status        failed" in stdout and "kinematic fit RMS" in stdout
    with h5py.File(out) as f:
        assert f.attrs["status"] == "failed"
        assert f.attrs["fit_rms_m"] > MAX_FIT_RMS_M
        assert "body model cannot follow these joints" in f.attrs["status_reason"]


@pytest.mark.slow
def test_kinematic_fit_reports_the_fit_it_cannot_trust(random_legs):
    code, _, err = _run("problems.mocap.kinematic_fit", [str(random_legs)])
    assert code == 1 and "failed: kinematic fit RMS" in err


def test_fit_problem_threshold():
    assert fit_problem(0.0169) is None                   # the OpenSim walk's fit (python -m problems.kinematic_fit)
    assert "486 mm" in fit_problem(0.486)                 # the two-hip file
    assert fit_problem(float("nan")) is not None


def test_walking2_over_all_frames_is_refused_for_contact():
    """walking2.c3d over all frames (every 5th): hips, knees and ankles are seen only in
    frames 423-836 of 1249, so contact over the whole clip would explain mostly invented legs
    (it reported 'solved' with 30 % explained); the converter's --frames 423:837 passes."""
    from problems.mocap.formats.conversion import Options, read_input

    motion = read_input(FORMATS / "walking2.c3d", Options(markerset=str(FORMATS / "walking2_markerset.toml"),
                                                          frames=slice(None, None, 5)))
    with pytest.raises(ImplausibleMotion, match=r"present in only \d+ of 250 frames"):
        check_motion(motion, "contact")
    trimmed = read_input(FORMATS / "walking2.c3d", Options(markerset=str(FORMATS / "walking2_markerset.toml"),
                                                           frames=slice(423, 837, 5)))
    check_motion(trimmed, "contact")


@pytest.mark.parametrize("name", ["deepmimic_walk", "deepmimic_run", "deepmimic_jump", "opensim_gait2354_walk"])
def test_real_files_are_bodies(name):
    motion = read_motion(DATA / f"{name}.h5")
    for task in ("fit", "contact", "smooth"):
        check_motion(motion, task)
    assert all(0.5 < r < 1.6 for r in segment_ratios(motion).values())


def test_keypoint_checks(tmp_path):
    from hostile_files import base_keypoints

    kp = base_keypoints()
    check_keypoints(kp)
    fast = type(kp)(1e9, kp.image_size, kp.names, kp.positions, camera=kp.camera)
    with pytest.raises(ImplausibleMotion, match="1e\\+09 Hz"):
        check_keypoints(fast, "kp.h5")
    far = type(kp)(kp.fps, kp.image_size, kp.names, np.asarray(kp.positions) * 1e12, camera=kp.camera)
    with pytest.raises(ImplausibleMotion, match="image sizes"):
        check_keypoints(far)
    one = type(kp)(kp.fps, kp.image_size, kp.names, np.asarray(kp.positions)[:1], camera=kp.camera)
    with pytest.raises(ImplausibleMotion, match="1 frame"):
        check_keypoints(one)


def test_converted_real_files_are_bodies(tmp_path):
    """The converters' outputs of the shared format files pass (no false refusal)."""
    from problems.mocap.formats.conversion import Options, read_input

    cases = {"bvh": (FORMATS / "cmu_12_01_walk.bvh", Options()),
             "trc": (FORMATS / "subject01_walk1.trc", Options(static=FORMATS / "subject01_static.trc")),
             "c3d": (FORMATS / "walking2.c3d", Options(markerset=str(FORMATS / "walking2_markerset.toml"),
                                                       frames=slice(423, 837, 5)))}
    for name, (path, options) in cases.items():
        motion = read_input(path, options)
        check_motion(motion, "contact")
        write_motion(tmp_path / f"{name}.h5", motion)


def _without(motion: Motion, parts: tuple[str, ...]) -> Motion:
    """``motion`` with every joint whose name ends in one of ``parts`` removed (absent, not NaN)."""
    keep = [i for i, n in enumerate(motion.names) if not n.endswith(parts)]
    return Motion(motion.fps, motion.up, motion.source, tuple(motion.names[i] for i in keep),
                  motion.positions[:, keep], motion.confidence[:, keep], motion.subject)


def test_smooth_takes_a_track_without_feet_and_contact_does_not():
    """Issue 12 item 2: a track that never has feet (no foot columns at all) is smoothed (the
    smoother places the feet); contact estimation still needs them (its contacts are the feet)."""
    no_feet = _without(_walk(), ("_ankle", "_heel", "_toe", "_mtp"))
    assert not any(n.endswith(("_ankle", "_heel", "_toe", "_mtp")) for n in no_feet.names)
    check_motion(no_feet, "smooth")
    with pytest.raises(ImplausibleMotion, match="contact needs a lower body"):
        check_motion(no_feet, "contact")


def test_smooth_still_needs_the_legs():
    with pytest.raises(ImplausibleMotion, match=r"smooth needs legs \(hips and knees\); missing l_knee, r_knee"):
        check_motion(_without(_walk(), ("_knee",)), "smooth")


@pytest.mark.slow
def test_the_smooth_cli_writes_all_22_joints_for_a_track_without_feet(tmp_path):
    """The CLI end to end on 12 frames without any foot column: not refused (exit 0 or 1, the
    two-iteration solve is not certified), and out.h5 has every joint incl. both feet, finite."""
    path = tmp_path / "no_feet.h5"
    write_motion(path, _without(_walk(12), ("_ankle", "_heel", "_toe", "_mtp")))
    out = tmp_path / "s.h5"
    code, _, err = _run("problems.smooth.__main__", [str(path), "--out", str(out), "--rate", "30",
                                                     "--max-iterations", "2", "--threads", "1"])
    assert code in (0, 1), err
    smoothed = read_motion(out)
    assert len(smoothed.names) == 22 and {"l_heel", "r_toe", "l_ankle", "r_mtp"} <= set(smoothed.names)
    assert np.isfinite(smoothed.positions).all()
