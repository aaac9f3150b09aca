"""Hypothesis strategies for broken motion and keypoint files (issue 14 item 3).

Every generated case starts from a valid file (12 frames of the shared DeepMimic walk, all
22 joints, or its keypoint render through ``problems.track.render``) and applies one
breakage drawn by hypothesis: wrong shapes and dtypes, NaN / inf / huge values, empty,
garbage or truncated HDF5, duplicate, unknown or mis-typed names, fps 0 / negative / 1e9 /
NaN / a string, one or zero frames, broken attributes, confidence, subject and reference
groups, objects of the wrong kind. Each breakage makes the file either unreadable (the
reader must say why in one line) or readable but not a body a task can use (the task CLIs
must refuse it, exit 2); none is a usable input, so no task may run to "solved" on one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import h5py
import numpy as np
from hypothesis import strategies as st

from problems.mocap.keypoints import write_keypoints
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion, write_motion

DATA = Path(__file__).resolve().parents[1] / "data"
BASE_FRAMES = 12


@lru_cache(maxsize=1)
def base_motion() -> Motion:
    m = read_motion(DATA / "deepmimic_walk.h5")
    return Motion(m.fps, m.up, m.source, m.names, m.positions[:BASE_FRAMES], m.confidence[:BASE_FRAMES], m.subject,
                  reference_ground=m.reference_ground)


@lru_cache(maxsize=1)
def base_keypoints():
    from problems.track.render import default_camera, render_keypoints

    m = read_motion(DATA / "deepmimic_walk.h5")
    short = Motion(m.fps, m.up, m.source, m.names, m.positions[:BASE_FRAMES], m.confidence[:BASE_FRAMES], m.subject)
    return render_keypoints(short, default_camera(m), np.random.default_rng(0))


@dataclass(frozen=True)
class Case:
    """One broken file: ``kind`` names the breakage; ``edit(h5file)`` applies it to a copy of
    the valid file, or ``raw(bytes)`` turns the valid file's bytes into the broken ones."""

    kind: str
    edit: Callable[[h5py.File], None] | None = None
    raw: Callable[[bytes], bytes] | None = None
    detail: Any = field(default=None, compare=False)

    def write(self, path: Path, valid: Path) -> Path:
        data = valid.read_bytes()
        if self.raw is not None:
            path.write_bytes(self.raw(data))
        else:
            path.write_bytes(data)
            with h5py.File(path, "a") as f:
                self.edit(f)
        return path

    def __repr__(self) -> str:
        return f"Case({self.kind!r}, {self.detail!r})"


def write_valid_motion(path: Path) -> Path:
    write_motion(path, base_motion())
    return path


def write_valid_keypoints(path: Path) -> Path:
    write_keypoints(path, base_keypoints())
    return path


# -- editing helpers -----------------------------------------------------------------------
def _replace(f: h5py.File, name: str, value: Any) -> None:
    if name in f:
        del f[name]
    f[name] = value


def _set_attr(obj: Any, key: str, value: Any) -> None:
    if value is _DELETE:
        if key in obj.attrs:
            del obj.attrs[key]
    else:
        obj.attrs[key] = value


_DELETE = object()
STRINGS = h5py.string_dtype()
BAD_NUMBERS = (0.0, -30.0, 1e9, 1e-9, float("nan"), float("inf"), float("-inf"), -1e-300)
HUGE = (1e5, 1e12, 1e100, 1e300, 1.7e308)


def _arrays(group: str, dim: int):
    """Breakages of the main dataset ``group``/positions (T, J, dim)."""
    positions = f"{group}/positions"

    def reshape(spec):
        def edit(f):
            T, J = f[positions].shape[:2]
            shape = {"TJ": (T, J), "TJd-1": (T, J, dim - 1), "TJd+1": (T, J, dim + 1), "TJd1": (T, J, dim, 1),
                     "0Jd": (0, J, dim), "T0d": (T, 0, dim), "scalar": (), "vector": (5,),
                     "T(J-1)d": (T, J - 1, dim), "T(J+1)d": (T, J + 1, dim)}[spec]
            _replace(f, positions, np.zeros(shape))
        return Case(f"{group} shape", edit, detail=spec)

    shapes = st.sampled_from(["TJ", "TJd-1", "TJd+1", "TJd1", "0Jd", "T0d", "scalar", "vector", "T(J-1)d",
                              "T(J+1)d"]).map(reshape)

    def dtype(kind):
        def edit(f):
            T, J = f[positions].shape[:2]
            values = {"text": np.array([["x"] * J] * T, dtype=STRINGS),
                      "bytes": np.full((T, J, dim), b"1.0", dtype="S3"),
                      "complex": np.ones((T, J, dim), complex),
                      "compound": np.zeros((T, J), dtype=[("x", float), ("y", float)])}[kind]
            _replace(f, positions, values)
        return Case(f"{group} dtype", edit, detail=kind)

    dtypes = st.sampled_from(["text", "bytes", "complex", "compound"]).map(dtype)

    def values(spec):
        how, count, value, seed = spec

        def edit(f):
            p = np.array(f[positions][()], dtype=float)
            rng = np.random.default_rng(seed)
            if how in ("scale", "offset"):
                with np.errstate(over="ignore"):      # 1.7e308 x 2 m is inf: also a breakage
                    p = p * value if how == "scale" else p + value
            elif how == "all":
                p[...] = value
            else:                      # single coordinates (a NaN in one coordinate is a partial point)
                flat = p.reshape(-1)
                flat[rng.choice(flat.size, size=min(count, flat.size), replace=False)] = value
            _replace(f, positions, p)
        return Case(f"{group} values", edit, detail=spec)

    specs = st.tuples(st.sampled_from(["scale", "offset", "all", "coordinates"]), st.integers(1, 30),
                      st.sampled_from([*HUGE, *(-h for h in HUGE), float("nan"), float("inf"), -float("inf")]),
                      st.integers(0, 2**16))
    specs = specs.filter(lambda s: not (s[0] in ("scale", "offset") and np.isnan(s[2])))
    return st.one_of(shapes, dtypes, specs.map(values))


