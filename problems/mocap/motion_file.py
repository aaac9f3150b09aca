"""The motion file (HDF5, FORMATS.md version 1): a validating reader and an atomic writer
of :class:`problems.mocap.motion.Motion`.

One file holds one motion of one subject: 3D joint centres ``/joints/positions`` (T, J, 3)
in metres (NaN where missing) with their ``/joints/names`` from the 22-name vocabulary
:data:`JOINT_NAMES`, an optional ``/joints/confidence`` (T, J), the frame rate ``fps``,
the nominal ``up`` direction and free-text ``source`` as root attributes, and optional
``/subject`` and ``/reference`` groups (measured ground reaction forces, the true ground
plane, clean positions when ``/joints/positions`` is a corrupted copy).

Conventions of this reader
--------------------------
* A point is present when all three coordinates are finite; a point with some but not
  all coordinates NaN, or any infinite coordinate, is an error (NaN alone means missing).
* ``confidence`` is always a (T, J) array: the file's values where a point is present
  (each must lie in 0..1), 1 where the file has none, and 0 where the point is missing.
* ``up`` is stored as a unit vector; absent ``up`` means ``[0, 0, 1]``, absent ``source``
  the empty string, absent ``root_relative`` false (it is always written).
* Subject defaults when ``/subject`` or one of its attributes is absent:
  :data:`DEFAULT_MASS_KG` = 70 kg, :data:`DEFAULT_HEIGHT_M` = 1.75 m,
  :data:`DEFAULT_SEX` = "male" (typical adult values, and de Leva's male table).
  ``Subject.from_file`` says whether ``/subject`` exists, ``Subject.defaulted`` which
  attributes took their default (the four files in ``shared/data`` have mass and height
  but no sex).
* ``/reference/ground`` ``normal`` must be a unit vector (to 1e-6; it is renormalised).
  GRF forces and centres of pressure may hold NaN (unloaded foot), not infinities.

Every problem with a file raises :class:`MotionFileError`, a ``ValueError`` whose message
is one line naming the file and the problem, e.g.
``walk.h5: unknown joint names 'l_finger', 'tail' (the vocabulary is pelvis, lumbar, ...)``.

``python -m problems.motion FILE...`` prints a one-line summary per file, or the error
(exit status 2).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Sequence

import h5py
import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import BAD_INPUT, Parser
from problems.mocap.motion import (DEFAULT_HEIGHT_M, DEFAULT_MASS_KG, DEFAULT_SEX, DEFAULT_UP, FORMAT, VERSION, Motion,
                                   MotionError, MotionFileError, Subject)


# -- reading -------------------------------------------------------------------------------
def _text(value: Any) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _text(value[()])
    return value if isinstance(value, str) else str(value)


def _boolean(value: Any, what: str) -> bool:
    """A boolean root attribute (HDF5 bool, or an integer 0/1)."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or (isinstance(value, (int, np.integer)) and value in (0, 1)):
        return bool(value)
    raise MotionError(f"root attribute {what!r} must be a boolean, got {value!r}")


def _dataset(f: h5py.File, path: str, required: bool = True):
    if path not in f:
        if required:
            raise MotionError(f"missing dataset /{path}")
        return None
    obj = f[path]
    if not isinstance(obj, h5py.Dataset):
        raise MotionError(f"/{path} must be a dataset, found a group")
    return obj


def _numeric(ds: h5py.Dataset, what: str) -> np.ndarray:
    if ds.dtype.kind not in "fiub":
        raise MotionError(f"{what} must be numeric, got dtype {ds.dtype}")
    return np.asarray(ds[()], dtype=np.float64)


def _names(ds: h5py.Dataset) -> tuple[str, ...]:
    if ds.dtype.kind not in "OSU" or ds.ndim != 1:
        raise MotionError(f"/joints/names must be a 1-D array of strings, got dtype {ds.dtype} shape {ds.shape}")
    return tuple(_text(v) if isinstance(v, (bytes, np.bytes_)) else str(v) for v in ds[()])


