"""``python -m problems.smooth.accel_where --case NAME [--save F.npz | --load F.npz]``: where the
smoother's acceleration error sits on one WHOLE corpus case (issue 12 item 5: at most half of
the 6 Hz Butterworth's; which joints, which frames, which frequencies, which metric rate).

The case is solved as the evaluation solves it (:func:`problems.smooth.case_solve.solve`: seed
0, whole 2-s clip, default options at ``--rate``, ``--weight NAME=VALUE`` replaces a default
weight). At the clip's frames, acceleration error in mm/frame^2 as
:func:`problems.smooth.metrics.accel_error_mm` (pelvis-relative on ``-relative`` cases), for
the smoother's start (its 3 Hz kinematic fit), the result and the 6 Hz Butterworth:

* the totals (the evaluation's numbers) and the result's error at the clip's odd/even
  frames only (a frame-to-frame zig-zag shows as a top band, :func:`band_lines`);
* per joint, the joints holding most of the result's summed error (:func:`joint_lines`), and
  per joint group its share and the ratio to Butterworth with the start's error on that
  group (:func:`group_lines`);
* per frame, the share of the result's summed error in the frames within
  :data:`EVENT_FRAMES` of a contact change (a foot's touch-down or lift-off: the clean clip's,
  from its foot points within 2 cm of the true plane, or its plates; and the result's own,
  from its GRF crossing 2 % of body weight) against the share of frames those are
  (:func:`event_lines`); per clean contact change, the frames within :data:`WINDOW_S`, their
  share, the ratio with the start's error in them and the joints' largest errors there
  (:func:`window_lines`);
* the bands of :func:`problems.smooth.accel_diagnosis.band_rms_mm`;
* the metric at 30 Hz (every other frame of a 60 Hz clip): the ratio to Butterworth when
  the error is measured on a coarser grid (:func:`rate_lines`);
* the lever: the result low-passed after the solve by a zero-lag Butterworth at 6-15 Hz
  (no physics: how much of the excess is above that frequency, and what MPJPE it costs);
* the gravity direction against -up, against the result's own ground normal (6.16) and the
  normal against the true one (issue 12's gravity target).

``--save`` writes the per-frame arrays (:data:`ARRAYS`) so that ``--load`` reprints the
analysis without a solve.
"""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from problems.smooth.accel_diagnosis import GROUPS, acceleration, band_rms_mm
from problems.smooth.accel_floor import butterworth_at
from problems.smooth.case_solve import build_case, case_arrays, case_parser, solve

if TYPE_CHECKING:
    from problems.smooth.corpus import CorpusClip
    from problems.smooth.result import SmoothResult

ARRAYS = ("fps", "names", "clean", "observed", "start", "result", "butterworth", "grf_left", "grf_right",
          "clean_contact_left", "clean_contact_right", "mass_kg", "relative", "ground_normal", "gravity",
          "true_normal", "up")
"""Names of the saved arrays: positions (T, J, 3) m at the clip's frames (world frame), the
result's vertical GRF per foot (T,) N, the clean clip's per-foot contact (T,) bool, the
result's ground normal and gravity direction, the true ground normal and the file's up (3,)."""
EVENT_FRAMES = 2
"""Frames either side of a contact change counted as "at the contact instant"."""
WINDOW_S = 0.125
"""s either side of each clean contact change of the window lines (:func:`window_lines`)."""
POST_CUTOFFS_HZ = (6.0, 10.0, 15.0)
"""Cutoffs (Hz) of the after-the-solve low-pass of the lever line."""
GRF_ON_FRACTION = 0.02
"""A foot is loaded by the result above this fraction of body weight."""


def _per_frame(pred: np.ndarray, clean: np.ndarray) -> np.ndarray:
    """(T - 2, J) |a_pred - a_clean| mm/frame^2 (NaN where either is missing)."""
    return 1000.0 * np.linalg.norm(acceleration(pred) - acceleration(clean), axis=-1)


def aligned(a: Mapping[str, np.ndarray], key: str) -> np.ndarray:
    """Positions ``a[key]`` (T, J, 3) m, minus the pelvis on a relative case (as the metric)."""
    p = np.asarray(a[key], float)
    if not bool(a["relative"]):
        return p
    k = [str(n) for n in a["names"]].index("pelvis")
    return p - p[:, k:k + 1]


