"""strategy._matching_guess: a stored warm iterate from up to MATCHED_LEVELS refinements above
the request's mesh (the ladder stage stores optima on 183 intervals of the KW table's 54)
is resampled onto the request's mesh; from a finer mesh it fits no level (None)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ocp.hybrid import step_layout
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.strategy import MATCHED_LEVELS, _matching_guess, _refined


def test_a_warm_iterate_three_levels_finer_is_resampled_and_four_is_not():
    request = GaitRequest(model="kneed", speed_kmh=5.0, step_length=0.7, slope_deg=4.3,
                          knee_sequence="strike-release", method="radau5", nodes=54)
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    levels = [54]
    for _ in range(MATCHED_LEVELS + 1):
        levels.append(_refined(levels[-1]))
    assert levels[MATCHED_LEVELS] == 183
    source = step_problem(dataclasses.replace(request, nodes=183), model, 183)
    layout = step_layout(source)
    warm = layout.pack({name: np.full(b.shape, 0.1) for name, b in layout.blocks.items()})
    guess = _matching_guess(request, problem, warm)
    assert guess is not None and guess.shape == (step_layout(problem).size,)
    assert np.allclose(step_layout(problem).unpack(guess)["P"], 0.1)      # controls as they are
    too_fine = step_layout(step_problem(dataclasses.replace(request, nodes=levels[-1]), model, levels[-1]))
    assert _matching_guess(request, problem, np.zeros(too_fine.size)) is None
