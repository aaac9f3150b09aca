"""The walker a gait task works on, as an object: everything that differs between the
Anthropomorphic Walker (thesis ch. 3) and the Kneed Walker (ch. 4) in a gait search, a
gait table and its report. The CLI string ``--model`` is turned into one of these once,
by :func:`walker_task`; no other module compares model names.

A task object gives: the model with a slope and parameter overrides, control bounds and
the initial control guess, cost weights (thesis (4.9)-(4.10) for the Kneed Walker; the
Anthropomorphic Walker's step is a square feasibility problem), the default number of
collocation intervals, the phases of a step (knee-limit mode sequences), the heuristic
initial guess of the states, how a cold search proceeds (coarse grid first, slope
continuation), and the table's extra fields and default axes.

Units: slopes in rad inside the models (degrees on the command line), speeds m/s, lengths
m, times s; states are the model's angles (rad, from the slope normal) and rates (rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np
from scipy.optimize import brentq

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedParams, KneedWalker
from dynamics.walkers.params import with_overrides
from ocp.hybrid import Phase, StepProblem

# Knee-limit mode sequences over a Kneed Walker step: per phase (stance knee locked,
# swing knee locked) and the guessed fraction of the step it takes.
KNEE_SEQUENCES: Mapping[str, tuple[tuple[tuple[bool, bool], float], ...]] = MappingProxyType({
    "strike-release": (((True, False), 0.6), ((True, True), 0.25), ((False, True), 0.15)),
    "strike": (((True, False), 0.7), ((True, True), 0.3)),
    "free": (((False, False), 1.0),),
})
# "auto" searches these sequences and keeps the cheapest gait that re-simulates: "free"
# (no limit is ever reached; fast, and the one that solves uphill) first
AUTO = "auto"
AUTO_CANDIDATES = ("free", "strike-release")
THESIS_FAMILY = "strike-release"
"""The Kneed Walker gait family of the thesis (ch. 4.1.2-4.1.3, following McGeer's kneed
walkers [71]): the stance knee is held at its limit from heel strike (the kneecap's
virtual torque (4.8) carries the body, so the stance-knee spring kK1 does no work there),
the swing knee extends onto its limit before contact, and the stance knee is released
for push-off. The family the KW table presents by default; ``free`` (both knees off
their limits all step, the stance knee balanced by its spring) is cheaper by 2-4 times
under cost (4.9) but violently unstable (max |Floquet multiplier| median 121 in the
committed table, the balanced stance knee being the growing mode), so it is a separate,
labelled table (``problems.gaits.stability``)."""

Axis = tuple[float, float, int]


@dataclass(frozen=True)
class WalkerTask:
    """What a gait task needs to know about one walker (see the module docstring)."""

    name: str
    control_bounds: Mapping[str, tuple[float, float]]
    control_guess: Mapping[str, float]
    default_intervals: int
    table_axes: Mapping[str, Axis]
    torque_weights: Mapping[str, float] = field(default_factory=dict)
    impulse_weight: float = 0.0
    impulse_power: float = 1.5
    has_knees: bool = False
    """Knee-limit mode sequences exist (``--knee-sequence`` matters; the table records them)."""
    coarse_intervals: int | None = None
    """A cold search solves on this many intervals first, then refines (None: directly)."""
    cold_from_level: bool = False
    """A cold search on a slope solves level ground first and continues to the slope."""
    table_extra_fields: tuple[str, ...] = ()
    slope_axis: bool = False
    """Its tables run over slopes too (the LaTeX table gets a slope column)."""
    default_knee_sequence: str = AUTO
    """The knee sequence a table (and a single search) uses unless told otherwise:
    ``THESIS_FAMILY`` for the Kneed Walker; irrelevant without knees."""
    default_method: str = "hermite-simpson"
    """The collocation method of a search unless told otherwise, with ``default_intervals``.
    The Kneed Walker's is Radau-5: Hermite-Simpson's local error is amplified ~650x through
    the unstable stance-knee step, so HS-90 transcriptions miss the judge's 1e-4 gate."""

    def build_params(self, slope_rad: float, params: Mapping[str, float]):
        """The walker's parameter dataclass on ``slope_rad`` with overrides (raises on
        unknown names); cheap, no CasADi functions are built."""
        raise NotImplementedError

    def build_model(self, slope_rad: float, params: Mapping[str, float]):
        """The walker on ``slope_rad`` with parameter overrides (raises on unknown names)."""
        raise NotImplementedError

    def candidates(self, knee_sequence: str) -> tuple[str, ...]:
        """The concrete knee sequences behind ``knee_sequence`` (``auto``: several)."""
        return AUTO_CANDIDATES if self.has_knees and knee_sequence == AUTO else (knee_sequence,)

    def step_problem(self, knee_sequence: str, intervals: int, limit_cycle: bool, **common) -> StepProblem:
        """The step problem for ``intervals`` in total; ``common`` holds the other arguments
        of :class:`ocp.hybrid.StepProblem` (model, method, bounds, targets)."""
        raise NotImplementedError

    def state_guess(self, model, problem: StepProblem, knee_sequence: str, length: float,
                    duration: float) -> dict[str, np.ndarray]:
        """Per phase the guessed states X{i}, multipliers and duration T{i}: a symmetric,
        human-like step of ``length`` m taking ``duration`` s (legs scissor at constant rate)."""
        raise NotImplementedError

    def row_quantities(self, states: np.ndarray, n_q: int, slope_deg: float) -> dict[str, float]:
        """Table columns read off a step's states (rows: time): pre-collision velocities of
        the stance and swing legs (rad/s, Fig. 3.4), knee angle at contact and forward torso
        lean (deg; NaN for a walker without them)."""
        raise NotImplementedError