def _version(f: h5py.File) -> None:
    if "version" not in f.attrs:
        raise MotionError("missing root attribute 'version'")
    v = f.attrs["version"]
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v[()]
    ok = isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
    if not ok and isinstance(v, (float, np.floating)) and float(v).is_integer():
        ok, v = True, int(v)
    if not ok or int(v) != VERSION:
        raise MotionError(f"unsupported version {_text(v) if not ok else int(v)!r} (this reader supports version {VERSION})")


def _subject(f: h5py.File) -> Subject:
    if "subject" not in f:
        return Subject.default()
    if not isinstance(f["subject"], h5py.Group):
        raise MotionError("/subject must be a group with attributes mass_kg, height_m, sex")
    attrs = f["subject"].attrs
    defaulted = []
    values = {}
    for key, default in (("mass_kg", DEFAULT_MASS_KG), ("height_m", DEFAULT_HEIGHT_M)):
        if key in attrs:
            v = attrs[key]
            values[key] = v[()] if isinstance(v, np.ndarray) and v.shape == () else v
            if isinstance(values[key], np.ndarray):
                raise MotionError(f"/subject {key} must be a number, got an array of shape {values[key].shape}")
        else:
            values[key] = default
            defaulted.append(key)
    if "sex" in attrs:
        sex = _text(attrs["sex"]).strip().lower()
    else:
        sex = DEFAULT_SEX
        defaulted.append("sex")
    return Subject(values["mass_kg"], values["height_m"], sex, True, tuple(defaulted))


def _reference(f: h5py.File) -> dict[str, Any]:
    out: dict[str, Any] = {"reference_attrs": {}}
    if "reference" not in f:
        return out
    ref = f["reference"]
    if not isinstance(ref, h5py.Group):
        raise MotionError("/reference must be a group")
    out["reference_attrs"] = {k: (v[()] if isinstance(v, np.ndarray) and v.shape == () else v)
                              for k, v in ref.attrs.items()}
    if "grf" in ref:
        grf = ref["grf"]
        if not isinstance(grf, h5py.Group):
            raise MotionError("/reference/grf must be a group")
        sides: dict[str, dict[str, np.ndarray]] = {}
        for side in grf:
            group = grf[side]
            if not isinstance(group, h5py.Group):
                raise MotionError(f"/reference/grf/{side} must be a group with 'force' and 'cop'")
            sides[side] = {}
            for key in group:
                ds = group[key]
                if not isinstance(ds, h5py.Dataset):
                    raise MotionError(f"/reference/grf/{side}/{key} must be a dataset")
                sides[side][key] = _numeric(ds, f"/reference/grf/{side}/{key}")
        out["reference_grf"] = sides
    if "ground" in ref:
        if not isinstance(ref["ground"], h5py.Group):
            raise MotionError("/reference/ground must be a group with attributes normal, offset")
        attrs = ref["ground"].attrs
        for key in ("normal", "offset"):
            if key not in attrs:
                raise MotionError(f"/reference/ground lacks the attribute '{key}'")
        out["reference_ground"] = (attrs["normal"], attrs["offset"])
    if "joints" in ref:
        ds = _dataset(f, "reference/joints/positions", required=False)
        if ds is None:
            raise MotionError("/reference/joints lacks the dataset 'positions'")
        out["reference_positions"] = _numeric(ds, "/reference/joints/positions")
    return out


