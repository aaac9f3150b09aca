"""bench.gaits_deep_refine.refined_row: deeper refinements only of a converged gait that
fails the judge with a transcription error below REFINE_BELOW, at most ``deep``, keeping
the last converged level (stand-in searches, no solve)."""

from types import SimpleNamespace

import numpy as np

from bench import gaits_deep_refine as deep_refine


def _gait(intervals, status="failed", success=True, error=5e-5):
    return SimpleNamespace(status=status, reason="exact orbit is 0.00012 from the transcription",
                           request=SimpleNamespace(intervals=intervals), problem=SimpleNamespace(intervals=intervals),
                           solution=SimpleNamespace(success=success, cost=0.8), transcription_error=error,
                           floquet=np.array([2.0]))


def _run(monkeypatch, first, levels, deep):
    monkeypatch.setattr(deep_refine, "find_gait", lambda *a, **k: first)
    found = iter(levels)
    monkeypatch.setattr(deep_refine, "finer", lambda gait: next(found))
    solution = SimpleNamespace(w=None, lam_g=None, lam_x=None)
    return deep_refine.refined_row(None, solution, deep)


def test_deeper_until_solved(monkeypatch):
    row = _run(monkeypatch, _gait(122), [_gait(183), _gait(275, "solved", error=1e-8), _gait(413)], deep=3)
    assert (row["status"], row["intervals"], row["deeper"]) == ("solved", 275, 2)


def test_no_deeper_refinement_of_a_scuff_or_without_deep(monkeypatch):
    assert _run(monkeypatch, _gait(122, error=9.6), [_gait(183)], deep=2)["deeper"] == 0
    assert _run(monkeypatch, _gait(122), [_gait(183)], deep=0)["intervals"] == 122


def test_a_failed_deeper_solve_keeps_the_last_converged_level(monkeypatch):
    row = _run(monkeypatch, _gait(122), [_gait(183), _gait(275, success=False)], deep=2)
    assert (row["intervals"], row["deeper"], row["status"]) == (183, 1, "failed")
