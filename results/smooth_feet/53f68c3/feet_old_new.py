"""The smoother's feet and ground metrics per corpus case, OLD run -> NEW run, and for each case
what moved, from the runs' committed per-frame arrays (RUN/arrays/<case>-accel_where.npz, no solve).

Per case: the metrics of the smoother rows (RUN/clips/<case>.json: sole and marker skate /
penetration / float, ground angle / offset error, gravity angle, root force), flagged WORSE where
the new value exceeds the old by more than 0.5 (mm, deg x 10, % BW) and 10 %; then, old -> new from
the arrays (height-free, as the arrays hold the plane's normal and not its offset):
* contact timing per foot (as results/smooth_feet/97023ed/contact_timing.py): the clean clip's
  contact frames (the float metric's frames) the result leaves UNLOADED (vertical GRF <= 20 N),
  and the result's loaded frames in the clean foot's flight;
* loaded slide: mean tangential step (mm per 30 Hz frame, along the result's plane) of the foot's
  heel / toe / mtp joints over the 30 Hz pairs where that foot carries >= 0.2 body weight at both
  frames (the skate metric's loaded soles; foot_compare.LOADED_SHARE), and the number of pairs;
* swing clearance: the foot's lowest heel / toe / mtp joint over the clean foot's flight frames
  against its own loaded frames (median difference, mm; :func:`clearance`), the clean foot's beside;
* the result plane's tilt split forward / sideways (deg; forward = the clean pelvis's mean
  horizontal travel), and gravity's; the pelvis height range along the normal (mm).
usage: python results/smooth_feet/53f68c3/feet_old_new.py OLD_RUN NEW_RUN [CASE ...]
"""
import json
import math
import sys
from pathlib import Path

import numpy as np

