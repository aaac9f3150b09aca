"""The motion file (FORMATS.md v1): reading the shared data, validation with one-line
errors, defaults, and write/read round trips. Bad files are small HDF5 files written with
h5py directly (not with write_motion) into tmp_path."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from problems.mocap import motion as mo
from problems.mocap import motion_file
from problems.mocap.motion import JOINT_NAMES, Motion, MotionError, MotionFileError, Subject
from problems.mocap.motion_file import read_motion, write_motion

# shared/ lies beside the repository (the work tree and CI's clone alike)
DATA = Path(__file__).resolve().parents[1] / "data"  # copies of the shared motion files (see its README)

T, NAMES = 5, ("pelvis", "l_knee", "r_knee")


def make_file(path, mutate=None, *, grf=True):
    """A small valid motion file; ``mutate(f)`` edits it before it is closed."""
    rng = np.random.default_rng(0)
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "motion"
        f.attrs["version"] = 1
        f.attrs["fps"] = 50.0
        f.attrs["up"] = np.array([0.0, 0.0, 1.0])
        f.attrs["source"] = "test fixture"
        p = rng.normal(size=(T, len(NAMES), 3))
        p[1, 2] = np.nan                          # one missing point
        p[3] = np.nan                             # one missing frame
        f["joints/positions"] = p
        f["joints/names"] = np.array(NAMES, dtype=h5py.string_dtype())
        s = f.create_group("subject")
        s.attrs["mass_kg"] = 60.0
        s.attrs["height_m"] = 1.7
        s.attrs["sex"] = "female"
        if grf:
            for side in ("left", "right"):
                f[f"reference/grf/{side}/force"] = rng.normal(size=(T, 3))
                cop = rng.normal(size=(T, 3))
                cop[0] = np.nan
                f[f"reference/grf/{side}/cop"] = cop
            g = f.create_group("reference/ground")
            g.attrs["normal"] = np.array([0.0, 0.0, 1.0])
            g.attrs["offset"] = -0.01
        if mutate is not None:
            mutate(f)
    return path


def replace(path_in_file, value):
    def mutate(f):
        del f[path_in_file]
        f[path_in_file] = value
    return mutate


def set_attr(obj_path, key, value):
    def mutate(f):
        f[obj_path].attrs[key] = value
    return mutate


def del_attr(obj_path, key):
    def mutate(f):
        del f[obj_path].attrs[key]
    return mutate


def delete(path_in_file):
    def mutate(f):
        del f[path_in_file]
    return mutate


def all_nan(f):
    del f["joints/positions"]
    f["joints/positions"] = np.full((T, 3, 3), np.nan)


def with_inf(f):
    p = f["joints/positions"][()]
    p[2, 0, 1] = np.inf
    replace("joints/positions", p)(f)


def partial_nan(f):
    p = f["joints/positions"][()]
    p[4, 1, 0] = np.nan
    replace("joints/positions", p)(f)


def confidence(values):
    def mutate(f):
        c = np.full((T, 3), 0.5)
        c[0, 0] = values
        f["joints/confidence"] = c
    return mutate


BAD = [
    (set_attr("/", "format", "gait"), "format is 'gait', expected 'motion'"),
    (del_attr("/", "format"), "no root attribute 'format'"),
    (set_attr("/", "version", 2), "unsupported version 2"),
    (set_attr("/", "version", "one"), "unsupported version 'one'"),
    (del_attr("/", "version"), "missing root attribute 'version'"),
    (delete("joints/positions"), "missing dataset /joints/positions"),
    (delete("joints/names"), "missing dataset /joints/names"),
    (replace("joints/positions", np.zeros((T, 3))), "must have shape (T, J, 3), got (5, 3)"),
    (replace("joints/positions", np.zeros((T, 3, 2))), "must have shape (T, J, 3), got (5, 3, 2)"),
    (replace("joints/names", np.array(NAMES[:2], dtype=h5py.string_dtype())), "has 2 names but /joints/positions has 3 joints"),
    (replace("joints/names", np.arange(3)), "/joints/names must be a 1-D array of strings"),
    (lambda f: f.create_dataset("joints/confidence", data=np.ones((T, 4))),
     "/joints/confidence must have shape (T, J) = (5, 3), got (5, 4)"),
    (set_attr("/", "fps", np.nan), "fps must be a positive finite number"),
    (set_attr("/", "fps", np.inf), "fps must be a positive finite number"),
    (set_attr("/", "fps", 0.0), "fps must be a positive finite number, got 0.0"),
    (set_attr("/", "fps", -30.0), "fps must be a positive finite number"),
    (set_attr("/", "fps", "fast"), "fps must be a positive finite number, got 'fast'"),
    (del_attr("/", "fps"), "missing root attribute 'fps'"),
    (replace("joints/names", np.array(["pelvis", "l_finger", "tail"], dtype=h5py.string_dtype())),
     "unknown joint names 'l_finger', 'tail'"),
    (replace("joints/names", np.array(["pelvis", "l_knee", "l_knee"], dtype=h5py.string_dtype())),
     "duplicate joint names 'l_knee'"),
    (all_nan, "no usable frame: all 5 frames of /joints/positions are missing"),
    (replace("joints/positions", np.zeros((0, 3, 3))), "no usable frame"),
    (with_inf, "/joints/positions has 1 infinite value(s) (first at index (2, 0, 1))"),
    (partial_nan, "frame 4 joint 'l_knee' has some but not all coordinates NaN"),
    (confidence(1.5), "/joints/confidence must lie in 0..1 where a position is present, got 1.5 at frame 0 joint 'pelvis'"),
    (confidence(-0.1), "must lie in 0..1"),
    (confidence(np.nan), "must lie in 0..1"),
    (set_attr("subject", "mass_kg", -70.0), "/subject mass_kg must be a positive finite number, got -70.0"),
    (set_attr("subject", "height_m", 0.0), "/subject height_m must be a positive finite number"),
    (set_attr("subject", "mass_kg", "heavy"), "/subject mass_kg must be a positive finite number, got 'heavy'"),
    (set_attr("subject", "sex", "other"), "/subject sex must be 'male' or 'female', got 'other'"),
    (delete("reference/grf/left/cop"), "/reference/grf/left lacks the dataset 'cop'"),
    (replace("reference/grf/right/force", np.zeros((T - 1, 3))), "/reference/grf/right/force must have shape (T, 3) = (5, 3), got (4, 3)"),
    (replace("reference/grf/left/force", np.full((T, 3), np.inf)), "/reference/grf/left/force has 15 infinite value(s)"),
    (lambda f: f.create_dataset("reference/grf/middle/force", data=np.zeros((T, 3))), "unknown group 'middle'"),
    (lambda f: f.create_dataset("reference/grf/left/moment", data=np.zeros((T, 3))), "unknown entries ['moment']"),
    (set_attr("reference/ground", "normal", np.array([0.0, 0.0, 2.0])), "/reference/ground normal must be a finite unit 3-vector"),
    (set_attr("reference/ground", "normal", np.array([0.0, 1.0])), "/reference/ground normal must be a finite unit 3-vector"),
    (del_attr("reference/ground", "offset"), "/reference/ground lacks the attribute 'offset'"),
    (set_attr("reference/ground", "offset", np.nan), "/reference/ground offset must be a finite number, got nan"),
    (lambda f: f.create_dataset("reference/joints/positions", data=np.zeros((T, 2, 3))),
     "/reference/joints/positions must have the shape of /joints/positions (5, 3, 3), got (5, 2, 3)"),
    (set_attr("/", "up", np.zeros(3)), "up must be a finite non-zero 3-vector"),
    (lambda f: (f.__delitem__("joints/positions"), f.create_group("joints/positions")),
     "/joints/positions must be a dataset, found a group"),
]


@pytest.mark.parametrize("mutate, message", BAD, ids=[m for _, m in BAD])
def test_bad_file_one_line_error_naming_file_and_problem(tmp_path, mutate, message):
    path = make_file(tmp_path / "bad.h5", mutate)
    with pytest.raises(MotionFileError) as info:
        read_motion(path)
    text = str(info.value)
    assert isinstance(info.value, ValueError)
    assert "\n" not in text
    assert text.startswith(f"{path}: ")
    assert message in text, text
    assert info.value.path == str(path)


def test_missing_directory_and_not_hdf5(tmp_path):
    cases = {tmp_path / "none.h5": "no such file", tmp_path: "is a directory"}
    text_file = tmp_path / "notes.h5"
    text_file.write_text("not hdf5\n")
    cases[text_file] = "not an HDF5 file"
    for path, message in cases.items():
        with pytest.raises(MotionFileError, match=message) as info:
            read_motion(path)
        assert str(info.value) == f"{path}: {message}" or message in str(info.value)
        assert "\n" not in str(info.value)


def test_truncated_file(tmp_path):
    path = make_file(tmp_path / "cut.h5")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(MotionFileError) as info:
        read_motion(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


def test_valid_fixture_reads(tmp_path):
    m = read_motion(make_file(tmp_path / "ok.h5"))
    assert m.fps == 50.0 and m.source == "test fixture"
    np.testing.assert_array_equal(m.up, [0, 0, 1])
    assert m.names == NAMES
    assert m.positions.shape == (T, 3, 3) and m.confidence.shape == (T, 3)
    np.testing.assert_allclose(m.t, [0, 0.02, 0.04, 0.06, 0.08])
    # confidence absent: 1 where present, 0 where missing
    expected = np.ones((T, 3))
    expected[1, 2] = 0
    expected[3] = 0
    np.testing.assert_array_equal(m.confidence, expected)
    assert m.subject == Subject(60.0, 1.7, "female", True, ())
    assert set(m.reference_grf) == {"left", "right"}
    assert m.reference_grf["left"]["force"].shape == (T, 3)
    assert np.isnan(m.reference_grf["left"]["cop"][0]).all()
    np.testing.assert_array_equal(m.reference_ground[0], [0, 0, 1])
    assert m.reference_ground[1] == -0.01
    assert m.reference_positions is None
    # joint access: present, missing from the file (NaN), not in the vocabulary (KeyError)
    np.testing.assert_array_equal(m.joint("l_knee"), m.positions[:, 1])
    assert m.joint("head").shape == (T, 3) and np.isnan(m.joint("head")).all()
    with pytest.raises(KeyError, match="l_finger"):
        m.joint("l_finger")
    assert not m.positions.flags.writeable


def test_defaults_without_subject_and_optional_parts(tmp_path):
    def strip(f):
        del f["subject"]
        del f["reference"]
        del f.attrs["up"]
        del f.attrs["source"]
    m = read_motion(make_file(tmp_path / "bare.h5", strip))
    assert m.subject == Subject(70.0, 1.75, "male", False, ("mass_kg", "height_m", "sex"))
    assert (mo.DEFAULT_MASS_KG, mo.DEFAULT_HEIGHT_M, mo.DEFAULT_SEX) == (70.0, 1.75, "male")
    assert m.reference_grf is None and m.reference_ground is None and m.reference_positions is None
    np.testing.assert_array_equal(m.up, [0, 0, 1])
    assert m.source == ""
    part = read_motion(make_file(tmp_path / "part.h5", del_attr("subject", "sex")))
    assert part.subject == Subject(60.0, 1.7, "male", True, ("sex",))


def test_confidence_names_and_dtypes_accepted(tmp_path):
    def mutate(f):
        c = np.linspace(0, 1, T * 3).reshape(T, 3)
        c[3] = 7.0                                    # ignored: frame 3 is missing
        f["joints/confidence"] = c
        replace("joints/names", np.array([b"r_knee", b"pelvis", b"l_knee"], dtype="S6"))(f)
        replace("joints/positions", f["joints/positions"][()].astype(np.float32))(f)
        f.attrs["version"] = np.int32(1)
        f.attrs["fps"] = 50                           # an integer rate
        f.attrs["up"] = np.array([0.0, 0.0, 2.0])     # normalised on reading
    m = read_motion(make_file(tmp_path / "v.h5", mutate))
    assert m.names == ("r_knee", "pelvis", "l_knee")
    assert m.positions.dtype == np.float64 and m.fps == 50.0
    np.testing.assert_array_equal(m.up, [0, 0, 1])
    c = np.linspace(0, 1, T * 3).reshape(T, 3)
    c[3] = 0.0
    c[1, 2] = 0.0
    np.testing.assert_allclose(m.confidence, c)


def test_motion_built_in_memory_is_validated():
    good = dict(fps=30.0, up=[0, 0, 1], source="", names=("pelvis",), positions=np.zeros((2, 1, 3)))
    assert Motion(**good).subject.from_file is False
    with pytest.raises(MotionError, match="unknown joint names 'hips'"):
        Motion(**{**good, "names": ("hips",)})
    with pytest.raises(MotionError, match="fps"):
        Motion(**{**good, "fps": float("nan")})
    with pytest.raises(MotionError, match="sex"):
        Subject(70.0, 1.8, "unknown")


# -- the shared data -----------------------------------------------------------------------
REAL = {
    # file: (frames, fps, joints, mass, height, duration, grf, ground offset)
    "deepmimic_walk.h5": (191, 30.0, 22, 45.0, 1.619, 6.333, False, 0.0),
    "deepmimic_run.h5": (121, 30.0, 22, 45.0, 1.619, 4.000, False, 0.0),
    "deepmimic_jump.h5": (107, 60.0, 22, 45.0, 1.619, 1.767, False, 0.0),
    "opensim_gait2354_walk.h5": (73, 60.0, 17, 72.6, 1.832, 1.200, True, -0.0075),
}


@pytest.mark.parametrize("name", sorted(REAL))
def test_shared_data_files(name):
    frames, fps, joints, mass, height, duration, has_grf, offset = REAL[name]
    m = read_motion(DATA / name)
    assert m.positions.shape == (frames, joints, 3)
    assert m.fps == fps
    assert (m.n_frames - 1) / m.fps == pytest.approx(duration, abs=5e-4)
    assert m.t[-1] == pytest.approx(duration, abs=5e-4)
    assert m.subject.mass_kg == pytest.approx(mass, abs=1e-3)
    assert m.subject.height_m == pytest.approx(height, abs=5e-4)
    assert m.subject.from_file and m.subject.defaulted == ("sex",) and m.subject.sex == "male"
    np.testing.assert_array_equal(m.up, [0, 0, 1])
    assert m.present.all()                     # no NaN in these files
    np.testing.assert_array_equal(m.confidence, 1.0)
    np.testing.assert_array_equal(m.reference_ground[0], [0, 0, 1])
    assert m.reference_ground[1] == pytest.approx(offset, abs=1e-12)
    assert (m.reference_grf is not None) == has_grf
    assert m.reference_positions is None
    assert set(m.names) <= set(JOINT_NAMES)
    # a walking body: head well above the feet, pelvis at about half the height
    z_head = np.nanmedian(m.joint("head")[:, 2])
    z_pelvis = np.nanmedian(m.joint("pelvis")[:, 2])
    assert 0.85 * height < z_head - offset < 1.05 * height
    assert 0.4 * height < z_pelvis - offset < 0.65 * height


def test_opensim_file_details():
    m = read_motion(DATA / "opensim_gait2354_walk.h5")
    assert not {"neck", "l_elbow", "r_elbow", "l_wrist", "r_wrist"} & set(m.names)
    assert np.isnan(m.joint("neck")).all()
    assert m.reference_attrs["belt_speed_mps"] == pytest.approx(1.1275, abs=1e-3)
    weight = m.subject.mass_kg * 9.81
    # data README: peak vertical GRF 1.10 BW left, 1.08 BW right
    assert m.reference_grf["left"]["force"][:, 2].max() / weight == pytest.approx(1.10, abs=0.006)
    assert m.reference_grf["right"]["force"][:, 2].max() / weight == pytest.approx(1.08, abs=0.006)
    cop = m.reference_grf["right"]["cop"]
    assert np.isnan(cop).any() and np.nanmax(np.abs(cop[:, 2] + 0.0075)) < 1e-9


# -- writing -------------------------------------------------------------------------------
def _same(a, b):
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


def _assert_same_motion(a: Motion, b: Motion):
    assert a.fps == b.fps and a.source == b.source and a.names == b.names and a.subject == b.subject
    assert _same(a.up, b.up) and _same(a.positions, b.positions) and _same(a.confidence, b.confidence)
    assert (a.reference_grf is None) == (b.reference_grf is None)
    if a.reference_grf is not None:
        assert set(a.reference_grf) == set(b.reference_grf)
        for side in a.reference_grf:
            for key in ("force", "cop"):
                assert _same(a.reference_grf[side][key], b.reference_grf[side][key])
    assert (a.reference_ground is None) == (b.reference_ground is None)
    if a.reference_ground is not None:
        assert _same(a.reference_ground[0], b.reference_ground[0]) and a.reference_ground[1] == b.reference_ground[1]
    assert (a.reference_positions is None) == (b.reference_positions is None)
    if a.reference_positions is not None:
        assert _same(a.reference_positions, b.reference_positions)
    assert dict(a.reference_attrs) == dict(b.reference_attrs)


@pytest.mark.parametrize("name", sorted(REAL))
def test_round_trip_shared_data(tmp_path, name):
    m = read_motion(DATA / name)
    out = tmp_path / "sub" / name
    write_motion(out, m)
    _assert_same_motion(m, read_motion(out))
    with h5py.File(out) as f, h5py.File(DATA / name) as g:
        assert set(f["subject"].attrs) == set(g["subject"].attrs)     # no invented sex
        assert ("joints/confidence" in f) == ("joints/confidence" in g)
    assert sorted(p.name for p in out.parent.iterdir()) == [name]


def test_round_trip_confidence_defaults_and_clean_positions(tmp_path):
    def mutate(f):
        f["joints/confidence"] = np.full((T, 3), 0.25)
        f["reference/joints/positions"] = np.zeros((T, 3, 3))
        f["reference"].attrs["note"] = "clean copy"
        del f["subject"]
    m = read_motion(make_file(tmp_path / "in.h5", mutate))
    write_motion(tmp_path / "out.h5", m)
    back = read_motion(tmp_path / "out.h5")
    _assert_same_motion(m, back)
    assert back.subject.from_file is False
    with h5py.File(tmp_path / "out.h5") as f:
        assert "subject" not in f and f.attrs["format"] == "motion" and f.attrs["version"] == 1


def test_write_is_atomic(tmp_path):
    target = make_file(tmp_path / "keep.h5")
    before = target.read_bytes()
    m = read_motion(target)
    broken = Motion(m.fps, m.up, m.source, m.names, m.positions, reference_attrs={"bad": object()})
    with pytest.raises(TypeError):
        write_motion(target, broken)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.h5"]


def test_cli_summary_and_errors(tmp_path, capsys):
    good = make_file(tmp_path / "good.h5")
    bad = make_file(tmp_path / "bad.h5", set_attr("/", "fps", -1.0))
    assert motion_file.main([str(good)]) == 0
    assert "5 frames at 50 Hz" in capsys.readouterr().out
    assert motion_file.main([str(good), str(bad)]) == 2
    captured = capsys.readouterr()
    assert captured.err.strip().count("\n") == 0
    assert captured.err.startswith(f"error: {bad}: fps must be a positive finite number")


def test_root_relative_flag(tmp_path):
    """FORMATS.md root attribute ``root_relative``: absent = false, read and written back,
    and a non-boolean value is a one-line error."""
    plain = read_motion(make_file(tmp_path / "plain.h5"))
    assert plain.root_relative is False
    flagged = read_motion(make_file(tmp_path / "flag.h5", set_attr("/", "root_relative", True)))
    assert flagged.root_relative is True
    write_motion(tmp_path / "back.h5", flagged)
    assert read_motion(tmp_path / "back.h5").root_relative is True
    with h5py.File(tmp_path / "back.h5") as f:
        assert bool(f.attrs["root_relative"]) is True
    with pytest.raises(MotionFileError, match="bad.h5: root attribute 'root_relative' must be a boolean"):
        read_motion(make_file(tmp_path / "bad.h5", set_attr("/", "root_relative", "yes")))
    with pytest.raises(MotionError, match="root_relative must be a boolean"):
        Motion(50.0, (0, 0, 1), "", ("pelvis",), np.zeros((2, 1, 3)), root_relative="yes")
