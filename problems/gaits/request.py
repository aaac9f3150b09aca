"""What a gait search is asked for: :class:`GaitRequest`, validated when built, and the
targets it puts into the step NLP's parameters.

Any units: the step-period bounds and the limit-cycle guesses default to multiples of the
model's pendulum period P = 2 pi sqrt(L/g) (``dynamics.walkers.params.pendulum_period``)
and leg length L, so a walker with g = L = 1 (Garcia et al. 1998) is searched on the same
footing as a human-sized one (L = 1 m, g = 9.81 m/s^2: P = 2.006 s)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from dynamics.walkers.params import pendulum_period
from ocp.transcription import method_from_name
from problems.gaits.walkers import AUTO, KNEE_SEQUENCES, KNEE_SETTINGS, WalkerTask, walker_task

KMH = 1 / 3.6
"""m/s per km/h."""
MIN_PERIOD_FRACTION = 0.1
"""Default lower bound of the step period, in pendulum periods (0.2006 s at human scale)."""
MAX_PERIOD_FRACTION = 1.5
"""Default upper bound of the step period, in pendulum periods (3.01 s at human scale;
Garcia's stable gait takes 0.618 of it, 3.8825 time units)."""
GUESS_PERIOD_FRACTION = 0.25
"""Default guessed step period of a limit-cycle search, in pendulum periods (0.50 s)."""
GUESS_LENGTH_FRACTION = 0.7
"""Default guessed step length of a limit-cycle search, in leg lengths (0.7 m)."""
MIN_STEP_FRACTION = 0.05
"""A step shorter than this many leg lengths is standing, not walking: a limit-cycle
search rejects it (the periodic step of length 0 satisfies every other constraint)."""


@dataclass(frozen=True)
class GaitRequest:
    """What to search for. Speeds in km/h and slopes in degrees as on the command line;
    ``speed_kmh``/``step_length`` None leave them free (limit-cycle search), and then the
    ``guess_*`` values shape the initial guess. ``min_period``/``max_period`` bound the
    step (s). Left None, the guesses and bounds are set from the model's own scales when
    the request is built (see the module docstring and the ``*_FRACTION`` constants; a
    ``dataclasses.replace`` keeps the resolved values, so give new bounds when replacing
    ``params`` by ones of another scale).
    ``model`` names the walker (the CLI string); :attr:`walker` is its task object."""

    model: str = "kneed"
    slope_deg: float = 0.0
    speed_kmh: float | None = 5.0
    step_length: float | None = 0.7
    fixed_controls: Mapping[str, float] = field(default_factory=dict)
    params: Mapping[str, float] = field(default_factory=dict)
    method: str | None = None
    nodes: int = 0
    knee_sequence: str = AUTO
    guess_speed_kmh: float | None = None
    guess_step_length: float | None = None
    max_period: float | None = None
    min_period: float | None = None

    def __post_init__(self) -> None:
        walker = walker_task(self.model)
        if self.method is None:  # frozen dataclass: resolved once, here
            object.__setattr__(self, "method", walker.default_method)
        method_from_name(self.method)
        if not math.isfinite(self.slope_deg) or abs(self.slope_deg) >= 45:
            raise ValueError(f"slope must be a finite angle within +-45 degrees, got {self.slope_deg}")
        if self.speed_kmh is not None and not (math.isfinite(self.speed_kmh) and self.speed_kmh > 0):
            raise ValueError(f"speed must be a positive number of km/h, got {self.speed_kmh}")
        if self.step_length is not None and not (math.isfinite(self.step_length) and self.step_length > 0):
            raise ValueError(f"step length must be a positive number of metres, got {self.step_length}")
        if self.nodes and self.nodes < 2:
            raise ValueError(f"nodes must be >= 2, got {self.nodes}")
        if self.knee_sequence not in KNEE_SEQUENCES and self.knee_sequence not in KNEE_SETTINGS:
            raise ValueError(f"unknown knee sequence {self.knee_sequence!r}; choose from "
                             f"{sorted(KNEE_SEQUENCES)} or one of {KNEE_SETTINGS}")
        for name, value in self.fixed_controls.items():
            if not math.isfinite(value):
                raise ValueError(f"control {name} must be finite, got {value}")
        model = self.build_model()
        self._resolve_scales(model)
        unknown = sorted(set(self.fixed_controls) - set(model.control_names))
        if unknown:
            raise ValueError(f"unknown control(s) {unknown} for the {self.model} walker; known: {list(model.control_names)}")
        if self.limit_cycle and len(self.fixed_controls) != len(model.control_names):
            free = [c for c in model.control_names if c not in self.fixed_controls]
            raise ValueError(f"a limit-cycle search (no speed or step-length target) needs every control fixed; free: {free}")

    def _resolve_scales(self, model) -> None:
        """Fill the ``None`` guesses and period bounds from the model's pendulum period
        and leg length, then check them (frozen dataclass: set once, here)."""
        period = pendulum_period(model.params)
        length = model.params.leg_length
        defaults = {"min_period": MIN_PERIOD_FRACTION * period, "max_period": MAX_PERIOD_FRACTION * period,
                    "guess_step_length": GUESS_LENGTH_FRACTION * length}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        if self.guess_speed_kmh is None:
            object.__setattr__(self, "guess_speed_kmh", self.guess_step_length / (GUESS_PERIOD_FRACTION * period) / KMH)
        for name in ("guess_speed_kmh", "guess_step_length", "min_period", "max_period"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name.replace('_', ' ')} must be a positive number, got {value}")
        if not self.min_period < self.max_period:
            raise ValueError(f"min period ({self.min_period:g} s) must be below max period ({self.max_period:g} s)")

    @property
    def min_step_length(self) -> float:
        """Shortest step (m) a limit-cycle search accepts as walking (``MIN_STEP_FRACTION`` L)."""
        return MIN_STEP_FRACTION * self.walker.build_params(math.radians(self.slope_deg), self.params).leg_length

    @property
    def walker(self) -> WalkerTask:
        return walker_task(self.model)

    @property
    def limit_cycle(self) -> bool:
        return self.speed_kmh is None and self.step_length is None

    @property
    def intervals(self) -> int:
        return self.nodes or self.walker.default_intervals

    def build_model(self):
        """The walker with the slope and parameter overrides (raises on unknown names)."""
        return self.walker.build_model(math.radians(self.slope_deg), self.params)


def targets(request: GaitRequest) -> tuple[float, float]:
    """(speed m/s, step length m) for the NLP parameters; guesses when free."""
    speed = (request.speed_kmh if request.speed_kmh is not None else request.guess_speed_kmh) * KMH
    return speed, request.step_length if request.step_length is not None else request.guess_step_length
