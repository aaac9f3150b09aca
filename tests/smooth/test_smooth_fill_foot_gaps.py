"""SmoothOptions.fill_foot_gaps (smooth-feet's gap fill; the default since 8eca87a): the
smoother refits its kinematic fit by problems.mocap.gap_fill.fill_gaps only when it is set,
right after the fit and before anything else uses it (off: the fit as it is)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth import smoother
from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions, smooth_motion

DATA = Path(__file__).resolve().parents[1] / "data"


class _Stop(Exception):
    """Raised by the progress callback at the first line after the fit."""


def test_fill_foot_gaps_refits_the_kinematic_fit_only_when_asked(monkeypatch):
    m = read_motion(DATA / "deepmimic_walk.h5")
    motion = Motion(m.fps, m.up, "first 0.4 s", m.names, np.array(m.positions)[:13], subject=m.subject)
    calls = []

    def fill(mot, fit, smoothness):
        calls.append((mot, fit, smoothness))
        return fit, []

    def progress(line: str) -> None:
        if line.startswith("kinematic fit"):
            raise _Stop(line)

    monkeypatch.setattr(smoother, "fill_gaps", fill)
    for flag in (False, True):
        with pytest.raises(_Stop):
            smooth_motion(motion, SmoothOptions(fill_foot_gaps=flag), progress)
    assert len(calls) == 1
    mot, fit, smoothness = calls[0]
    assert mot is motion and smoothness == INIT_SMOOTHNESS_S and fit.q.shape[0] == motion.n_frames
