"""Issue 12 item 5's twelve targets on the committed corpus evaluation ``results/smooth/<RUN>``
(the command that made it and its code revision are in its ``summary.json`` and
``metrics.md``; results/README.md "Smoothing" says where it ran). A target met is a plain
test; a target not met is a strict xfail whose reason carries the measured number (the
summary's ``value_text``), so that meeting it later turns the test into an XPASS failure and
forces the marker's removal. Reads JSON only (fast)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[2] / "results" / "smooth"
RUN = "3263d3e-60hz"
SUMMARY = RESULTS / RUN / "summary.json"

NOT_MET = {
    "accel_half_butterworth": "1.74 ratio",
    "skate_3mm": "37 mm",
    "float_3mm": "35.3 mm",
    "ground_angle_1deg": "5.06 deg",
    "ground_offset_2cm": "65.1 mm",
    "gravity_1deg": "4.75 deg",
    "grf_corr_0p8": "0.531 ",
    "grf_peak_20pct": "401 %",
}
"""id -> the measured value (summary.json's value_text) of every target the run misses."""
MET: tuple[str, ...] = ("mpjpe_below_every_baseline", "mpjpe_gain_15pct", "penetration_2mm", "root_force_5pct")


def _targets() -> dict[str, dict]:
    return {t["id"]: t for t in json.loads(SUMMARY.read_text())["targets"]["targets"]}


def test_one_current_results_directory():
    """results/smooth holds this run only (superseded runs are in git history)."""
    assert sorted(p.name for p in RESULTS.iterdir()) == [RUN]
    summary = json.loads(SUMMARY.read_text())
    assert set(summary["smoother_code"].values()) == {"3263d3e"}
    assert set(summary["smoother_rate_hz"].values()) == {60.0}


def test_every_target_is_listed_once():
    assert sorted(_targets()) == sorted(set(NOT_MET) | set(MET))
    assert not set(NOT_MET) & set(MET)


def test_targets_met():
    """Every target the run meets (a case not run fails every 'every clip' target)."""
    for target in MET:
        assert _targets()[target]["pass"], _targets()[target]["value_text"]


@pytest.mark.parametrize("target", [pytest.param(t, marks=pytest.mark.xfail(strict=True, reason=f"measured: {v}"))
                                    for t, v in NOT_MET.items()])
def test_target_not_met(target):
    assert _targets()[target]["pass"], _targets()[target]["value_text"]