def contact_changes(contact: np.ndarray) -> list[int]:
    """Frames k where a (T,) bool series changes between k - 1 and k."""
    c = np.asarray(contact, bool)
    return [int(k) for k in np.flatnonzero(c[1:] != c[:-1]) + 1]


def event_mask(n_frames: int, events: Sequence[int], width: int = EVENT_FRAMES) -> np.ndarray:
    """(n_frames,) bool: within ``width`` frames of any of ``events``."""
    mask = np.zeros(n_frames, bool)
    for e in events:
        mask[max(0, e - width):e + width + 1] = True
    return mask


def joint_lines(a: Mapping[str, np.ndarray], top: int = 6) -> list[str]:
    """The joints with the largest share of the result's summed acceleration error."""
    clean, names = aligned(a, "clean"), [str(n) for n in a["names"]]
    err = {k: np.nanmean(_per_frame(aligned(a, k), clean), axis=0) for k in ("start", "result", "butterworth")}
    total = np.nansum(err["result"])
    order = np.argsort(-np.nan_to_num(err["result"]))
    lines = ["per joint (mean over frames, mm/frame^2; share of the result's sum over joints):"]
    for j in order[:top]:
        lines.append(f"  {names[j]:11s} result {err['result'][j]:6.2f} ({100 * err['result'][j] / total:4.1f} %) "
                     f"start {err['start'][j]:6.2f} butterworth {err['butterworth'][j]:6.2f}")
    return lines


def event_lines(a: Mapping[str, np.ndarray]) -> list[str]:
    """Share of the result's (and start's) summed error at the contact changes (module docstring)."""
    clean = aligned(a, "clean")
    per = {k: np.nanmean(_per_frame(aligned(a, k), clean), axis=1) for k in ("start", "result", "butterworth")}
    n = len(clean)
    bw = float(a["mass_kg"]) * 9.81
    clean_events = sorted(set(contact_changes(a["clean_contact_left"]) + contact_changes(a["clean_contact_right"])))
    loaded = {s: np.nan_to_num(np.asarray(a[f"grf_{s}"], float)) > GRF_ON_FRACTION * bw for s in ("left", "right")}
    result_events = sorted(set(contact_changes(loaded["left"]) + contact_changes(loaded["right"])))
    lines = []
    for label, events in (("clean clip's", clean_events), ("result's GRF", result_events)):
        mask = event_mask(n, events)[1:-1]
        share = {k: float(np.nansum(v[mask]) / np.nansum(v)) if np.nansum(v) > 0 else math.nan for k, v in per.items()}
        inside = {k: float(np.nanmean(v[mask])) if mask.any() else math.nan for k, v in per.items()}
        outside = {k: float(np.nanmean(v[~mask])) for k, v in per.items()}
        lines.append(f"{label} contact changes at frames {events}: +-{EVENT_FRAMES} frames = "
                     f"{100 * mask.mean():.0f} % of frames hold {100 * share['result']:.0f} % of the result's error "
                     f"(start {100 * share['start']:.0f} %, butterworth {100 * share['butterworth']:.0f} %); mean there "
                     f"result {inside['result']:.2f} / start {inside['start']:.2f}, elsewhere result "
                     f"{outside['result']:.2f} / start {outside['start']:.2f} / butterworth {outside['butterworth']:.2f}")
    worst = np.argsort(-np.nan_to_num(per["result"]))[:8] + 1
    lines.append("worst frames of the result (frame: result / start mm/frame^2): "
                 + ", ".join(f"{k}: {per['result'][k - 1]:.1f} / {per['start'][k - 1]:.1f}" for k in sorted(worst)))
    return lines


def _ratio_with_start(a: Mapping[str, np.ndarray], frames: np.ndarray | None, joints: Sequence[int] | None) -> float:
    """The result's metric over Butterworth's with the START's per-frame error put in at the
    interior ``frames`` (bool (T - 2,), None: all) of the ``joints`` (None: all)."""
    clean = aligned(a, "clean")
    er, es = _per_frame(aligned(a, "result"), clean), _per_frame(aligned(a, "start"), clean)
    rows = np.ones(len(er), bool) if frames is None else frames
    cols = np.zeros(er.shape[1], bool)
    cols[list(range(er.shape[1])) if joints is None else list(joints)] = True
    mixed = np.where(rows[:, None] & cols[None, :], es, er)
    return float(np.nanmean(mixed)) / _mean_error(aligned(a, "butterworth"), clean)