class AnthropomorphicTask(WalkerTask):
    """Kuo's Anthropomorphic Walker, thesis ch. 3: one phase per step."""

    def build_params(self, slope_rad, params):
        return with_overrides(AnthropomorphicParams(slope=slope_rad), params)

    def build_model(self, slope_rad, params):
        return AnthropomorphicWalker(self.build_params(slope_rad, params))

    def step_problem(self, knee_sequence, intervals, limit_cycle, **common):
        return StepProblem(phases=(Phase((), intervals),), clearance="when_armed", **common)

    def state_guess(self, model, problem, knee_sequence, length, duration):
        prm = model.params
        R, L = prm.foot_radius, prm.leg_length
        phi = brentq(lambda f: -2 * (R * f + (L - R) * np.sin(f)) - length, -1.5, 0.0)
        s = problem.method.point_times(problem.phases[0].intervals)
        X = np.zeros((len(s), 4))
        X[:, 0], X[:, 1] = -phi + 2 * phi * s, phi - 2 * phi * s
        X[:, 2], X[:, 3] = 2 * phi / duration, -2 * phi / duration
        return {"X0": X, "A0": np.zeros((len(s), 2)), "T0": [[duration]]}

    def row_quantities(self, states, n_q, slope_deg):
        x_end = states[-1]
        return {"pre_impact_dphi_stance": x_end[n_q], "pre_impact_dphi_swing": x_end[n_q + 1],
                "knee_at_contact_deg": math.nan, "torso_lean_deg": math.nan}