def _frames(group: str, extra: tuple[str, ...]):
    def keep(n):
        def edit(f):
            for name in (f"{group}/positions", f"{group}/confidence", *extra):
                if name in f:
                    _replace(f, name, f[name][()][:n])
        return Case("frames", edit, detail=n)
    return st.sampled_from([0, 1, 2]).map(keep)


def _names(group: str, vocabulary: tuple[str, ...]):
    names = f"{group}/names"

    def edit_names(spec):
        how, k, word = spec

        def edit(f):
            current = [n.decode() if isinstance(n, bytes) else str(n) for n in f[names][()]]
            j = k % len(current)
            if how == "duplicate":
                current[j] = current[(j + 1) % len(current)]
            elif how == "unknown":
                current[j] = word
            elif how == "drop":
                current = current[:j] + current[j + 1:]
            elif how == "extra":
                current = current + [vocabulary[j % len(vocabulary)]]
            if how == "integers":
                _replace(f, names, np.arange(len(current)))
            elif how == "2d":
                _replace(f, names, np.array([current], dtype=STRINGS))
            elif how == "missing":
                del f[names]
            else:
                _replace(f, names, np.array(current, dtype=STRINGS))
        return Case("names", edit, detail=spec)

    words = st.sampled_from(["tail", "", " pelvis", "PELVIS", "l_finger", "\u00e9paule", "pelvis\x00"])
    return st.tuples(st.sampled_from(["duplicate", "unknown", "drop", "extra", "integers", "2d", "missing"]),
                     st.integers(0, 100), words).map(edit_names)


def _root_attrs(fmt: str):
    def attr(spec):
        key, value = spec
        return Case("root attribute", lambda f: _set_attr(f, key, value), detail=spec)

    fps = st.sampled_from([*BAD_NUMBERS, "thirty", np.array([30.0, 30.0]), _DELETE]).map(lambda v: ("fps", v))
    common = [("format", _DELETE), ("format", "motionx"), ("format", "keypoints" if fmt == "motion" else "motion"),
              ("format", 7), ("version", _DELETE), ("version", 2), ("version", "1"), ("version", 1.5), ("version", True)]
    own = {"motion": [("up", np.zeros(3)), ("up", np.ones(2)), ("up", np.array([np.nan, 0, 1])), ("up", "z"),
                      ("root_relative", "yes"), ("root_relative", 2)],
           "keypoints": [("image_size", np.array([0, 480])), ("image_size", np.array([640.5, 480])),
                         ("image_size", np.array([-640, 480])), ("image_size", _DELETE), ("image_size", "640x480")]}
    other = st.sampled_from(common + own[fmt])
    return st.one_of(fps, other).map(attr)


