"""``python -m problems.smooth.grf_check [--case NAME] [--save F.npz | --load F.npz] [--frames A-B]``: where the
smoother's vertical ground reaction forces lose the force plates on the OpenSim walk (issue 12
item 5: per-foot correlation >= 0.8, stance peak within 20 %).

The case is a corpus case with plates (:mod:`problems.smooth.corpus`, seed 0, whole clip, as
in the evaluation), smoothed with the evaluation's options (``--rate``, ``--threads``; default
iterations; ``--weight NAME=VALUE`` replaces a default weight, at 30 Hz, as in
:mod:`problems.smooth.truth_check`). At the clip's frames, in N along the true ground normal:

* per foot, :func:`problems.smooth.metrics.grf_scores`' correlation and peak error (the
  evaluation's numbers), the correlation over the plate's stance frames only, and the frames
  loaded by one side only (the smoother's foot > 20 N where the plate is unloaded, and the
  reverse) with their mean force;
* per plate stance (contiguous frames > 20 N): frames, plate and smoother peaks (N and frame),
  the peak error and the correlation inside the stance;
* the total (both feet) against the plates' total, and the smoother's split: where the
  left/right share differs from the plates' in double support;
* the budget that sets the total, from Newton on the result: total GRF + vertical root force
  = m (a_com + g) of the result's poses (a_com by forward differences, frame k from k..k+2, as
  the smoother's inverse dynamics) (:func:`problems.contact.ballistic.centre_of_mass` of
  the smoother's body; the residual of that identity is printed as a check): a total that
  misses the plates because the result's centre of mass accelerates differently from the
  truth's (the plates give m (a + g) of the truth) is a kinematic error (data, pose, torque
  terms); one that misses because the root force carries the load is the E_root weight; a
  right total split wrongly between the feet is the contact law and the support term;
* the scores without the clip's first 6, 12, 24 frames (:func:`start_lines`): a miss made at
  the clip's start (the body falling in its first frames) against one spread over the clip.

``--frames A-B`` also lists frames A..B (:func:`frame_lines`): per foot the smoother's and the
plate's force, their totals, and m a_com of the result against the truth's (plates - weight),
N: where the centre of mass falls or is caught differently from the truth.

``--save`` writes those per-frame arrays so that ``--load`` reprints the analysis without a
solve (about 45 s of CPU at 60 Hz for the 1.2-s OpenSim walk).
"""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from problems.smooth.case_solve import build_case, case_arrays, case_parser, solve
from problems.smooth.metrics import G, PLATE_THRESHOLD_N, grf_scores, sample

if TYPE_CHECKING:
    from problems.smooth.corpus import CorpusClip
    from problems.smooth.result import SmoothResult

ARRAYS = ("t", "plate_left", "plate_right", "left", "right", "root_z", "m_accel_z", "mass_kg")
"""Names of the per-frame arrays of :func:`solve_case` (N at the clip's frames; mass kg)."""
START_SKIPS = (6, 12, 24)
"""Frames left out at the clip's start by :func:`start_lines`."""


def arrays_of(clip: CorpusClip, result: SmoothResult) -> dict[str, np.ndarray]:
    """The :data:`ARRAYS` of the SmoothResult ``result`` of the corpus clip ``clip`` (with plates)."""
    from problems.contact.ballistic import centre_of_mass
    from problems.mocap.kinematic_fit import fit_motion
    from problems.smooth import smoother

    m = clip.motion
    up = np.asarray(m.reference_ground[0], float)
    body = fit_motion(m, smoothness=smoother.INIT_SMOOTHNESS_S).body
    com_z = centre_of_mass(body, np.asarray(result.q)) @ up
    acc = np.full(len(com_z), np.nan)        # forward differences, as the smoother's inverse dynamics
    acc[:-2] = (com_z[2:] - 2 * com_z[1:-1] + com_z[:-2]) * result.fps ** 2
    times = m.t
    arrays = {"t": np.asarray(times, float), "mass_kg": np.array(result.mass_kg),
              "m_accel_z": result.mass_kg * sample(acc[:, None], result.fps, times)[:, 0],
              "root_z": sample((np.asarray(result.root_force) @ up)[:, None], result.fps, times)[:, 0]}
    for side in ("left", "right"):
        arrays[side] = sample((np.asarray(result.grf[side]) @ up)[:, None], result.fps, times)[:, 0]
        arrays[f"plate_{side}"] = np.nan_to_num(np.asarray(m.reference_grf[side]["force"])) @ up
    return arrays


