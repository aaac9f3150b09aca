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
RUN = "1b1d205-60hz"
SUMMARY = RESULTS / RUN / "summary.json"

NOT_MET = {
    "accel_half_butterworth": "1.51 ratio",
    "skate_3mm": "22.6 mm",
    "float_3mm": "16.2 mm",
    "ground_offset_2cm": "57.8 mm",
}
"""id -> the measured value (summary.json's value_text) of every target the run misses."""
NOTES = {
    "accel_half_butterworth": "unreachable on the run: its clean accelerations alone are 1.09x (global) / 1.02x "
                              "(relative) Butterworth's error and the best zero-lag Butterworth in hindsight 0.88x / "
                              "0.86x (python -m problems.smooth.accel_floor); the smoother adds a 6-30 Hz zig-zag, "
                              "largest in the arms and the feet at the contact changes (accel_where_*.txt of the run; "
                              "run-relative 54.12 at sigma_dforce 0.45, 52.12 (1.45x) at 0.5, 1.39x at 822e4d7 before the gap fill); the looser root torque and data "
                              "term (sigma_rtau 0.1, sigma_e 0.036) on the whole run-relative case at 822e4d7: 1.39x -> "
                              "1.45x, MPJPE 56.67 -> 65.38 mm (results/smooth/accel_lever)",
    "skate_3mm": "deepmimic_jump-relative (22.56 mm; 21.65 at sigma_dforce 0.5, 14.47 at 0.4; 20.72 at 53f68c3); the worst before, "
                 "deepmimic_walk-global's swing foot in the corpus gap of its left foot (20.92 mm at 822e4d7, "
                 "results/smooth_feet/53f68c3/README.md), is 8.14 mm with the gap-filled start (8eca87a)",
    "ground_offset_2cm": "deepmimic_jump-relative (57.8 mm; 57.7 at sigma_dforce 0.5; 65.6 at 53f68c3, where the result did not leave the ground in "
                         "the 45 flight frames: 107.4 mm there, its lowest sole -6.3 mm against the clean 107.5; 35.3 mm "
                         "over contact): results/smooth/offset_split/offset_split_53f68c3-60hz.txt",
    "float_3mm": "deepmimic_run-relative (16.16 mm; 14.58 at sigma_dforce 0.5; 18.85 at 53f68c3, its soles 13.8 mm above its plane over the clean "
                 "stances on average, -5.9 at sigma_dforce 1.1: results/smooth/offset_split/offset_split_53f68c3-60hz.txt; "
                 "0.75 at sigma_dforce 0.4, results/smooth/dforce_lever/corpus-2172308)",
}
"""id -> why a missed target is missed (measured elsewhere; quoted in the xfail reason)."""
MET: tuple[str, ...] = ("mpjpe_below_every_baseline", "mpjpe_gain_15pct", "penetration_2mm", "ground_angle_1deg",
                        "gravity_1deg", "root_force_5pct", "grf_corr_0p8", "grf_peak_20pct")
CODE = {"global": "1b1d205", "relative": "1b1d205"}
"""Smoother code per corpus variant: every case was re-solved at 1b1d205 (session 16: the feet's force smoothness
``FootTerms.sigma_dforce`` 0.45; the start refits whole-foot gaps since 8eca87a; gravity tied to the normal on
world-frame tracks since 822e4d7)."""


def _targets() -> dict[str, dict]:
    return {t["id"]: t for t in json.loads(SUMMARY.read_text())["targets"]["targets"]}


def test_one_current_results_directory():
    """results/smooth holds this corpus run only (superseded runs are in git history; a corpus
    run is a directory with a summary.json or clips/), beside the runs of the CLI on the shared
    clips (``<commit>-cli``, no corpus summary) and the one-off diagnoses' scripts and outputs.
    Every case was smoothed at 1b1d205 (session 16: sigma_dforce 0.45; :data:`CODE`; results/README.md
    "Smoothing")."""
    runs = [p.name for p in RESULTS.iterdir() if (p / "summary.json").is_file() or (p / "clips").is_dir()]
    assert sorted(runs) == [RUN]
    assert not list(RESULTS.glob("*-cli/summary.json"))
    summary = json.loads(SUMMARY.read_text())
    code = summary["smoother_code"]
    assert {case: CODE[case.rsplit("-", 1)[1]] for case in code} == code
    assert len(code) == 8 and set(summary["smoother_rate_hz"].values()) == {60.0}


def test_every_target_is_listed_once():
    assert sorted(_targets()) == sorted(set(NOT_MET) | set(MET))
    assert not set(NOT_MET) & set(MET)


def test_not_met_reasons_are_the_summary_numbers():
    """The xfail reasons quote the run's own numbers (not stale copies), and every note explains
    a target the run misses (a met target keeps no note)."""
    assert {t: _targets()[t]["value_text"] for t in NOT_MET} == NOT_MET
    assert set(NOTES) <= set(NOT_MET)


def test_targets_met():
    """Every target the run meets (a case not run fails every 'every clip' target)."""
    for target in MET:
        assert _targets()[target]["pass"], _targets()[target]["value_text"]


@pytest.mark.parametrize("target", [pytest.param(t, marks=pytest.mark.xfail(
    strict=True, reason=f"measured: {v}" + (f"; {NOTES[t]}" if t in NOTES else "")))
                                    for t, v in NOT_MET.items()])
def test_target_not_met(target):
    assert _targets()[target]["pass"], _targets()[target]["value_text"]
