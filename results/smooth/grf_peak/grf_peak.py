"""Where a stance-peak GRF error comes from, from a corpus run's committed arrays (no solve).

usage: python results/smooth/grf_peak/grf_peak.py RUN CASE [SIDE]
RUN: a corpus run directory (``results/smooth/<run>``) with ``arrays/CASE-grf_check.npz`` and
``arrays/CASE-accel_where.npz`` (written by ``problems.smooth.evaluation``); SIDE left/right
(default both). Forces N along the true normal at the clip's frames (60 Hz), as
``problems.smooth.grf_check``; heights m along the track's up axis.

Per plate stance of the foot (contiguous plate frames > 20 N) split at its middle frame:
* the two humps: the plate's largest force in each half (N, frame) against the smoother's at
  that frame (magnitude at the same time) and the smoother's own largest in that half (its
  frame: timing), and the issue's peak error (100 |max_est - max_plate| / max_plate over the
  whole stance, ``problems.smooth.metrics.grf_scores``) with the hump that sets max_est;
* at the smoother's peak frame, its excess over the plate split into the total's miss (both
  feet against both plates) and the left/right split's (this foot's share of the total), and
  the total's miss into the kinematic part (m a_com of the result minus the truth's) and the
  vertical root force (the budget of ``grf_check``);
* the vertical impulse of the kinematic part, sum (m a_result - m a_truth) dt (N s) over the
  frames before the hump and over the hump's rise, i.e. how much more vertical speed the
  result's centre of mass loses and regains than the truth's (m/s);
* the pelvis's height over the stance foot's ankle (the leg's vertical length), result vs
  clean, at the stance's start, at the hump and its least over the stance (mm);
* once per case, the pelvis's vertical path from the clip's first frame (the result's along its
  own ground normal, the smoother's start's -- its 3 Hz kinematic fit -- along the track's up, the
  clean clip's along the true normal; mm, every 3rd frame of the first 40),
  its first frame's vertical speed (forward difference, m/s) and its first least (frame) --
  on a pelvis-relative track the smoother makes that path up from the feet and the dynamics.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from problems.smooth.grf_check import runs
from problems.smooth.metrics import PLATE_THRESHOLD_N


def stances(plate: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs (first, last frame) of ``plate`` > the metrics' plate threshold (N)."""
    return runs(np.asarray(plate) > PLATE_THRESHOLD_N)


