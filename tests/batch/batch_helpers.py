"""Shared helpers of the batch tests: small clips cut from the shared DeepMimic walk, the
status table as rows, and a comparison of two HDF5 outputs."""

from __future__ import annotations

import csv
from pathlib import Path

import h5py
import numpy as np

from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion, write_motion

DATA = Path(__file__).resolve().parents[1] / "data"
CLIP_FRAMES = 30
"""Frames per clip (1 s at 30 Hz): problems.contact takes about 2 s on one."""


def walk_clips(directory: Path, n: int, frames: int = CLIP_FRAMES) -> list[Path]:
    """``n`` clips of ``frames`` frames from the DeepMimic walk, 20 frames apart."""
    m = read_motion(DATA / "deepmimic_walk.h5")
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in range(n):
        s = slice(20 * k, 20 * k + frames)
        path = directory / f"walk{k}.h5"
        write_motion(path, Motion(m.fps, m.up, m.source, m.names, m.positions[s], m.confidence[s], m.subject))
        paths.append(path)
    return paths


def two_hips_clip(path: Path) -> Path:
    """The issue's 5-frame file holding only l_hip and r_hip at random positions."""
    with h5py.File(path, "w") as f:
        f.attrs.update(format="motion", version=1, fps=30.0, up=[0.0, 0.0, 1.0], source="random hips")
        f["joints/positions"] = np.random.default_rng(0).normal(size=(5, 2, 3))
        f["joints/names"] = np.array(["l_hip", "r_hip"], dtype=h5py.string_dtype())
    return path


def keypoint_file(path: Path, frames: int = 12) -> Path:
    """A keypoint render (with its /camera) of the walk's first ``frames`` frames."""
    from problems.mocap.keypoints import write_keypoints
    from problems.track.render import default_camera, render_keypoints

    m = read_motion(DATA / "deepmimic_walk.h5")
    short = Motion(m.fps, m.up, m.source, m.names, m.positions[:frames], m.confidence[:frames], m.subject)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_keypoints(path, render_keypoints(short, default_camera(m), np.random.default_rng(0)))
    return path


def status_rows(out: Path) -> list[dict[str, str]]:
    with open(out / "status.csv", newline="") as f:
        return list(csv.DictReader(f))


TIMING_ATTRS = ("wall_time_s", "seconds", "finished_utc")


def same_hdf5(a: Path, b: Path) -> list[str]:
    """Differences between two HDF5 files: every dataset bit for bit, every attribute except
    wall-clock times (empty list: equal)."""
    problems: list[str] = []
    with h5py.File(a) as fa, h5py.File(b) as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        if sorted(names_a) != sorted(names_b):
            return [f"different objects: {sorted(set(names_a) ^ set(names_b))}"]
        for name in ["/", *names_a]:
            oa, ob = fa[name], fb[name]
            if isinstance(oa, h5py.Dataset) and not np.array_equal(oa[()], ob[()], equal_nan=oa.dtype.kind == "f"):
                problems.append(f"dataset {name} differs")
            keys = {k for k in set(oa.attrs) | set(ob.attrs) if not any(t in k for t in TIMING_ATTRS)}
            for k in sorted(keys):
                va, vb = oa.attrs.get(k), ob.attrs.get(k)
                if not _equal(np.asarray(va), np.asarray(vb)):
                    problems.append(f"attribute {name}:{k} differs: {va!r} vs {vb!r}")
    return problems


def _equal(a: np.ndarray, b: np.ndarray) -> bool:
    nan_ok = a.dtype.kind == "f" and b.dtype.kind == "f"
    return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=nan_ok))