def group_lines(a: Mapping[str, np.ndarray]) -> list[str]:
    """Per joint group (:data:`problems.smooth.accel_diagnosis.GROUPS`): its share of the
    result's summed error and the ratio to Butterworth with the start's error on that group."""
    clean, names = aligned(a, "clean"), [str(n) for n in a["names"]]
    er = _per_frame(aligned(a, "result"), clean)
    lines = ["per joint group: share of the result's summed error; ratio to Butterworth with the start's error there:"]
    for group, joints in GROUPS.items():
        k = [names.index(j) for j in joints if j in names]
        if k:
            lines.append(f"  {group:18s} {100 * np.nansum(er[:, k]) / np.nansum(er):4.1f} %, "
                         f"{_ratio_with_start(a, None, k):.2f}x")
    return lines


def window_lines(a: Mapping[str, np.ndarray], top: int = 3) -> list[str]:
    """Per clean contact change k: the frames within :data:`WINDOW_S` of it, their share of the
    result's summed error, the ratio to Butterworth with the start's error in them, and the
    ``top`` joints' largest error there (mm/frame^2, frame)."""
    clean, names, fps = aligned(a, "clean"), [str(n) for n in a["names"]], float(a["fps"])
    er, es = _per_frame(aligned(a, "result"), clean), _per_frame(aligned(a, "start"), clean)
    width = int(round(WINDOW_S * fps))
    events = sorted(set(contact_changes(a["clean_contact_left"]) + contact_changes(a["clean_contact_right"])))
    lines = []
    for e in events:
        mask = event_mask(len(clean), [e], width)[1:-1]
        if not mask.any():
            continue
        frames = np.flatnonzero(mask) + 1
        peak = np.nanmax(np.where(mask[:, None], er, np.nan), axis=0)
        order = np.argsort(-np.nan_to_num(peak))[:top]
        worst = ", ".join(f"{names[j]} {peak[j]:.0f} (start {np.nanmax(es[mask, j]):.0f}) at frame "
                          f"{frames[np.nanargmax(er[mask, j])]}" for j in order)
        lines.append(f"clean contact change at frame {e}: frames {frames[0]}-{frames[-1]} ({100 * mask.mean():.0f} % of "
                     f"the frames) hold {100 * np.nansum(er[mask]) / np.nansum(er):.0f} % of the result's error; with "
                     f"the start's error there {_ratio_with_start(a, mask, None):.2f}x; largest: {worst}")
    return lines


def band_lines(a: Mapping[str, np.ndarray]) -> list[str]:
    """The acceleration error by band (RMS mm/frame^2) of start, result and Butterworth."""
    clean, fps = aligned(a, "clean"), float(a["fps"])
    lines = ["acceleration error by band (RMS mm/frame^2):"]
    for k in ("start", "result", "butterworth"):
        bands = band_rms_mm(aligned(a, k), clean, fps)
        lines.append(f"  {k:11s} " + "  ".join(f"{lo:g}-{hi:g} Hz {rms:6.2f}" for lo, hi, rms in bands))
    return lines


def _mean_error(pred: np.ndarray, clean: np.ndarray) -> float:
    return float(np.nanmean(_per_frame(pred, clean)))


def rate_lines(a: Mapping[str, np.ndarray]) -> list[str]:
    """The metric on the clip's frames and on every other frame (half the rate), as ratios."""
    clean, fps = aligned(a, "clean"), float(a["fps"])
    lines = []
    for step in (1, 2):
        e = {k: _mean_error(aligned(a, k)[::step], clean[::step]) for k in ("start", "result", "butterworth")}
        lines.append(f"metric at {fps / step:g} Hz: result {e['result']:.2f} ({e['result'] / e['butterworth']:.2f}x "
                     f"Butterworth), start {e['start']:.2f} ({e['start'] / e['butterworth']:.2f}x), "
                     f"butterworth {e['butterworth']:.2f} mm/frame^2")
    return lines


def lever_lines(a: Mapping[str, np.ndarray]) -> list[str]:
    """The result low-passed after the solve (no physics) at :data:`POST_CUTOFFS_HZ`."""
    clean, fps = aligned(a, "clean"), float(a["fps"])
    bw = _mean_error(aligned(a, "butterworth"), clean)
    lines = []
    for cutoff in (c for c in POST_CUTOFFS_HZ if c < 0.45 * fps):
        filtered = dict(a, result=butterworth_at(np.asarray(a["result"], float), fps, cutoff))
        p = aligned(filtered, "result")
        mpjpe = 1000.0 * float(np.nanmean(np.linalg.norm(p - clean, axis=-1)))
        err = _mean_error(p, clean)
        lines.append(f"result low-passed at {cutoff:g} Hz after the solve: accel {err:.2f} ({err / bw:.2f}x "
                     f"Butterworth), MPJPE {mpjpe:.1f} mm")
    return lines


