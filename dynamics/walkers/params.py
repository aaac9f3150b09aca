"""Validation and overriding of the walkers' frozen parameter dataclasses, and the
model's own time scale (any units: g = L = 1 as in Garcia et al. 1998, or SI)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Mapping, TypeVar

P = TypeVar("P")


def check_parameters(params: Any, positive: Iterable[str] = (), nonnegative: Iterable[str] = ()) -> None:
    """Raise ValueError unless every field is a finite number, the named ones have the
    sign, and a ``slope`` field (rad) is within +-pi/4."""
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"parameter {f.name} must be a finite number, got {value!r}")
    for name in positive:
        if getattr(params, name) <= 0:
            raise ValueError(f"parameter {name} must be positive, got {getattr(params, name)}")
    for name in nonnegative:
        if getattr(params, name) < 0:
            raise ValueError(f"parameter {name} must be non-negative, got {getattr(params, name)}")
    if abs(getattr(params, "slope", 0.0)) >= math.pi / 4:
        raise ValueError(f"parameter slope ({params.slope} rad) must be within +-pi/4")


def with_overrides(params: P, overrides: Mapping[str, float]) -> P:
    """A copy of ``params`` with fields replaced; unknown names raise ValueError."""
    names = {f.name for f in dataclasses.fields(params)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown}; known: {sorted(names)}")
    return dataclasses.replace(params, **{k: float(v) for k, v in overrides.items()})


def time_scale(params: Any) -> float:
    """The model's own time unit sqrt(L/g) (s when L is in m and g in m/s^2), from the
    walker's ``leg_length`` (hip to ground along a straight leg) and ``gravity``."""
    return math.sqrt(params.leg_length / params.gravity)


def pendulum_period(params: Any) -> float:
    """Small-swing period 2 pi sqrt(L/g) of a point-mass pendulum as long as the leg (s):
    the natural scale of a walker's step period (a passive swing takes about half of it;
    Garcia's simplest walker steps in 0.62 of it, a human in about 0.25)."""
    return 2 * math.pi * time_scale(params)