def side_lines(g: dict, a: dict, side: str) -> list[str]:
    """The lines of the module docstring for one foot."""
    est, plate = np.nan_to_num(g[side]), g[f"plate_{side}"]
    other = "right" if side == "left" else "left"
    total_est = np.nan_to_num(g["left"]) + np.nan_to_num(g["right"])
    total_plate = g["plate_left"] + g["plate_right"]
    mass, dt = float(g["mass_kg"]), float(g["t"][1] - g["t"][0])
    truth_ma = total_plate - mass * 9.81
    names = list(a["names"])
    pelvis, ankle = names.index("pelvis"), names.index(f"{side[0]}_ankle")
    leg_res = a["result"][:, pelvis, 2] - a["result"][:, ankle, 2]
    leg_clean = a["clean"][:, pelvis, 2] - a["clean"][:, ankle, 2]
    on = plate > PLATE_THRESHOLD_N
    defined = np.isfinite(g[side])
    peak_plate = float(plate[on & defined].max())
    k_est = int(np.flatnonzero(on & defined)[np.argmax(est[on & defined])])
    err = 100 * abs(est[k_est] - peak_plate) / peak_plate
    lines = [f"{side}: peak error {err:.1f} % (smoother {est[k_est]:.0f} N at frame {k_est} against the plate's "
             f"stance maximum {peak_plate:.0f} N; body weight {mass * 9.81:.0f} N)"]
    for a0, a1 in stances(plate):
        mid = (a0 + a1) // 2
        lines.append(f"  stance frames {a0}-{a1}:")
        for h, (b0, b1) in enumerate(((a0, mid), (mid + 1, a1)), 1):
            seg = np.arange(b0, b1 + 1)
            seg = seg[defined[seg]]
            kp = int(seg[np.argmax(plate[seg])])
            ks = int(seg[np.argmax(est[seg])])
            lines.append(f"    hump {h} (frames {b0}-{b1}): plate {plate[kp]:.0f} N at frame {kp}, smoother there "
                         f"{est[kp]:.0f} N ({100 * (est[kp] - plate[kp]) / plate[kp]:+.1f} %); smoother's own "
                         f"largest {est[ks]:.0f} N at frame {ks} ({ks - kp:+d} frames)")
        k = k_est if a0 <= k_est <= a1 else None
        if k is None:
            continue
        miss = est[k] - plate[k]
        total_miss = total_est[k] - total_plate[k]
        kin = float(g["m_accel_z"][k] - truth_ma[k])
        lines.append(f"    at frame {k}: smoother - plate {miss:+.0f} N = total's miss {total_miss:+.0f} N "
                     f"(kinematic m a_com result - truth {g['m_accel_z'][k]:.0f} - {truth_ma[k]:.0f} = {kin:+.0f} N, "
                     f"minus the vertical root force {-g['root_z'][k]:+.0f} N, Newton residual {total_miss - kin + g['root_z'][k]:+.0f} N) "
                     f"+ split's {miss - total_miss:+.0f} N ({other} smoother {np.nan_to_num(g[other][k]):.0f} vs plate "
                     f"{g[f'plate_{other}'][k]:.0f} N)")
        diff = (g["m_accel_z"] - truth_ma) * dt
        rise0 = int(np.argmin(diff[:k + 1].cumsum()))
        lines.append(f"    kinematic impulse (result - truth): frames 0-{rise0} {diff[:rise0 + 1].sum():+.1f} N s "
                     f"({diff[:rise0 + 1].sum() / mass:+.2f} m/s), frames {rise0 + 1}-{k} {diff[rise0 + 1:k + 1].sum():+.1f} N s "
                     f"({diff[rise0 + 1:k + 1].sum() / mass:+.2f} m/s)")
        kl = int(a0 + np.argmin(leg_res[a0:a1 + 1]))
        kc = int(a0 + np.argmin(leg_clean[a0:a1 + 1]))
        lines.append(f"    pelvis over the {side} ankle, result / clean mm: at frame {a0} {1e3 * leg_res[a0]:.0f} / "
                     f"{1e3 * leg_clean[a0]:.0f}, at frame {k} {1e3 * leg_res[k]:.0f} / {1e3 * leg_clean[k]:.0f}; least "
                     f"{1e3 * leg_res[kl]:.0f} at frame {kl} / {1e3 * leg_clean[kc]:.0f} at frame {kc}")
    return lines


def pelvis_line(a: dict) -> str:
    """The pelvis's vertical path line of the module docstring."""
    names = list(a["names"])
    k = names.index("pelvis")
    res = a["result"][:, k] @ a["ground_normal"]
    start = a["start"][:, k] @ a["up"]
    clean = a["clean"][:, k] @ a["true_normal"]
    fps = float(a["fps"])
    parts = []
    for label, z in (("result", res), ("start", start), ("clean", clean)):
        dz = 1e3 * (z - z[0])
        first = int(np.argmax((np.diff(dz[:-1]) < 0) & (np.diff(dz[1:]) >= 0))) + 1
        parts.append(f"{label} {' '.join(f'{v:.0f}' for v in dz[:40:3])} (speed at frame 0 {(z[1] - z[0]) * fps:+.2f} "
                     f"m/s, first least {dz[first]:.0f} mm at frame {first})")
    return "pelvis height - its frame 0, mm, frames 0, 3, ..., 39: " + "; ".join(parts)


def main(argv: list[str]) -> int:
    """Print the lines (module docstring)."""
    if len(argv) not in (2, 3) or (len(argv) == 3 and argv[2] not in ("left", "right")):
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    run, case = Path(argv[0]), argv[1]
    paths = [run / "arrays" / f"{case}-{k}.npz" for k in ("grf_check", "accel_where")]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        print(f"error: no such arrays file: {missing[0]}", file=sys.stderr)
        return 2
    g, a = (dict(np.load(p)) for p in paths)
    print(f"# python results/smooth/grf_peak/grf_peak.py {' '.join(argv)} (no solve)")
    print(pelvis_line(a))
    for side in argv[2:] or ("left", "right"):
        print("\n".join(side_lines(g, a, side)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