def solve_case(case: str, rate_hz: float, threads: int, weights: Mapping[str, float] | None = None,
               seed: int = 0) -> tuple[dict[str, np.ndarray], str]:
    """Smooth corpus case ``case`` as the evaluation does (:func:`solve`); (the :data:`ARRAYS`
    at the clip's frames, a line with the solver's stages and the evaluation's metrics)."""
    clip = build_case(case, seed)
    if clip.motion.reference_grf is None:
        raise ValueError(f"{case}: no force plates")
    result, head = solve(clip, rate_hz, threads, weights)
    return arrays_of(clip, result), head


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous [first, last] frame ranges where ``mask`` (T,) is true."""
    out, start = [], None
    for k, on in enumerate(np.append(np.asarray(mask, bool), False)):
        if on and start is None:
            start = k
        elif not on and start is not None:
            out.append((start, k - 1))
            start = None
    return out


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a, b)[0, 1]) if len(a) > 2 and np.std(a) > 0 and np.std(b) > 0 else math.nan


def analyse(a: Mapping[str, np.ndarray]) -> list[str]:
    """The lines of the module docstring from the :data:`ARRAYS` ``a``."""
    t, mass = np.asarray(a["t"]), float(a["mass_kg"])
    bw = mass * G
    defined = np.isfinite(a["left"]) & np.isfinite(a["right"])
    lines = [f"body weight {bw:.0f} N; {int(defined.sum())} of {len(t)} frames with forces (N along the true normal)"]
    for side in ("left", "right"):
        est, ref = np.asarray(a[side])[defined], np.asarray(a[f"plate_{side}"])[defined]
        s = grf_scores({side: np.asarray(a[side])[:, None] * np.array([0, 0, 1.0])},
                       {side: {"force": np.asarray(a[f"plate_{side}"])[:, None] * np.array([0, 0, 1.0])}},
                       np.array([0, 0, 1.0]))
        stance = ref > PLATE_THRESHOLD_N
        extra, missed = (est > PLATE_THRESHOLD_N) & ~stance, stance & (est <= PLATE_THRESHOLD_N)
        lines.append(f"{side}: r {s[f'grf_corr_{side}']:.3f} (stance frames only {_corr(est[stance], ref[stance]):.3f}), "
                     f"stance peak error {s[f'grf_peak_err_{side}_pct']:.1f} %; loaded by the smoother only: "
                     f"{int(extra.sum())} frames (mean {np.mean(est[extra]) if extra.any() else 0:.0f} N), "
                     f"by the plate only: {int(missed.sum())} frames (plate mean {np.mean(ref[missed]) if missed.any() else 0:.0f} N); "
                     f"RMS difference {np.sqrt(np.mean((est - ref) ** 2)):.0f} N")
        frames = np.flatnonzero(defined)
        for lo, hi in runs(stance):
            k = frames[lo:hi + 1]
            e, r = np.asarray(a[side])[k], np.asarray(a[f"plate_{side}"])[k]
            lines.append(f"  stance frames {k[0]}-{k[-1]} ({t[k[0]]:.3f}-{t[k[-1]]:.3f} s): plate peak {r.max():.0f} N "
                         f"({r.max() / bw:.2f} BW) at frame {k[np.argmax(r)]}, smoother {e.max():.0f} N at frame "
                         f"{k[np.argmax(e)]} ({100 * (e.max() - r.max()) / r.max():+.1f} %); r inside {_corr(e, r):.3f}; "
                         f"mean {e.mean():.0f} vs {r.mean():.0f} N")
    est_t = (np.asarray(a["left"]) + np.asarray(a["right"]))[defined]
    ref_t = (np.asarray(a["plate_left"]) + np.asarray(a["plate_right"]))[defined]
    lines.append(f"total: r {_corr(est_t, ref_t):.3f}, peak {est_t.max():.0f} vs {ref_t.max():.0f} N "
                 f"({100 * (est_t.max() - ref_t.max()) / ref_t.max():+.1f} %), RMS difference {np.sqrt(np.mean((est_t - ref_t) ** 2)):.0f} N")
    both = (np.asarray(a["plate_left"])[defined] > PLATE_THRESHOLD_N) & (np.asarray(a["plate_right"])[defined] > PLATE_THRESHOLD_N)
    if both.any():
        share_e = np.asarray(a["left"])[defined][both] / np.maximum(est_t[both], 1e-9)
        share_r = np.asarray(a["plate_left"])[defined][both] / ref_t[both]
        lines.append(f"double support ({int(both.sum())} frames): left share of the total, smoother vs plates: mean "
                     f"{share_e.mean():.2f} vs {share_r.mean():.2f}, RMS difference {np.sqrt(np.mean((share_e - share_r) ** 2)):.2f}")
    acc = np.asarray(a["m_accel_z"])[defined]
    root = np.asarray(a["root_z"])[defined]
    ok = np.isfinite(acc)
    newton = est_t + root - (acc + bw)
    truth_need = ref_t - bw                                   # m a_z of the truth, from the plates
    lines.append(f"Newton on the result: GRF + root - m (a + g) RMS {np.sqrt(np.mean(newton[ok] ** 2)):.1f} N (check); "
                 f"m a_com: result vs truth (plates - weight) r {_corr(acc[ok], truth_need[ok]):.3f}, RMS "
                 f"{np.sqrt(np.mean(acc[ok] ** 2)):.0f} vs {np.sqrt(np.mean(truth_need[ok] ** 2)):.0f} N, RMS difference "
                 f"{np.sqrt(np.mean((acc[ok] - truth_need[ok]) ** 2)):.0f} N; vertical root force RMS {np.sqrt(np.mean(root ** 2)):.1f} N")
    lines.append(f"total GRF miss = (m a_result - m a_truth) - root: RMS {np.sqrt(np.mean((est_t - ref_t)[ok] ** 2)):.0f} N = "
                 f"kinematic part RMS {np.sqrt(np.mean((acc[ok] - truth_need[ok]) ** 2)):.0f} N, root part RMS "
                 f"{np.sqrt(np.mean(root[ok] ** 2)):.1f} N")
    return lines


def start_lines(a: Mapping[str, np.ndarray], skips: Sequence[int] = START_SKIPS) -> list[str]:
    """The scores without the clip's first k frames (k in ``skips``): per foot correlation and
    stance peak error, the total's correlation, and the mean of m a_com (result, truth =
    plates - weight) over the frames left out: whether the misses sit at the clip's start."""
    bw = float(a["mass_kg"]) * G
    defined = np.flatnonzero(np.isfinite(a["left"]) & np.isfinite(a["right"]))
    lines = []
    for k in skips:
        keep, cut = defined[defined >= k], defined[defined < k]
        z = np.array([0, 0, 1.0])
        s = grf_scores({side: np.asarray(a[side])[keep, None] * z for side in ("left", "right")},
                       {side: {"force": np.asarray(a[f"plate_{side}"])[keep, None] * z} for side in ("left", "right")}, z)
        total = (np.asarray(a["left"]) + np.asarray(a["right"]))[keep]
        plates = (np.asarray(a["plate_left"]) + np.asarray(a["plate_right"]))[keep]
        acc = np.asarray(a["m_accel_z"])[cut]
        need = (np.asarray(a["plate_left"]) + np.asarray(a["plate_right"]))[cut] - bw
        lines.append(f"without the first {k} frames: r L {s['grf_corr_left']:.3f} R {s['grf_corr_right']:.3f}, stance peak "
                     f"error L {s['grf_peak_err_left_pct']:.1f} R {s['grf_peak_err_right_pct']:.1f} %, total r "
                     f"{_corr(total, plates):.3f}; frames 0-{k - 1}: mean m a_com result {np.nanmean(acc):.0f} vs truth "
                     f"{np.mean(need):.0f} N")
    return lines