class KneedTask(WalkerTask):
    """The Kneed Walker, thesis ch. 4: phases of fixed knee-limit modes."""

    def build_params(self, slope_rad, params):
        return with_overrides(KneedParams(slope=slope_rad), params)

    def build_model(self, slope_rad, params):
        return KneedWalker(self.build_params(slope_rad, params))

    def step_problem(self, knee_sequence, intervals, limit_cycle, **common):
        phases = split_phases(KNEE_SEQUENCES[knee_sequence], intervals)
        weights = {} if limit_cycle else dict(self.torque_weights)
        impulse = 0.0 if limit_cycle else self.impulse_weight
        return StepProblem(phases=phases, torque_weights=weights, impulse_weight=impulse,
                           impulse_power=self.impulse_power, **common)

    def state_guess(self, model, problem, knee_sequence, length, duration):
        alpha = np.arcsin(min(0.9, length / (2 * model.params.leg_length)))
        guess: dict[str, np.ndarray] = {}
        start = 0.0
        for i, (phase, (_, fraction)) in enumerate(zip(problem.phases, KNEE_SEQUENCES[knee_sequence])):
            s = start + fraction * problem.method.point_times(phase.intervals)
            start += fraction
            X = np.zeros((len(s), 10))
            X[:, 0] = -model.params.slope / 3
            X[:, 1] = alpha - 2 * alpha * s
            X[:, 2] = X[:, 1] - (0.0 if phase.locked[0] else 0.1 * np.sin(np.pi * s))
            X[:, 3] = -alpha + 2 * alpha * s
            X[:, 4] = X[:, 3] - (0.0 if phase.locked[1] else 0.6 * np.sin(np.pi * np.minimum(s / 0.7, 1.0)))
            X[:, 6:8] = -2 * alpha / duration
            X[:, 8:10] = 2 * alpha / duration
            W = np.zeros((len(s), 2))
            W[:, 0], W[:, 1] = 0.5 * phase.locked[0], 0.1 * phase.locked[1]
            guess.update({f"X{i}": X, f"A{i}": np.zeros((len(s), 5)), f"W{i}": W, f"T{i}": [[fraction * duration]]})
        return guess

    def row_quantities(self, states, n_q, slope_deg):
        x_end = states[-1]
        return {"pre_impact_dphi_stance": x_end[n_q + 1], "pre_impact_dphi_swing": x_end[n_q + 3],
                "knee_at_contact_deg": math.degrees(x_end[3] - x_end[4]),
                "torso_lean_deg": -(math.degrees(float(np.mean(states[:, 0]))) + slope_deg)}


def split_phases(sequence, intervals: int) -> tuple[Phase, ...]:
    """Phases of a knee sequence with ``intervals`` in total, in the guessed proportions
    (at least 2 intervals each)."""
    counts = [max(2, int(round(fraction * intervals))) for _, fraction in sequence]
    counts[0] += intervals - sum(counts)
    if counts[0] < 2:
        raise ValueError(f"{intervals} intervals are too few for {len(sequence)} phases")
    return tuple(Phase(locked, n) for (locked, _), n in zip(sequence, counts))


# kappa may be negative: slow, long steps need a hip torque that slows the swing leg
ANTHROPOMORPHIC = AnthropomorphicTask(
    name="anthropomorphic",
    control_bounds={"kappa": (-20.0, 50.0), "iota": (0.0, 2.0)},
    control_guess={"kappa": 0.7, "iota": 0.05},
    default_intervals=80,
    table_axes={"speed_kmh": (2.0, 7.0, 11), "step_length_m": (0.5, 1.2, 15), "slope_deg": (0.0, 0.0, 1)},
)
KNEED = KneedTask(
    name="kneed",
    control_bounds={"kK1": (0.0, 100.0), "dK1": (0.0, 10.0), "kK2": (0.0, 100.0), "dK2": (0.0, 10.0),
                    "phi0K2": (-1.0, 2.0), "kH": (0.0, 100.0), "kTo": (0.0, 200.0), "phi0To": (-1.0, 1.0),
                    "dTo": (0.0, 50.0), "iota": (1e-6, 2.0)},
    control_guess={"kK1": 1.0, "dK1": 0.05, "kK2": 0.1, "dK2": 0.05, "phi0K2": 0.0, "kH": 1.0,
                   "kTo": 5.0, "phi0To": 0.0, "dTo": 0.2, "iota": 0.05},
    default_intervals=54,
    default_method="radau5",
    table_axes={"speed_kmh": (3.0, 7.0, 9), "step_length_m": (0.5, 1.0, 6), "slope_deg": (-4.3, 4.3, 5)},
    torque_weights={"stance_knee": 0.3, "hip": 0.007, "swing_knee": 0.007, "torso": 0.034},
    impulse_weight=0.62,
    impulse_power=1.5,
    has_knees=True,
    coarse_intervals=40,
    cold_from_level=True,
    table_extra_fields=("knee_sequence", "candidates"),
    slope_axis=True,
    default_knee_sequence=THESIS_FAMILY,
)
WALKERS: Mapping[str, WalkerTask] = MappingProxyType({w.name: w for w in (ANTHROPOMORPHIC, KNEED)})
MODELS = tuple(sorted(WALKERS))


def walker_task(name: str) -> WalkerTask:
    """The task object of the walker called ``name`` (the CLI's ``--model``)."""
    try:
        return WALKERS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose from {MODELS}") from None
