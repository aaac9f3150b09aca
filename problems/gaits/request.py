"""What a gait search is asked for: :class:`GaitRequest`, validated when built, and the
targets it puts into the step NLP's parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from ocp.transcription import method_from_name
from problems.gaits.walkers import AUTO, KNEE_SEQUENCES, WalkerTask, walker_task

KMH = 1 / 3.6
"""m/s per km/h."""


@dataclass(frozen=True)
class GaitRequest:
    """What to search for. Speeds in km/h and slopes in degrees as on the command line;
    ``speed_kmh``/``step_length`` None leave them free (limit-cycle search), and then the
    ``guess_*`` values shape the initial guess. ``max_period`` bounds the step (s).
    ``model`` names the walker (the CLI string); :attr:`walker` is its task object."""

    model: str = "kneed"
    slope_deg: float = 0.0
    speed_kmh: float | None = 5.0
    step_length: float | None = 0.7
    fixed_controls: Mapping[str, float] = field(default_factory=dict)
    params: Mapping[str, float] = field(default_factory=dict)
    method: str = "hermite-simpson"
    nodes: int = 0
    knee_sequence: str = AUTO
    guess_speed_kmh: float = 5.0
    guess_step_length: float = 0.7
    max_period: float = 3.0

    def __post_init__(self) -> None:
        walker_task(self.model)
        method_from_name(self.method)
        if not math.isfinite(self.slope_deg) or abs(self.slope_deg) >= 45:
            raise ValueError(f"slope must be a finite angle within +-45 degrees, got {self.slope_deg}")
        if self.speed_kmh is not None and not (math.isfinite(self.speed_kmh) and self.speed_kmh > 0):
            raise ValueError(f"speed must be a positive number of km/h, got {self.speed_kmh}")
        if self.step_length is not None and not (math.isfinite(self.step_length) and self.step_length > 0):
            raise ValueError(f"step length must be a positive number of metres, got {self.step_length}")
        if not (self.guess_speed_kmh > 0 and self.guess_step_length > 0 and self.max_period > 0.2):
            raise ValueError("guess speed and step length must be positive and max period > 0.2 s")
        if self.nodes and self.nodes < 2:
            raise ValueError(f"nodes must be >= 2, got {self.nodes}")
        if self.knee_sequence not in KNEE_SEQUENCES and self.knee_sequence != AUTO:
            raise ValueError(f"unknown knee sequence {self.knee_sequence!r}; choose from {sorted(KNEE_SEQUENCES)} or {AUTO!r}")
        for name, value in self.fixed_controls.items():
            if not math.isfinite(value):
                raise ValueError(f"control {name} must be finite, got {value}")
        model = self.build_model()
        unknown = sorted(set(self.fixed_controls) - set(model.control_names))
        if unknown:
            raise ValueError(f"unknown control(s) {unknown} for the {self.model} walker; known: {list(model.control_names)}")
        if self.limit_cycle and len(self.fixed_controls) != len(model.control_names):
            free = [c for c in model.control_names if c not in self.fixed_controls]
            raise ValueError(f"a limit-cycle search (no speed or step-length target) needs every control fixed; free: {free}")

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