def _confidence(group: str):
    def conf(spec):
        how, value = spec

        def edit(f):
            p = f[f"{group}/positions"]
            T, J = p.shape[:2]
            if how == "shape":
                _replace(f, f"{group}/confidence", np.ones((T, J + 1)))
            elif how == "text":
                _replace(f, f"{group}/confidence", np.array([["a"] * J] * T, dtype=STRINGS))
            else:
                c = np.ones((T, J))
                c[T // 2, J // 2] = value
                _replace(f, f"{group}/confidence", c)
        return Case("confidence", edit, detail=spec)
    return st.tuples(st.sampled_from(["shape", "text", "value"]),
                     st.sampled_from([2.0, -1.0, float("nan"), float("inf"), 1e300])).map(conf)


def _structure(group: str, fmt: str):
    def struct(how):
        def edit(f):
            if how == "group as dataset":
                del f[group]
                f[group] = np.zeros(3)
            elif how == "dataset as group":
                del f[f"{group}/positions"]
                f.create_group(f"{group}/positions")
            elif how == "no group":
                del f[group]
            elif how == "subject as dataset" and fmt == "motion":
                if "subject" in f:
                    del f["subject"]
                f["subject"] = np.zeros(2)
            elif how == "reference as dataset":
                if "reference" in f:
                    del f["reference"]
                f["reference"] = np.zeros(2)
            elif how == "camera broken" and fmt == "keypoints":
                f["camera"].attrs["R"] = np.eye(3) * 2
            elif how == "camera K" and fmt == "keypoints":
                f["camera"].attrs["K"] = np.zeros((3, 3))
            else:                      # the breakage does not apply to this format: a plain empty group
                del f[group]
                f.create_group(group)
        return Case("structure", edit, detail=how)
    return st.sampled_from(["group as dataset", "dataset as group", "no group", "subject as dataset",
                            "reference as dataset", "camera broken", "camera K"]).map(struct)


def _subject():
    def subj(spec):
        key, value = spec

        def edit(f):
            g = f.require_group("subject")
            _set_attr(g, key, value)
        return Case("subject", edit, detail=spec)
    return st.sampled_from([("mass_kg", -70.0), ("mass_kg", 0.0), ("mass_kg", float("nan")), ("mass_kg", "heavy"),
                            ("mass_kg", np.ones(2)), ("mass_kg", 1e6), ("height_m", 1e3), ("height_m", 0.01),
                            ("height_m", float("inf")), ("height_m", -1.7), ("sex", "robot"), ("sex", 3)]).map(subj)


def _reference():
    def ref(how):
        def edit(f):
            r = f.require_group("reference")
            if how == "normal":
                g = r.require_group("ground")
                g.attrs["normal"], g.attrs["offset"] = np.array([0.0, 0.0, 2.0]), 0.0
            elif how == "no offset":
                g = r.require_group("ground")
                g.attrs["normal"] = np.array([0.0, 0.0, 1.0])
                if "offset" in g.attrs:
                    del g.attrs["offset"]
            elif how == "grf dataset":
                r["grf"] = np.zeros(3)
            elif how == "grf shape":
                r["grf/left/force"] = np.zeros((3, 3, 3))
                r["grf/left/cop"] = np.zeros(2)
            elif how == "grf inf":
                r["grf/left/force"] = np.full((BASE_FRAMES, 3), np.inf)
                r["grf/left/cop"] = np.zeros((BASE_FRAMES, 3))
            elif how == "clean shape":
                r["joints/positions"] = np.zeros((2, 2))
        return Case("reference", edit, detail=how)
    return st.sampled_from(["normal", "no offset", "grf dataset", "grf shape", "grf inf", "clean shape"]).map(ref)


def _raw(flips: bool):
    def truncated(fraction):
        return Case("truncated", raw=lambda b: b[:int(len(b) * fraction)], detail=fraction)

    def garbage(seed):
        return Case("garbage", raw=lambda b: np.random.default_rng(seed).bytes(len(b) // 4), detail=seed)

    def flipped(spec):
        seed, count = spec

        def flip(b):
            a = bytearray(b)
            rng = np.random.default_rng(seed)
            for i in rng.choice(len(a), size=count, replace=False):
                a[i] ^= 0xFF
            return bytes(a)
        return Case("flipped bytes", raw=flip, detail=spec)

    broken = [st.just(Case("empty", raw=lambda b: b"")), st.floats(0.0, 0.99).map(truncated),
              st.integers(0, 2**16).map(garbage)]
    if flips:
        broken.append(st.tuples(st.integers(0, 2**16), st.integers(1, 64)).map(flipped))
    return st.one_of(*broken)


def motion_cases(flips: bool = True) -> st.SearchStrategy[Case]:
    """Broken motion files (see the module docstring). ``flips``: include files with
    random bytes flipped, which may hit unused space and leave a valid file (fine for a
    reader; a task CLI would then solve it for minutes, so the task tests leave them out)."""
    from problems.mocap.motion import JOINT_NAMES

    return st.one_of(_arrays("joints", 3), _frames("joints", ("reference/joints/positions",)),
                     _names("joints", JOINT_NAMES), _root_attrs("motion"), _confidence("joints"),
                     _structure("joints", "motion"), _subject(), _reference(), _raw(flips))


def keypoint_cases(flips: bool = True) -> st.SearchStrategy[Case]:
    """Broken keypoint files (see the module docstring and :func:`motion_cases`)."""
    from problems.mocap.motion import JOINT_NAMES

    return st.one_of(_arrays("keypoints", 2), _frames("keypoints", ("reference/joints/positions",)),
                     _names("keypoints", JOINT_NAMES), _root_attrs("keypoints"), _confidence("keypoints"),
                     _structure("keypoints", "keypoints"), _raw(flips))
