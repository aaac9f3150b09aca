"""``python -m problems.convert``: help, the writers back, and bad input (one line, exit 2,
nothing written)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from problems.convert import main
from problems.mocap.formats.trc import read_trc
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).parents[1] / "data"
F = DATA / "formats"


def test_help_lists_the_formats_and_options():
    out = subprocess.run([sys.executable, "-m", "problems.convert", "--help"], capture_output=True, text=True,
                         check=True).stdout
    for word in (".trc", ".c3d", ".bvh", ".json", ".h5", "--static", "--markerset", "--units", "--up", "--grf",
                 "--belt-speed", "gait2354", "plugin_gait_lower"):
        assert word in out, word


def test_trc_with_static_and_grf_to_motion_file(tmp_path, capsys):
    out = tmp_path / "walk.h5"
    assert main([str(F / "subject01_walk1.trc"), str(out), "--static", str(F / "subject01_static.trc"),
                 "--grf", str(F / "subject01_walk1_grf.mot"), "--belt-speed", "1.1275", "--frames", "24:97",
                 "--mass-kg", "72.6", "--height-m", "1.832"]) == 0
    m = read_motion(out)
    assert (m.n_frames, m.fps, m.subject.mass_kg) == (73, 60.0, 72.6)
    assert float(m.reference_attrs["belt_speed_mps"]) == 1.1275
    assert set(m.reference_grf) == {"left", "right"}
    assert "73 frames at 60 Hz" in capsys.readouterr().out


def test_motion_to_trc_for_opensim(tmp_path):
    assert main([str(DATA / "opensim_gait2354_walk.h5"), str(tmp_path / "w.trc")]) == 0
    m, back = read_motion(DATA / "opensim_gait2354_walk.h5"), read_trc(tmp_path / "w.trc")
    assert back.labels == m.names and back.rate == 60.0 and back.up == "y"
    # Y up in the file: (x, y, z)_trc = (x, z, -y)_motion
    np.testing.assert_allclose(back.positions, m.positions[:, :, [0, 2, 1]] * [1, 1, -1], atol=1e-9)


def _bad(tmp_path, capsys, argv):
    out = tmp_path / "out.h5"
    before = set(tmp_path.iterdir())
    with pytest.raises(SystemExit) as exc:
        main([*argv[:1], str(out), *argv[1:]])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert set(tmp_path.iterdir()) == before  # nothing written, no temporary left
    return err


def test_unreadable_file(tmp_path, capsys):
    junk = tmp_path / "junk.trc"
    junk.write_bytes(b"\x00\x01 not a trc")
    assert "not a TRC file" in _bad(tmp_path, capsys, [str(junk)])
    fake = tmp_path / "fake.c3d"
    fake.write_bytes(b"garbage" * 10)
    assert "fake.c3d" in _bad(tmp_path, capsys, [str(fake)])
    assert "no such file" in _bad(tmp_path, capsys, [str(tmp_path / "absent.bvh")])


def test_unknown_extension(tmp_path, capsys):
    odd = tmp_path / "walk.xyz"
    odd.write_text("1 2 3\n")
    assert "unknown input extension '.xyz'" in _bad(tmp_path, capsys, [str(odd)])
    with pytest.raises(SystemExit) as exc:
        main([str(DATA / "opensim_gait2354_walk.h5"), str(tmp_path / "out.fbx")])
    assert exc.value.code == 2 and "unknown output extension" in capsys.readouterr().err
    assert not (tmp_path / "out.fbx").exists()


def test_gait2354_model_set_needs_no_static_trial(tmp_path):
    """The default set for the Gait2354 markers (the scaled model's segments) reads only the
    walk's own markers: the same joint centres with or without the static trial."""
    assert main([str(F / "subject01_walk1.trc"), str(tmp_path / "a.h5")]) == 0
    assert main([str(F / "subject01_walk1.trc"), str(tmp_path / "b.h5"), "--static", str(F / "subject01_static.trc")]) == 0
    a, b = read_motion(tmp_path / "a.h5"), read_motion(tmp_path / "b.h5")
    assert "marker set gait2354" in a.source and a.names == b.names
    np.testing.assert_array_equal(a.positions, b.positions)


def test_marker_set_missing_a_marker(tmp_path, capsys):
    # the landmark rules without --static: the walk has no knee markers
    err = _bad(tmp_path, capsys, [str(F / "subject01_walk1.trc"), "--markerset", "gait2354_landmarks"])
    assert "needs marker 'R.Knee.Lat'" in err and "--static" in err
    lab = tmp_path / "lab.toml"
    lab.write_text('name = "lab"\n[joints]\nr_knee = { rule = "midpoint", markers = ["RKNE", "RMKN"] }\n')
    err = _bad(tmp_path, capsys, [str(F / "subject01_walk1.trc"), "--markerset", str(lab)])
    assert "marker set lab needs marker 'RKNE'" in err
    err = _bad(tmp_path, capsys, [str(F / "walking2.c3d"), "--markerset", "plugin_gait_lower"])
    assert "needs parameter leg_length_mm" in err  # Plug-in Gait's hips need the leg length
    err = _bad(tmp_path, capsys, [str(F / "walking2.c3d"), "--markerset", "plugin_gait_lower", "--param", "leg_length_mm=900"])
    assert "needs marker 'RTHI'" in err


def test_bad_options(tmp_path, capsys):
    assert "--frames" in _bad(tmp_path, capsys, [str(F / "cmu_12_01_walk.bvh"), "--frames", "5"])
    assert "selects no frame" in _bad(tmp_path, capsys, [str(F / "cmu_12_01_walk.bvh"), "--frames", "900:"])
    assert "unknown length unit" in _bad(tmp_path, capsys, [str(F / "cmu_12_01_walk.bvh"), "--units", "furlong"])


@pytest.mark.parametrize("name, word", [("subject01_walk1.trc", "truncated"), ("walking2.c3d", "truncated"),
                                        ("cmu_12_01_walk.bvh", "malformed MOTION")])
def test_truncated_files(tmp_path, capsys, name, word):
    data = (F / name).read_bytes()
    for fraction in (0.3, 0.9):
        cut = tmp_path / name
        cut.write_bytes(data[:int(len(data) * fraction)])
        assert word in _bad(tmp_path, capsys, [str(cut), "--markerset", str(F / "walking2_markerset.toml")]
                            if name.endswith(".c3d") else [str(cut)])


def test_frames_cut_a_motion_file_before_writing(tmp_path):
    assert main([str(DATA / "opensim_gait2354_walk.h5"), str(tmp_path / "cut.h5"), "--frames", "10:40:3"]) == 0
    m, cut = read_motion(DATA / "opensim_gait2354_walk.h5"), read_motion(tmp_path / "cut.h5")
    assert cut.fps == 20.0 and cut.n_frames == 10
    np.testing.assert_array_equal(cut.positions, m.positions[10:40:3])
    np.testing.assert_array_equal(cut.reference_grf["left"]["force"], m.reference_grf["left"]["force"][10:40:3])


def test_options_that_do_not_apply_are_refused(tmp_path, capsys):
    assert "--static do(es) not apply to a .bvh input" in _bad(
        tmp_path, capsys, [str(F / "cmu_12_01_walk.bvh"), "--static", str(F / "subject01_static.trc")])
    assert "--fps do(es) not apply to a .trc input" in _bad(tmp_path, capsys, [str(F / "subject01_walk1.trc"), "--fps", "30"])