KEYS = ("skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "skate_mm", "penetration_mm", "float_mm",
        "ground_angle_deg", "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "mpjpe_mm")
SCALE = {"ground_angle_deg": 10.0, "gravity_angle_deg": 10.0}
LOADED_N = 20.0
LOADED_SHARE = 0.2
G = 9.81
FOOT = ("heel", "toe", "mtp")


def smoother_row(run: Path, case: str) -> dict:
    rows = json.loads((run / "clips" / f"{case}.json").read_text())["rows"]
    return next(r for r in rows if r["method"] == "smoother")


def worse(key: str, old, new) -> bool:
    if old is None or new is None or not (math.isfinite(old) and math.isfinite(new)):
        return False
    s = SCALE.get(key, 1.0)
    return (new - old) * s > 0.5 and new > 1.1 * old


def at30(a: np.ndarray, fps: float) -> np.ndarray:
    """Every (fps / 30)-th frame (the clips are 30 or 60 Hz)."""
    step = int(round(fps / 30.0))
    return a[::step]


def directions(z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(up, forward, sideways) unit vectors: forward the clean pelvis's mean horizontal travel."""
    up = np.asarray(z["up"], float)
    names = list(z["names"])
    p = np.asarray(z["clean"])[:, names.index("pelvis")]
    d = p[-1] - p[0]
    d = d - (d @ up) * up
    fwd = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else np.cross(up, [1.0, 0.0, 0.0])
    return up, fwd, np.cross(up, fwd)


def tilt_parts(v: np.ndarray, up: np.ndarray, fwd: np.ndarray, side: np.ndarray) -> tuple[float, float]:
    """(forward, sideways) tilt of the unit vector ``v`` from ``up`` (deg)."""
    v = np.asarray(v, float) / np.linalg.norm(v)
    return (math.degrees(math.atan2(v @ fwd, v @ up)), math.degrees(math.atan2(v @ side, v @ up)))


def clearance(z, side: str, n: np.ndarray, loaded: np.ndarray, clean: np.ndarray) -> str:
    """Median over the clean foot's flight frames of the foot's lowest heel / toe / mtp joint
    along the normal, minus its median over the foot's loaded frames (mm): how high the swing
    foot passes over its own stance height, height-free; the clean foot's the same along the
    true normal over its contact frames."""
    names = list(z["names"])
    idx = [names.index(f"{side[0]}_{k}") for k in FOOT]
    low = 1000 * (np.asarray(z["result"])[:, idx] @ n).min(axis=1)
    low_c = 1000 * (np.asarray(z["clean"])[:, idx] @ np.asarray(z["true_normal"], float)).min(axis=1)
    if not (loaded.any() and (~clean).any()):
        return "n/a"
    return (f"{np.median(low[~clean]) - np.median(low[loaded]):.0f} "
            f"({np.median(low_c[~clean]) - np.median(low_c[clean]):.0f})")


def array_facts(z) -> dict[str, float | str]:
    """The height-free facts of one run's arrays of a case (module docstring)."""
    names = list(z["names"])
    fps, mass = float(z["fps"]), float(z["mass_kg"])
    n = np.asarray(z["ground_normal"], float)
    up, fwd, side = directions(z)
    out: dict[str, float | str] = {}
    for s in ("left", "right"):
        clean = np.asarray(z[f"clean_contact_{s}"]).astype(bool)
        grf = np.nan_to_num(np.asarray(z[f"grf_{s}"], float))
        loaded = grf > LOADED_N
        out[f"{s} unloaded clean contact"] = f"{int((clean & ~loaded).sum())}/{int(clean.sum())}"
        out[f"{s} loaded in clean flight"] = f"{int((loaded & ~clean).sum())}"
        pts = np.asarray(z["result"])[:, [names.index(f"{s[0]}_{k}") for k in FOOT]]
        pts, g30 = at30(pts, fps), at30(grf, fps)
        heavy = g30 >= LOADED_SHARE * mass * G
        pair = heavy[:-1] & heavy[1:]
        step = np.diff(pts, axis=0)
        slide = 1000 * np.linalg.norm(step - (step @ n)[..., None] * n, axis=-1).mean(axis=1)
        out[f"{s} loaded slide mm"] = f"{slide[pair].mean():.1f} ({int(pair.sum())} pairs)" if pair.any() else "n/a"
        out[f"{s} swing clearance mm (clean)"] = clearance(z, s, n, loaded, clean)
    nf, ns = tilt_parts(n, up, fwd, side)
    gf, gs = tilt_parts(-np.asarray(z["gravity"], float), up, fwd, side)
    out["normal fwd/side deg"] = f"{nf:+.2f}/{ns:+.2f}"
    out["-gravity fwd/side deg"] = f"{gf:+.2f}/{gs:+.2f}"
    h = 1000 * (np.asarray(z["result"])[:, names.index("pelvis")] @ n)
    hc = 1000 * (np.asarray(z["clean"])[:, names.index("pelvis")] @ np.asarray(z["true_normal"], float))
    out["pelvis height range mm (clean)"] = f"{np.nanmax(h) - np.nanmin(h):.0f} ({np.nanmax(hc) - np.nanmin(hc):.0f})"
    return out


def case_lines(old: Path, new: Path, case: str) -> list[str]:
    a, b = smoother_row(old, case), smoother_row(new, case)
    out = [f"{case}: {a['status']} {a['iterations']} its -> {b['status']} {b['iterations']} its"]
    for k in KEYS:
        va, vb = a.get(k), b.get(k)
        if va is None and vb is None:
            continue
        out.append(f"  {k:22s} {va if va is None else f'{va:.2f}':>8} -> {vb if vb is None else f'{vb:.2f}':>8}"
                   + ("  WORSE" if worse(k, va, vb) else ""))
    fa = array_facts(np.load(old / "arrays" / f"{case}-accel_where.npz"))
    fb = array_facts(np.load(new / "arrays" / f"{case}-accel_where.npz"))
    for k in fa:
        out.append(f"  {k:30s} {fa[k]:>16s} -> {fb[k]}")
    return out


def main(argv: list[str]) -> None:
    old, new = Path(argv[0]), Path(argv[1])
    cases = argv[2:] or sorted(p.stem for p in (new / "clips").glob("*.json")
                               if (old / "clips" / p.name).exists()
                               and (new / "arrays" / f"{p.stem}-accel_where.npz").exists())
    print(f"# python results/smooth_feet/53f68c3/feet_old_new.py {old} {new}  (no solve)")
    for case in cases:
        print("\n".join(case_lines(old, new, case)), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
