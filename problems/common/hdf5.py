"""HDF5 output helpers: one way to write a group of attributes and datasets, so every
result file stores names, units-bearing numbers and strings the same way."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import h5py
import numpy as np


def string_array(values: Sequence[str]) -> np.ndarray:
    """A 1-D array of variable-length UTF-8 strings (how every name list is stored)."""
    return np.array(list(values), dtype=h5py.string_dtype())


def write_group(parent: h5py.Group, name: str, attrs: Mapping[str, Any] | None = None,
                datasets: Mapping[str, Any] | None = None) -> h5py.Group:
    """Create group ``name`` under ``parent`` (``"/"`` or ``""``: ``parent`` itself) with one
    attribute per ``attrs`` item and one dataset per ``datasets`` item (a path relative to
    the group; a sequence of str becomes a string array). Returns the group."""
    group = parent if name in ("", "/") else parent.create_group(name)
    for key, value in (attrs or {}).items():
        group.attrs[key] = value
    for key, value in (datasets or {}).items():
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
            value = string_array(value)
        group[key] = value
    return group