def frame_lines(a: Mapping[str, np.ndarray], first: int, last: int) -> list[str]:
    """Per frame k in [first, last] (clipped to the clip): smoother / plate force per foot and in
    total, and m a_com of the result / of the truth (plates - weight), N along the true normal."""
    bw = float(a["mass_kg"]) * G
    lines = ["frame: left smoother / plate, right smoother / plate, total smoother / plate, m a_com result / truth (N)"]
    for k in range(max(first, 0), min(last, len(a["t"]) - 1) + 1):
        plates = float(a["plate_left"][k] + a["plate_right"][k])
        lines.append(f"  {k:3d}: L {a['left'][k]:6.0f} / {a['plate_left'][k]:6.0f}, R {a['right'][k]:6.0f} / "
                     f"{a['plate_right'][k]:6.0f}, total {a['left'][k] + a['right'][k]:6.0f} / {plates:6.0f}, "
                     f"m a {a['m_accel_z'][k]:6.0f} / {plates - bw:6.0f}")
    return lines


def _frame_range(text: str | None) -> tuple[int, int] | None:
    """``A-B`` -> (A, B) with 0 <= A <= B; None for None; ValueError otherwise."""
    if text is None:
        return None
    lo, sep, hi = text.partition("-")
    if not (sep and lo.isdigit() and hi.isdigit() and int(lo) <= int(hi)):
        raise ValueError(f"--frames must be A-B with 0 <= A <= B, got {text!r}")
    return int(lo), int(hi)


def main(argv: Sequence[str] | None = None) -> int:
    """The command line of the module docstring; 0, or exit 2 on bad arguments or a bad --load file."""
    parser = case_parser("python -m problems.smooth.grf_check", __doc__.splitlines()[0], "opensim_gait2354_walk-relative",
                         "corpus case with force plates")
    parser.add_argument("--frames", metavar="A-B", help="also list frames A..B (forces and m a_com per frame)")
    args = parser.parse_args(argv)
    try:
        frames = _frame_range(args.frames)
    except ValueError as exc:
        parser.error(str(exc))
    arrays, head = case_arrays(parser, args, ARRAYS, "a grf_check", solve_case)
    listed = frame_lines(arrays, *frames) if frames is not None else []
    for line in [head] + analyse(arrays) + start_lines(arrays) + listed:
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
