"""Item 6's video targets (pelvis-relative <= 70 mm, absolute <= 120 mm) on the committed
video cases (``results/track/video-<commit>/metrics.json``, written by ``python -m
problems.track.evaluation --video-only``; running them takes minutes, so the test reads the
committed numbers). Not met: a strict expected failure with the measured numbers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from problems.track.evaluation_report import TARGETS_MM

RESULTS = Path(__file__).resolve().parents[2] / "results" / "track"


def _cases() -> list[dict]:
    dirs = sorted(RESULTS.glob("video-*/metrics.json"))
    assert len(dirs) == 1, f"expected one current results/track/video-*/ directory, found {dirs}"
    return json.loads(dirs[0].read_text())["cases"]


def test_committed_video_cases_are_complete() -> None:
    cases = _cases()
    assert {c["clip"] for c in cases} == {"walk", "opensim_walk", "turning_walk"}
    assert {c["prior"] for c in cases} == {"anthropomorphic", "kinematic"}
    assert all(c["likelihood"] == "video" and c["frames"] > 0 for c in cases)


@pytest.mark.xfail(strict=True, reason="item 6 video targets 70 / 120 mm (rel / abs) not met: results/track/"
                                       "video-86d180e (100 particles, seed 0) rel / abs mm AW walk 71 / 275, "
                                       "OpenSim 105 / 251, turning 282 / 1969 (lost at frame 151); kinematic "
                                       "265 / 830, 64 / 120.1, 135 / 374")
def test_video_targets() -> None:
    rel_target, abs_target = TARGETS_MM["video"]
    misses = [(c["clip"], c["prior"], round(c["rel_mm"]), round(c["abs_mm"])) for c in _cases()
              if not (c["rel_mm"] <= rel_target and c["abs_mm"] <= abs_target)]
    assert not misses, misses
