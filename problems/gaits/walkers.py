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

KNEE_SEQUENCES: Mapping[str, tuple[tuple[tuple[bool, bool], float], ...]] = MappingProxyType({
    "strike-release": (((True, False), 0.6), ((True, True), 0.25), ((False, True), 0.15)),
    "strike": (((True, False), 0.7), ((True, True), 0.3)),
    "free": (((False, False), 1.0),),
    "bent-contact": (((False, False), 0.2), ((True, False), 0.65), ((False, False), 0.15)),
})
"""Per phase (stance knee locked, swing knee locked) and the guessed fraction of the step.

strike-release: heel strike with both knees straight; the stance knee is held at its
limit from contact through mid-stance while the swing knee swings, the swing knee
extends onto its limit before contact, and the stance knee is released for push-off.
strike: the same without the push-off release. free: neither limit is reached all step.
bent-contact: heel strike with a BENT swing knee (thesis Fig. 4.2 uphill): the new stance
knee starts off its limit, extends and strikes its limit early in stance (a knee strike,
(4.6)), is held there through mid-stance and released for push-off; the swing knee stays
off its limit all step, so it is still bent when the heel strikes."""
# "auto" searches these sequences and keeps the cheapest gait that re-simulates: "free"
# (no limit is ever reached; fast, and the one that solves uphill) first
AUTO = "auto"
AUTO_CANDIDATES = ("free", "strike-release")
THESIS = "thesis"
THESIS_CANDIDATES = ("strike-release", "bent-contact")
"""The Kneed Walker gait family of the thesis (ch. 4.1.2-4.1.3, following McGeer's kneed
walkers [71]; Fig. 4.2), the knee-sequence setting ``thesis``: tried in this order at
each point, the first that is solved is kept. ``strike-release`` where it walks: the
stance knee is held at its limit from heel strike (the kneecap's virtual torque (4.8)
carries the body, so the stance-knee spring kK1 does no work there), the swing knee
extends onto its limit before contact, and the stance knee is released for push-off.
Where no strike-release gait exists (uphill: at 4.3 deg IPOPT finds its NLP
infeasible), ``bent-contact``: heel strike on a bent knee that then locks, the "knee
bend at contact while walking up hill" of Fig. 4.2. ``free`` (both knees off their
limits all step, the stance knee balanced by its spring) is cheaper by 2-4 times under
cost (4.9) but violently unstable (max |Floquet multiplier| median 121 in its table,
the balanced stance knee being the growing mode), so it is a separate, labelled table
(``results/gaits/kneed_free``)."""
THESIS_FAMILY = THESIS
KNEE_SETTINGS = (AUTO, THESIS)
"""Knee-sequence settings that stand for several concrete sequences (``candidates``)."""

BENT_CONTACT_GUESS_RAD = 0.15
"""Knee bend at heel strike (rad) in the initial guess of a sequence that strikes on a bent knee."""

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
    ``THESIS`` (strike-release, else bent-contact) for the Kneed Walker; irrelevant
    without knees."""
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
        """The concrete knee sequences behind ``knee_sequence`` (``auto``, ``thesis``: several)."""
        if self.has_knees and knee_sequence == AUTO:
            return AUTO_CANDIDATES
        if self.has_knees and knee_sequence == THESIS:
            return THESIS_CANDIDATES
        return (knee_sequence,)

    def first_solved_wins(self, knee_sequence: str) -> bool:
        """Whether the candidates of ``knee_sequence`` are a preference order (``thesis``:
        the first one solved is kept, later ones are not tried) rather than rivals
        (``auto``: the cheapest solved gait is kept)."""
        return self.has_knees and knee_sequence == THESIS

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
        sequence = KNEE_SEQUENCES[knee_sequence]
        # a sequence that starts with the stance knee free and locks it later starts bent
        # (heel strike on a bent knee): the stance knee straightens over the first phase,
        # and the swing knee, free at contact, ends with the same bend
        bent = BENT_CONTACT_GUESS_RAD if not sequence[0][0][0] and any(m[0] for m, _ in sequence) else 0.0
        first = sequence[0][1]
        guess: dict[str, np.ndarray] = {}
        start = 0.0
        for i, (phase, (_, fraction)) in enumerate(zip(problem.phases, sequence)):
            s = start + fraction * problem.method.point_times(phase.intervals)
            start += fraction
            X = np.zeros((len(s), 10))
            X[:, 0] = -model.params.slope / 3
            X[:, 1] = alpha - 2 * alpha * s
            stance_bend = 0.1 * np.sin(np.pi * s) + bent * np.clip(1 - s / first, 0.0, 1.0)
            X[:, 2] = X[:, 1] - (0.0 if phase.locked[0] else stance_bend)
            X[:, 3] = -alpha + 2 * alpha * s
            swing_bend = 0.6 * np.sin(np.pi * np.minimum(s / 0.7, 1.0)) + bent * np.clip((s - 0.7) / 0.3, 0.0, 1.0)
            X[:, 4] = X[:, 3] - (0.0 if phase.locked[1] else swing_bend)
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


def stacked(problem: StepProblem, values: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times s, states, accelerations) of a solution's points, phases concatenated."""
    times, states, accelerations, start = [], [], [], 0.0
    for i, phase in enumerate(problem.phases):
        duration = float(np.asarray(values[f"T{i}"]).squeeze())
        times.append(start + duration * problem.method.point_times(phase.intervals))
        states.append(np.asarray(values[f"X{i}"]))
        accelerations.append(np.asarray(values[f"A{i}"]))
        start += duration
    return np.concatenate(times), np.vstack(states), np.vstack(accelerations)


