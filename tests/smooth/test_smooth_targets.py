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
RUN = "822e4d7-60hz"
SUMMARY = RESULTS / RUN / "summary.json"

NOT_MET = {
    "accel_half_butterworth": "1.39 ratio",
    "skate_3mm": "20.9 mm",
    "float_3mm": "18.8 mm",
    "ground_offset_2cm": "65.6 mm",
    "grf_peak_20pct": "21 %",
}
"""id -> the measured value (summary.json's value_text) of every target the run misses."""
NOTES = {
    "accel_half_butterworth": "unreachable on the run: its clean accelerations alone are 1.09x (global) / 1.02x "
                              "(relative) Butterworth's error and the best zero-lag Butterworth in hindsight 0.88x / "
                              "0.86x (python -m problems.smooth.accel_floor); the smoother adds a 6-30 Hz zig-zag, "
                              "largest in the arms and the feet at the contact changes (accel_where_*.txt of the run); the looser "
                              "root torque and data term (sigma_rtau 0.1, sigma_e 0.036) on the whole run-relative case: "
                              "1.39x -> 1.45x, MPJPE 56.67 -> 65.38 mm (results/smooth/accel_lever)",
    "grf_peak_20pct": "opensim_gait2354_walk-relative's right foot, 930 N at frame 25 against the plate's first hump 766 N "
                      "at the same frame (magnitude, not timing): all of it the result's m a_com (+176 N; root force -5 N, "
                      "single support), the catch of a pelvis path the relative track leaves free, which starts rising "
                      "(+0.29 against -0.05 m/s) and troughs 10 frames late (results/smooth/grf_peak)",
    "skate_3mm": "deepmimic_walk-global (20.92 mm; 21.04 at e826a78, 14.62 with the 0.5 deg tilt prior): 16.5 mm of it "
                 "(at 53f68c3, tilt prior 0.1 deg) unloaded pairs of "
                 "the left foot, most in the corpus gap where the track has none of that foot's joints "
                 "(results/smooth_feet/53f68c3/README.md, swing_band_walk-global_tilt0.1.txt)",
    "ground_offset_2cm": "on deepmimic_jump-relative the result does not leave the ground in the 45 flight frames (107.4 mm "
                         "there, its lowest sole -6.3 mm against the clean 107.5; 35.3 mm over contact): "
                         "results/smooth/offset_split/offset_split_53f68c3-60hz.txt",
    "float_3mm": "deepmimic_run-relative: its soles 13.8 mm above its plane over the clean stances on average (-5.9 at "
                 "sigma_dforce 1.1): results/smooth/offset_split/offset_split_53f68c3-60hz.txt",
}
"""id -> why a missed target is missed (measured elsewhere; quoted in the xfail reason)."""
MET: tuple[str, ...] = ("mpjpe_below_every_baseline", "mpjpe_gain_15pct", "penetration_2mm", "ground_angle_1deg",
                        "gravity_1deg", "root_force_5pct", "grf_corr_0p8")
CODE = {"global": "822e4d7", "relative": "53f68c3"}
"""Smoother code per corpus variant: the world-frame cases were re-solved at 822e4d7 (gravity tied to the
ground's normal at second order on world-frame tracks, ``Weights.sigma_g_tie_world``); the pelvis-relative
records are 53f68c3's, copied (into e826a78-60hz, then into this run): their energy changes with neither
default (both act on world-frame tracks only), and opensim_gait2354_walk-relative re-solved at e826a78 and at
822e4d7 is the same solve to the digit (results/smooth/copied_rows_check/same_case.txt, same_case_822e4d7.txt)."""


def _targets() -> dict[str, dict]:
    return {t["id"]: t for t in json.loads(SUMMARY.read_text())["targets"]["targets"]}


def test_one_current_results_directory():
    """results/smooth holds this corpus run only (superseded runs are in git history; a corpus
    run is a directory with a summary.json or clips/), beside the runs of the CLI on the shared
    clips (``<commit>-cli``, no corpus summary) and the one-off diagnoses' scripts and outputs.
    Every world-frame case was smoothed at 822e4d7 (session 15: gravity tied to the normal at second
    order on world-frame tracks), every pelvis-relative one at 53f68c3 (:data:`CODE`; results/README.md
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
    """The xfail reasons quote the run's own numbers (not stale copies)."""
    assert {t: _targets()[t]["value_text"] for t in NOT_MET} == NOT_MET


def test_targets_met():
    """Every target the run meets (a case not run fails every 'every clip' target)."""
    for target in MET:
        assert _targets()[target]["pass"], _targets()[target]["value_text"]


@pytest.mark.parametrize("target", [pytest.param(t, marks=pytest.mark.xfail(
    strict=True, reason=f"measured: {v}" + (f"; {NOTES[t]}" if t in NOTES else "")))
                                    for t, v in NOT_MET.items()])
def test_target_not_met(target):
    assert _targets()[target]["pass"], _targets()[target]["value_text"]