def read_motion(path: str | os.PathLike[str]) -> Motion:
    """Read and validate a motion file; any problem raises :class:`MotionFileError`."""
    path = Path(path)
    if not path.exists():
        raise MotionFileError(path, "no such file")
    if path.is_dir():
        raise MotionFileError(path, "is a directory, not a motion file")
    if not h5py.is_hdf5(path):
        raise MotionFileError(path, "not an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            if "format" not in f.attrs:
                raise MotionError("not a motion file: no root attribute 'format'")
            fmt = _text(f.attrs["format"])
            if fmt != FORMAT:
                raise MotionError(f"not a motion file: format is {fmt!r}, expected {FORMAT!r}")
            _version(f)
            if "fps" not in f.attrs:
                raise MotionError("missing root attribute 'fps'")
            fps = f.attrs["fps"]
            positions_ds = _dataset(f, "joints/positions")
            names_ds = _dataset(f, "joints/names")
            positions = _numeric(positions_ds, "/joints/positions")
            names = _names(names_ds)
            confidence_ds = _dataset(f, "joints/confidence", required=False)
            confidence = None if confidence_ds is None else _numeric(confidence_ds, "/joints/confidence")
            return Motion(
                fps=fps[()] if isinstance(fps, np.ndarray) and fps.shape == () else fps,
                up=f.attrs.get("up", DEFAULT_UP),
                source=_text(f.attrs.get("source", "")),
                names=names,
                positions=positions,
                confidence=confidence,
                subject=_subject(f),
                root_relative=_boolean(f.attrs.get("root_relative", False), "root_relative"),
                **_reference(f),
            )
    except MotionFileError:
        raise
    except MotionError as exc:
        raise MotionFileError(path, exc.problem) from None
    except (OSError, KeyError, TypeError, ValueError, RuntimeError) as exc:  # h5py on a corrupt or odd file
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MotionFileError(path, f"cannot read: {detail}") from None


# -- writing -------------------------------------------------------------------------------
def write_motion(path: str | os.PathLike[str], motion: Motion) -> None:
    """Write ``motion`` atomically in the FORMATS.md layout. ``/joints/confidence`` is
    written only where it says more than "1 where present"; ``/subject`` only when the
    subject came from a file or was given (``from_file``), without defaulted attributes."""
    if not isinstance(motion, Motion):
        raise TypeError("write_motion needs a Motion")
    strings = h5py.string_dtype()
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["version"] = np.int64(VERSION)
        f.attrs["fps"] = np.float64(motion.fps)
        f.attrs["up"] = np.asarray(motion.up, dtype=np.float64)
        f.attrs["source"] = motion.source
        f.attrs["root_relative"] = np.bool_(motion.root_relative)
        f["joints/positions"] = motion.positions
        f["joints/names"] = np.array(motion.names, dtype=strings)
        if not np.array_equal(motion.confidence, motion.present.astype(np.float64)):
            f["joints/confidence"] = motion.confidence
        s = motion.subject
        if s.from_file:
            g = f.create_group("subject")
            for key in ("mass_kg", "height_m", "sex"):
                if key not in s.defaulted:
                    g.attrs[key] = getattr(s, key)
        has_reference = (motion.reference_grf is not None or motion.reference_ground is not None
                         or motion.reference_positions is not None or motion.reference_attrs)
        if has_reference:
            ref = f.create_group("reference")
            for key, value in motion.reference_attrs.items():
                ref.attrs[key] = value
            if motion.reference_grf is not None:
                for side, arrays in motion.reference_grf.items():
                    for key, a in arrays.items():
                        ref[f"grf/{side}/{key}"] = a
            if motion.reference_ground is not None:
                g = ref.create_group("ground")
                g.attrs["normal"] = motion.reference_ground[0]
                g.attrs["offset"] = np.float64(motion.reference_ground[1])
            if motion.reference_positions is not None:
                ref["joints/positions"] = motion.reference_positions


# -- CLI -----------------------------------------------------------------------------------
def describe(motion: Motion) -> str:
    s = motion.subject
    subject = (f"{s.mass_kg:g} kg, {s.height_m:g} m, {s.sex}"
               + (f" (defaults: {', '.join(s.defaulted)})" if s.defaulted else ""))
    refs = [name for name, value in (("grf", motion.reference_grf), ("ground", motion.reference_ground),
                                     ("clean positions", motion.reference_positions)) if value is not None]
    usable = int(motion.present.any(axis=1).sum())
    return (f"{motion.n_frames} frames at {motion.fps:g} Hz ({(motion.n_frames - 1) / motion.fps:.3f} s, "
            f"{usable} usable), {len(motion.names)} joints{' (root-relative)' if motion.root_relative else ''}; "
            f"subject {subject}; "
            f"reference: {', '.join(refs) if refs else 'none'}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.motion", description="Check and summarise motion files.")
    parser.add_argument("files", nargs="+", help="motion files (HDF5, FORMATS.md)")
    args = parser.parse_args(argv)
    status = 0
    for name in args.files:
        try:
            print(f"{name}: {describe(read_motion(name))}")
        except MotionFileError as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = BAD_INPUT
    return status


if __name__ == "__main__":
    raise SystemExit(main())
