"""Kneed Walker knee sequences that strike on a bent swing knee after LOCKING it mid-swing
(issue 16 item 5: the thesis family uphill).

``bent-contact`` (``problems.gaits.walkers.KNEE_SEQUENCES``) never locks the swing knee:
its relaxed-bound optima uphill graze that limit at the legs' passing, and the exact
flow takes a knee strike there (``bench.gaits_uphill_energy``). The thesis's event-driven
model (§4.1.2, (4.6)-(4.8)) allows another sequence with a bent knee at contact: the swing
knee swings free, STRIKES its limit (the velocity into it removed impulsively, (4.6)), is
held there by the kneecap's virtual torque tau_v >= 0 ((4.7)-(4.8)), and is released when
tau_v reaches zero (the free acceleration points away from the limit, (4.7)) before the
heel strikes, so it is bent at contact. These are ordinary ``ocp.hybrid`` phases; the
transcription treats the swing-knee strike and release exactly as the stance knee's.

Per phase (stance knee locked, swing knee locked) and its guessed fraction of the step:

* ``swing-lock``: stance knee bent at contact, extends and strikes its limit; the swing
  knee strikes its limit after the legs' passing, is released, then the stance knee is
  released for push-off (swing knee released first);
* ``swing-lock-push``: the same with the stance knee released first (the strike-release
  order: push-off while the swing knee is still held), then the swing knee.

Both lock the swing knee, so its limit keeps ``ocp.hybrid.StepProblem.limit_margin``
inside the phases where it is free (away from its strike and release): no graze.

A TOUCH (issue 16 item 1, ``touch_split``/``touch_problem``): where an optimum grazes the
swing knee's limit mid-phase (bent-contact's as the legs pass), the exact flow strikes it
there and the transcription, without an event there, is off its own stride; splitting the
phase at the graze with ``ocp.hybrid.Phase.touched`` (knee strike (4.6), the knee free
after it, margin elsewhere) makes the event part of the transcription (``bench.gaits_exact``).
Units: angles rad (from the slope normal), times s.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from ocp.hybrid import StepProblem
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.walkers import split_phases, stacked

Modes = tuple[bool, bool]
SWING_LOCK_SEQUENCES: Mapping[str, tuple[tuple[Modes, float], ...]] = MappingProxyType({
    "swing-lock": (((False, False), 0.25), ((True, False), 0.2), ((True, True), 0.15), ((True, False), 0.1),
                   ((False, False), 0.3)),
    "swing-lock-push": (((False, False), 0.2), ((True, False), 0.4), ((True, True), 0.2), ((False, True), 0.1),
                        ((False, False), 0.1)),
})
HOLD_TORQUE_GUESS = (0.5, 0.1)
"""Guessed virtual torques (N m) holding the stance and the swing knee where locked (as
``problems.gaits.walkers.resequenced_guess``)."""
SHANKS = (2, 4)
"""State indices of the stance and the swing shank angle (the thigh is the index before)."""


def swing_lock_problem(request: GaitRequest, intervals: int, sequence: str,
                       fractions: Sequence[float] | None = None,
                       control_bounds: Mapping[str, tuple[float, float]] | None = None) -> StepProblem:
    """The slope-parametric step problem of ``request`` (its walker's cost, margins and
    bounds, ``control_bounds`` overriding some) with the phases of ``sequence`` on
    ``intervals`` in total, split in ``fractions`` (default: the sequence's)."""
    modes = SWING_LOCK_SEQUENCES[sequence]
    if fractions is None:
        fractions = [f for _, f in modes]
    if len(fractions) != len(modes) or min(fractions) <= 0:
        raise ValueError(f"{sequence} needs {len(modes)} positive phase fractions, got {list(fractions)}")
    base = step_problem(dataclasses.replace(request, knee_sequence="bent-contact"), request.build_model(), intervals)
    phases = split_phases(tuple((m, f) for (m, _), f in zip(modes, fractions)), intervals)
    bounds = {**base.control_bounds, **(control_bounds or {})}
    return dataclasses.replace(base, phases=phases, control_bounds=bounds, slope_parameter=True)


def resequenced(source: StepProblem, values: Mapping[str, np.ndarray], target: StepProblem,
                fractions: Sequence[float]) -> dict[str, np.ndarray]:
    """A guess for ``target`` from a solution ``values`` of ``source`` (any phases): states
    and accelerations interpolated in the step's normalised time, the target's phases
    taking ``fractions`` of the source's duration, each knee put exactly on its limit where
    the target holds it (angle, rate and acceleration of its thigh) with the guessed
    holding torque, controls as they are. The target's strike and release conditions need
    not hold at the guess; IPOPT restores them."""
    if len(fractions) != len(target.phases):
        raise ValueError("one fraction per target phase")
    t, X_src, A_src = stacked(source, values)
    total = t[-1]
    n_q = X_src.shape[1] // 2
    guess: dict[str, np.ndarray] = {"P": np.asarray(values["P"])}
    at = 0.0
    for i, (phase, fraction) in enumerate(zip(target.phases, fractions)):
        s = (at + fraction * target.method.point_times(phase.intervals)) * total
        at += fraction
        X = np.column_stack([np.interp(s, t, col) for col in X_src.T])
        A = np.column_stack([np.interp(s, t, col) for col in A_src.T])
        W = np.zeros((len(s), 2))
        for j, (shank, torque) in enumerate(zip(SHANKS, HOLD_TORQUE_GUESS)):
            if phase.locked[j]:
                X[:, shank], X[:, n_q + shank] = X[:, shank - 1], X[:, n_q + shank - 1]
                A[:, shank] = A[:, shank - 1]
                W[:, j] = torque
        guess.update({f"X{i}": X, f"A{i}": A, f"W{i}": W, f"T{i}": np.array([[fraction * total]])})
    return guess


def lock_fractions(source: StepProblem, values: Mapping[str, np.ndarray], sequence: str,
                   hold: float = 0.12) -> list[float]:
    """Phase fractions of ``sequence`` fitted to a source solution: the stance knee locks
    and is released where the source's does (its first knee strike, a knee straight at
    contact being none, and its last locked point; the sequence's guessed fractions if the
    source has no such strike, e.g. strike-release), the swing knee locks where its bend (thigh minus
    shank angle, rad) is smallest after the legs' passing (swing thigh ahead of the stance
    thigh) and is held for ``hold`` of the step, within the stance knee's release for
    ``swing-lock`` and after it for ``swing-lock-push``."""
    t, X, _ = stacked(source, values)
    s = t / t[-1]
    modes = SWING_LOCK_SEQUENCES[sequence]
    default = np.cumsum([f for _, f in modes])[:-1]
    stance_locked = np.abs(X[:, 1] - X[:, 2]) < 1e-9
    strikes = np.flatnonzero(stance_locked[1:] & ~stance_locked[:-1]) + 1   # a knee straight at contact is no lock
    if strikes.size:
        lock, release = s[strikes[0]], s[len(s) - 1 - np.argmax(stance_locked[::-1])]
    else:
        lock, release = default[0], default[3 if sequence == "swing-lock" else 2]
    passed = X[:, 3] >= X[:, 1]
    bend = np.where(passed & (s > lock), X[:, 3] - X[:, 4], np.inf)
    swing = float(s[int(np.argmin(bend))]) if np.isfinite(bend).any() else float(default[1])
    if sequence == "swing-lock":
        swing = min(max(swing, lock + 0.05), release - hold - 0.05)
        cuts = [lock, swing, swing + hold, release]
    else:
        swing = min(max(swing, lock + 0.05), release - 0.05)
        cuts = [lock, swing, release, min(max(release, swing) + hold, 0.95)]
    cuts = np.clip(np.maximum.accumulate(np.asarray(cuts, float)), 0.03, 0.97)
    edges = np.concatenate([[0.0], cuts, [1.0]])
    fractions = np.maximum(np.diff(edges), 0.03)
    return list(fractions / fractions.sum())


def touch_split(source: StepProblem, values: Mapping[str, np.ndarray], limit: int = 1,
                edge: float = 0.02) -> tuple[tuple[tuple[Modes, Modes], ...], list[float]]:
    """Where a solution of ``source`` grazes limit ``limit`` (default the swing knee) inside a
    phase that leaves it free: the phase holding the limit's least distance (rad) at a point
    more than ``edge`` of the step from the phase's ends is split there, the second part
    starting with a touch of the limit (``ocp.hybrid.Phase.touched``). Returns ((locked,
    touched) per target phase, fractions of the step) for :func:`touch_problem`."""
    rows = np.asarray(source.model.limit_rows)
    n_q = rows.shape[1]
    best, where, at = np.inf, None, 0.0
    total = sum(float(np.asarray(values[f"T{i}"]).squeeze()) for i in range(len(source.phases)))
    ends = []
    for i, phase in enumerate(source.phases):
        duration = float(np.asarray(values[f"T{i}"]).squeeze()) / total
        ends.append((at, at + duration))
        s = at + duration * source.method.point_times(phase.intervals)
        if not phase.locked[limit]:
            distance = np.asarray(values[f"X{i}"])[:, :n_q] @ rows[limit]
            inside = (s > at + edge) & (s < at + duration - edge)
            if inside.any() and distance[inside].min() < best:
                best = float(distance[inside].min())
                where = (i, float(s[inside][np.argmin(distance[inside])]))
        at += duration
    if where is None:
        raise ValueError(f"no point of a free phase of limit {limit} lies inside a phase")
    free = (False,) * len(source.phases[0].locked)
    touched = tuple(j == limit for j in range(len(free)))
    modes, fractions = [], []
    for i, phase in enumerate(source.phases):
        start, end = ends[i]
        if i == where[0]:
            modes += [(phase.locked, free), (phase.locked, touched)]
            fractions += [where[1] - start, end - where[1]]
        else:
            modes.append((phase.locked, free))
            fractions.append(end - start)
    return tuple(modes), fractions


def touch_problem(request: GaitRequest, intervals: int, modes: Sequence[tuple[Modes, Modes]],
                  fractions: Sequence[float],
                  control_bounds: Mapping[str, tuple[float, float]] | None = None) -> StepProblem:
    """The slope-parametric step problem of ``request`` (its walker's cost, margins and
    bounds, ``control_bounds`` overriding some) with phases of (locked, touched) ``modes``
    on ``intervals`` in total, split in ``fractions``: e.g. bent-contact with a swing-knee
    touch mid-swing (:func:`touch_split`). A touched limit keeps the limit margin away from
    its touch, as a locked one does (``ocp.hybrid.limit_lower_bounds``)."""
    base = step_problem(dataclasses.replace(request, knee_sequence="bent-contact"), request.build_model(), intervals)
    phases = split_phases(tuple((locked, f) for (locked, _), f in zip(modes, fractions)), intervals)
    phases = tuple(dataclasses.replace(p, touched=t) if any(t) else p for p, (_, t) in zip(phases, modes))
    bounds = {**base.control_bounds, **(control_bounds or {})}
    return dataclasses.replace(base, phases=phases, control_bounds=bounds, slope_parameter=True)