def gravity_line(a: Mapping[str, np.ndarray]) -> str:
    """The result's gravity against -up (the evaluation's angle), against its own ground normal
    (the term (6.16) ties them) and its ground normal against the true one (deg)."""
    from problems.smooth.metrics import angle_deg
    g, n = np.asarray(a["gravity"], float), np.asarray(a["ground_normal"], float)
    return (f"gravity vs -up {angle_deg(g, -np.asarray(a['up'], float)):.2f} deg; ground normal vs the true one "
            f"{angle_deg(n, np.asarray(a['true_normal'], float)):.2f} deg, gravity vs its own -normal "
            f"{angle_deg(g, -n):.2f} deg, true normal vs up {angle_deg(np.asarray(a['true_normal'], float), np.asarray(a['up'], float)):.2f} deg")


def analyse(a: Mapping[str, np.ndarray]) -> list[str]:
    """Every line of the module docstring from the :data:`ARRAYS` ``a``."""
    return (rate_lines(a) + joint_lines(a) + group_lines(a) + event_lines(a) + window_lines(a) + band_lines(a)
            + lever_lines(a) + [gravity_line(a)])


def arrays_of(clip: CorpusClip, result: SmoothResult) -> dict[str, np.ndarray]:
    """The :data:`ARRAYS` of the SmoothResult ``result`` of the corpus clip ``clip``
    (:class:`problems.smooth.corpus.CorpusClip`)."""
    from problems.smooth import baselines
    from problems.smooth.metrics import (CONTACT_HEIGHT_M, FOOT_POINTS, PLATE_THRESHOLD_N, heights,
                                        joints_by_name, kinematic_output, output_of_result, sample)
    from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions

    m = clip.motion
    names = tuple(m.names)
    up = np.asarray(m.reference_ground[0], float)
    arrays: dict[str, np.ndarray] = {
        "fps": np.array(m.fps), "names": np.array(names), "clean": np.asarray(m.reference_positions, float),
        "observed": np.asarray(m.positions, float), "mass_kg": np.array(result.mass_kg),
        "relative": np.array(clip.root_relative),
        "start": joints_by_name(kinematic_output(m, INIT_SMOOTHNESS_S, SmoothOptions().fill_foot_gaps), names, m.t),
        "result": joints_by_name(output_of_result(result), names, m.t),
        "butterworth": np.asarray(baselines.butterworth(m).positions, float),
        "ground_normal": np.asarray(result.ground_normal, float), "gravity": np.asarray(result.gravity_direction, float),
        "true_normal": up, "up": np.asarray(m.up, float)}
    for side in ("left", "right"):
        arrays[f"grf_{side}"] = sample(np.asarray(result.grf[side], float), result.fps, m.t) @ up
        if m.reference_grf is not None:
            arrays[f"clean_contact_{side}"] = np.nan_to_num(m.reference_grf[side]["force"]) @ up > PLATE_THRESHOLD_N
        else:
            prefix = side[0] + "_"
            k = [names.index(n) for n in FOOT_POINTS if n.startswith(prefix) and n in names]
            arrays[f"clean_contact_{side}"] = heights(arrays["clean"][:, k], m.reference_ground).min(axis=1) \
                <= CONTACT_HEIGHT_M
    return arrays


def solve_arrays(case: str, rate_hz: float, threads: int, weights: Mapping[str, float] | None = None
                 ) -> tuple[dict[str, np.ndarray], str]:
    """Smooth ``case`` as the evaluation does; (the :data:`ARRAYS`, the solver's summary line)."""
    clip = build_case(case)
    result, head = solve(clip, rate_hz, threads, weights)
    return arrays_of(clip, result), head


def main(argv: Sequence[str] | None = None) -> int:
    """The command line of the module docstring; 0, or exit 2 on bad arguments or a bad --load file."""
    parser = case_parser("python -m problems.smooth.accel_where", __doc__.splitlines()[0], "deepmimic_jump-global",
                         "corpus case")
    arrays, head = case_arrays(parser, parser.parse_args(argv), ARRAYS, "an accel_where", solve_arrays)
    for line in [head] + analyse(arrays):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