def resequenced_guess(source: StepProblem, values: Mapping[str, np.ndarray], target: StepProblem,
                      target_sequence: str) -> dict[str, np.ndarray]:
    """A Kneed Walker guess for ``target`` (another knee sequence) from a solution
    ``values`` of ``source``: states and accelerations interpolated linearly in the
    step's normalised time, the target's phases in its sequence's guessed fractions of the
    source's step duration, knees put exactly on their limits where the target holds them
    (angles and rates equal), limit torques at the heuristic guess's values there and zero
    elsewhere, controls as they are. Why: a cold Kneed Walker search on a slope takes
    minutes and failed at 4.3 deg (bent-contact, 5 km/h, 0.7 m: IPOPT iteration cap after
    507 s), while a neighbour's strike-release optimum is the same walk but for the knee
    modes. The target's limit constraints need not hold at the guess; IPOPT restores them."""
    t, X_src, A_src = stacked(source, values)
    duration = sum(float(np.asarray(values[f"T{i}"]).squeeze()) for i in range(len(source.phases)))   # s
    t = t / duration
    n_q = X_src.shape[1] // 2
    sequence = KNEE_SEQUENCES[target_sequence]
    bent = BENT_CONTACT_GUESS_RAD if not sequence[0][0][0] and any(m[0] for m, _ in sequence) else 0.0
    first = sequence[0][1]
    guess: dict[str, np.ndarray] = {"P": np.asarray(values["P"])}
    at = 0.0
    for i, (phase, (_, fraction)) in enumerate(zip(target.phases, sequence)):
        s = at + fraction * target.method.point_times(phase.intervals)
        at += fraction
        X = np.column_stack([np.interp(s, t, col) for col in X_src.T])
        A = np.column_stack([np.interp(s, t, col) for col in A_src.T])
        # a sequence striking on a bent knee: the heuristic guess's bends (``state_guess``)
        # added, so that the free knees start off their limits
        X[:, 2] -= 0.0 if phase.locked[0] else bent * np.clip(1 - s / first, 0.0, 1.0)
        X[:, 4] -= 0.0 if phase.locked[1] else bent * np.clip((s - 0.7) / 0.3, 0.0, 1.0)
        W = np.zeros((len(s), 2))
        for j, (shank, torque) in enumerate(((2, 0.5), (4, 0.1))):   # stance, swing knee
            if phase.locked[j]:
                X[:, shank], X[:, n_q + shank] = X[:, shank - 1], X[:, n_q + shank - 1]
                A[:, shank] = A[:, shank - 1]
                W[:, j] = torque
        guess.update({f"X{i}": X, f"A{i}": A, f"W{i}": W, f"T{i}": [[fraction * duration]]})
    return guess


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
    table_extra_fields=("knee_sequence", "candidates", "evidence"),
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
