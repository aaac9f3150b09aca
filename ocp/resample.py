"""Warm starts across meshes: a solution of one step problem resampled onto another with
the same phases (any intervals or collocation method), e.g. for mesh refinement
(``problems.gaits.strategy``). Times are fractions of each phase; units as the problem's."""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ocp.hybrid import StepProblem


def resample_guess(problem: StepProblem, values: Mapping[str, np.ndarray], target: StepProblem) -> dict[str, np.ndarray]:
    """A guess for ``target`` (same phases, any intervals or method) from a solution of
    ``problem``: states by the source method's own interpolation, accelerations and limit
    torques linearly, durations and controls as they are."""
    if len(problem.phases) != len(target.phases):
        raise ValueError("resampling needs the same number of phases")
    guess = {"P": np.asarray(values["P"])}
    for i, (src, dst) in enumerate(zip(problem.phases, target.phases)):
        s_src = problem.method.point_times(src.intervals)
        s_dst = target.method.point_times(dst.intervals)
        X = np.asarray(values[f"X{i}"])
        n_q = X.shape[1] // 2
        F = np.hstack([X[:, n_q:], np.asarray(values[f"A{i}"])]) * float(np.asarray(values[f"T{i}"]).squeeze())
        guess[f"X{i}"] = problem.method.interpolate(s_src, X, F, s_dst)
        for block in ("A", "W"):
            name = f"{block}{i}"
            if name in values:
                data = np.asarray(values[name])
                guess[name] = np.column_stack([np.interp(s_dst, s_src, col) for col in data.T]) if data.size else data
        guess[f"T{i}"] = np.asarray(values[f"T{i}"])
    return guess
