"""Conversions between files, chosen by extension: what ``python -m problems.convert`` runs.

Inputs -> FORMATS.md files:

* ``.trc`` / ``.c3d`` markers -> motion file, joint centres by a marker set
  (:mod:`~problems.mocap.formats.markersets`), optionally with a static trial; a C3D's
  force platforms and an OpenSim GRF ``.mot`` (``grf``) -> ``/reference/grf``
  (:mod:`~problems.mocap.formats.grf`).
* ``.bvh`` -> motion file by forward kinematics (:mod:`~problems.mocap.formats.bvh`).
* ``.json`` (or a directory of them) -> keypoint file: OpenPose per-frame JSON or COCO
  keypoint JSON, told apart by content.
* motion file (``.h5``) -> ``.bvh`` (for Blender) or ``.trc`` (for OpenSim: Y up, mm).

Axes: the source's up axis (``up``; else what the file says: C3D ``POINT:Y_SCREEN``; else
the format's convention: TRC Y; BVH detected) is turned to +z by
:func:`~problems.mocap.formats.common.up_rotation` (Y up: new = (x, -z, y)). Units: the
file's (TRC header, C3D ``POINT:UNITS``), or detected for BVH, or ``units``.

BVH detection (a heuristic; give ``up``/``units`` when it is wrong): the up axis is the
axis along which the skeleton is longest (median over frames of the spread of its
points), pointing away from the side where most points lie relative to the root (the
legs outnumber the head); the unit is the one of :data:`~common.UNITS_M` that makes that
length closest (in ratio) to :data:`STATURE_M`.

Frame k of the output is source frame ``frames[k]``, at time k / fps with fps the source
rate over the step. ``belt_speed`` (m/s) re-expresses a treadmill trial in the belt frame:
x' = x + v t for the joints and the COP (forces unchanged), t the output frame time.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from problems.mocap.formats import bvh, coco, grf, markersets, openpose
from problems.mocap.formats.c3d import read_c3d
from problems.mocap.formats.common import UNITS_M, FormatError, Markers, unit_scale, up_rotation
from problems.mocap.formats.opensim_mot import force_sets, read_storage
from problems.mocap.formats.trc import read_trc, write_trc
from problems.mocap.keypoints import Keypoints, write_keypoints
from problems.mocap.motion import DEFAULT_HEIGHT_M, DEFAULT_MASS_KG, DEFAULT_SEX, Motion, Subject
from problems.mocap.motion_file import read_motion, write_motion

STATURE_M = 1.6
"""Typical length (m) of a standing skeleton, head end to toes, for BVH unit detection."""

INPUTS = MappingProxyType({".trc": "OpenSim/Motion Analysis TRC markers -> motion file",
                           ".c3d": "C3D markers and force platforms -> motion file",
                           ".bvh": "BVH skeleton animation -> motion file",
                           ".json": "OpenPose (per-frame files, or their directory) or COCO keypoint JSON -> keypoint file",
                           ".h5": "motion file -> .bvh or .trc"})
OUTPUTS = MappingProxyType({".h5": "motion file (from .trc/.c3d/.bvh) or keypoint file (from .json)",
                            ".bvh": "BVH for Blender (Y up, metres, every joint positioned exactly)",
                            ".trc": "TRC for OpenSim (Y up, mm), the joint centres as markers"})


APPLY_MARKERS = ("--static", "--markerset", "--param", "--grf", "--grf-side", "--belt-speed", "--mass-kg",
                 "--height-m", "--sex", "--units", "--up")
APPLY_BVH = ("--belt-speed", "--mass-kg", "--height-m", "--sex", "--units", "--up")


@dataclass(frozen=True)
class Options:
    """Conversion options; see ``python -m problems.convert --help`` for each."""

    static: Path | None = None
    markerset: str | None = None
    params: Mapping[str, float] = field(default_factory=dict)
    units: str | None = None
    up: str | None = None
    frames: slice = field(default_factory=lambda: slice(None))
    grf: Path | None = None
    grf_sides: Mapping[str, str] = field(default_factory=dict)
    belt_speed: float = 0.0
    mass_kg: float | None = None
    height_m: float | None = None
    sex: str | None = None
    fps: float | None = None
    image_size: tuple[int, int] | None = None


def kind(path: Path) -> str:
    """The extension that decides the format (a directory counts as OpenPose ``.json``)."""
    if path.is_dir():
        return ".json"
    return path.suffix.lower()


def _subject(o: Options) -> Subject:
    given = {"mass_kg": o.mass_kg, "height_m": o.height_m, "sex": o.sex}
    if all(v is None for v in given.values()):
        return Subject.default()
    defaults = {"mass_kg": DEFAULT_MASS_KG, "height_m": DEFAULT_HEIGHT_M, "sex": DEFAULT_SEX}
    return Subject(**{k: defaults[k] if v is None else v for k, v in given.items()}, from_file=True,
                   defaulted=tuple(k for k, v in given.items() if v is None))


def _pick_markerset(trial: Markers, static: Markers | None, o: Options) -> markersets.MarkerSet:
    if o.markerset:
        chosen = markersets.load_markerset(o.markerset)
    else:
        have = set(trial.labels) | set(static.labels if static else ())
        fits = [name for name in markersets.BUILTIN
                if markersets.markers_needed(markersets.load_markerset(name)) <= have]
        if not fits:
            raise FormatError(None, f"no built-in marker set fits these markers (built in: "
                                    f"{', '.join(markersets.BUILTIN)}); give --markerset FILE.toml")
        chosen = markersets.load_markerset(fits[0])
    return chosen.with_parameters(o.params)


def _frames(n: int, o: Options, path: Path) -> np.ndarray:
    index = np.arange(n)[o.frames]
    if len(index) == 0:
        raise FormatError(path, f"--frames selects no frame of the {n}")
    return index


def _finish(names, positions, fps, t_out, o: Options, source: str, reference_grf=None) -> Motion:
    positions = np.array(positions)
    if o.belt_speed:
        positions[..., 0] += o.belt_speed * t_out[:, None]
        if reference_grf:
            for side in reference_grf.values():
                side["cop"][:, 0] += o.belt_speed * t_out
    attrs = {"belt_speed_mps": float(o.belt_speed)} if o.belt_speed else {}
    return Motion(fps=fps, up=(0.0, 0.0, 1.0), source=source, names=names, positions=positions,
                  subject=_subject(o), reference_grf=reference_grf or None, reference_attrs=attrs)


def markers_to_motion(path: Path, o: Options) -> Motion:
    """A ``.trc`` or ``.c3d`` trial (+ static, + GRF) -> motion (see the module docstring)."""
    plates: list[grf.Plate] = []
    if kind(path) == ".c3d":
        trial, plates = read_c3d(path, units=o.units)
    else:
        trial = read_trc(path, units=o.units)
    R = up_rotation(o.up or trial.up or ("y" if kind(path) == ".trc" else "z"))
    static = None
    if o.static is not None:
        static_raw = read_c3d(o.static, plates=False, units=o.units)[0] if kind(o.static) == ".c3d" \
            else read_trc(o.static, units=o.units)
        static = static_raw.rotated(R)
    trial = trial.rotated(R)
    mset = _pick_markerset(trial, static, o)
    try:
        names, positions = markersets.joint_centres(trial, mset, static, source=path.name)
    except markersets.MarkerSetError as exc:
        if o.markerset:
            raise
        raise markersets.MarkerSetError(f"{exc} (marker set {mset.name} was chosen as the first built-in set whose markers "
                                        "the trial (and static trial) have; "
                                        "give --markerset NAME|FILE.toml)") from None
    index = _frames(trial.n_frames, o, path)
    fps = trial.rate / (o.frames.step or 1)
    t_source = trial.t0 + index / trial.rate
    t_out = np.arange(len(index)) / fps
    positions = positions[index]
    rotated = [grf.Plate(p.name, p.time, p.force @ R.T, p.cop @ R.T, p.kind) for p in plates]
    if o.grf is not None:
        storage = read_storage(o.grf)
        rotated += [grf.Plate(s.name, s.time, s.force @ R.T, s.cop @ R.T, "set") for s in force_sets(storage, o.grf)]
    reference = None
    if rotated:
        try:
            reference = grf.to_feet(rotated, t_source, grf.foot_points(names, positions), o.grf_sides)
        except FormatError as exc:
            raise FormatError(o.grf or path, exc.problem) from None
    what = f"marker set {mset.name}" + (f", static {o.static.name}" if o.static else "") + \
           (f", GRF {o.grf.name}" if o.grf else "") + (f", {len(plates)} force plates" if plates else "")
    return _finish(names, positions, fps, t_out, o, f"{path.name} ({what}) via problems.convert", reference)


def _detect_up(points: np.ndarray) -> str:
    spread = np.median(np.nanmax(points, axis=1) - np.nanmin(points, axis=1), axis=0)
    axis = int(np.argmax(spread))
    side = np.median(np.nanmean(points[:, :, axis] - points[:, :1, axis], axis=1))
    return ("-" if side > 0 else "") + "xyz"[axis]


def _detect_units(points: np.ndarray, up: str) -> str:
    axis = "xyz".index(up[-1])
    length = float(np.median(np.nanmax(points[:, :, axis], axis=1) - np.nanmin(points[:, :, axis], axis=1)))
    return min(UNITS_M, key=lambda u: abs(np.log(length * UNITS_M[u] / STATURE_M)))


def bvh_to_motion(path: Path, o: Options) -> Motion:
    """A ``.bvh`` -> motion by forward kinematics (see the module docstring)."""
    skeleton = bvh.read_bvh(path)
    up = o.up or _detect_up(skeleton.positions)
    units = o.units or _detect_units(skeleton.positions, up)
    R = up_rotation(up)
    names, positions = bvh.to_vocabulary(skeleton)
    positions = positions * unit_scale(units) @ R.T
    rate = 1.0 / skeleton.frame_time
    if abs(rate - round(rate)) < 1e-4 * rate:
        rate = float(round(rate))  # frame times are printed rounded (CMU: .0083333 for 120 Hz)
    index = _frames(len(positions), o, path)
    fps = rate / (o.frames.step or 1)
    source = f"{path.name} (BVH, up {up}, units {units}) via problems.convert"
    return _finish(names, positions[index], fps, np.arange(len(index)) / fps, o, source)


def json_to_keypoints(path: Path, o: Options) -> Keypoints:
    """OpenPose or COCO keypoint JSON -> keypoints (needs ``fps``; ``image_size`` unless COCO has it)."""
    if o.fps is None:
        raise FormatError(path, "keypoint JSON has no frame rate: give --fps")
    size = o.image_size
    is_openpose = path.is_dir()
    if not is_openpose:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise FormatError(path, f"cannot read JSON: {str(exc).splitlines()[0]}") from None
        is_openpose = isinstance(data, dict) and "people" in data
    if is_openpose:
        names, positions, scores = openpose.read_openpose(path)
        model = "OpenPose"
    else:
        names, positions, scores, found = coco.read_coco(path)
        size = size or found
        model = "COCO"
    if size is None:
        raise FormatError(path, f"{model} JSON does not give the image size: give --image-size W H")
    index = _frames(len(positions), o, path)
    keep = [j for j in range(len(names)) if np.isfinite(positions[index, j, 0]).any()]
    return Keypoints(fps=o.fps / (o.frames.step or 1), image_size=size, names=tuple(names[j] for j in keep),
                     positions=positions[index][:, keep], confidence=scores[index][:, keep],
                     source=f"{path.name} ({model} JSON) via problems.convert")


def _cut(m: Motion, index: np.ndarray, o: Options) -> Motion:
    """The motion at the frames ``index`` (every per-frame array cut alike)."""
    if len(index) == m.n_frames and np.array_equal(index, np.arange(m.n_frames)):
        return m
    grf_cut = None if m.reference_grf is None else \
        {s: {k: np.asarray(a)[index] for k, a in g.items()} for s, g in m.reference_grf.items()}
    return Motion(fps=m.fps / (o.frames.step or 1), up=m.up, source=m.source, names=m.names,
                  positions=m.positions[index], confidence=m.confidence[index], subject=m.subject,
                  reference_grf=grf_cut, reference_ground=m.reference_ground,
                  reference_positions=None if m.reference_positions is None else m.reference_positions[index],
                  reference_attrs=m.reference_attrs, root_relative=m.root_relative)


def read_input(path: str | os.PathLike[str], o: Options) -> Motion | Keypoints:
    """Read and convert ``path`` by its extension."""
    path = Path(path)
    if not path.exists():
        raise FormatError(path, "no such file")
    ext = kind(path)
    given = {"--static": o.static is not None, "--markerset": bool(o.markerset), "--param": bool(o.params),
             "--grf": o.grf is not None, "--grf-side": bool(o.grf_sides), "--belt-speed": bool(o.belt_speed),
             "--mass-kg": o.mass_kg is not None, "--height-m": o.height_m is not None, "--sex": o.sex is not None,
             "--fps": o.fps is not None, "--image-size": o.image_size is not None,
             "--units": o.units is not None, "--up": o.up is not None}
    applies = {".trc": APPLY_MARKERS, ".c3d": APPLY_MARKERS, ".bvh": APPLY_BVH, ".json": ("--fps", "--image-size"),
               ".h5": ("--units",), ".hdf5": ("--units",)}
    if ext in applies:
        stray = [name for name, on in given.items() if on and name not in applies[ext]]
        if stray:
            raise FormatError(path, f"{', '.join(stray)} do(es) not apply to a {ext} input")
    if ext in (".trc", ".c3d"):
        return markers_to_motion(path, o)
    if ext == ".bvh":
        return bvh_to_motion(path, o)
    if ext == ".json":
        return json_to_keypoints(path, o)
    if ext in (".h5", ".hdf5"):
        motion = read_motion(path)
        return _cut(motion, _frames(motion.n_frames, o, path), o)
    if ext in (".mot", ".sto"):
        raise FormatError(path, "an OpenSim storage holds forces or coordinates, not joint centres: "
                                "give a GRF .mot with --grf to a .trc or .c3d")
    raise FormatError(path, f"unknown input extension {ext or '(none)'!r} (known: {', '.join(INPUTS)})")


def write_output(path: str | os.PathLike[str], data: Motion | Keypoints, o: Options) -> None:
    """Write ``data`` in the format of ``path``'s extension (checked before any writing)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in OUTPUTS:
        raise FormatError(path, f"unknown output extension {ext or '(none)'!r} (known: {', '.join(OUTPUTS)})")
    if isinstance(data, Keypoints):
        if ext != ".h5":
            raise FormatError(path, "keypoints convert to a keypoint file (.h5) only")
        write_keypoints(path, data)
        return
    if ext == ".h5":
        write_motion(path, data)
        return
    back = data.positions @ up_rotation("y")  # world (+z up) -> Y up
    if ext == ".bvh":
        bvh.write_bvh(path, data.names, back, data.fps)
    else:
        write_trc(path, data.names, back, data.fps, units=o.units or "mm")

