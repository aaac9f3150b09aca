"""The targets of issue 12 item 5, judged on the rows of :mod:`problems.smooth.evaluation`.

Each target is judged on every corpus clip where it applies (all clips unless said), with
the smoother's row against the baselines' rows of the same clip:

* ``mpjpe_below_every_baseline``: smoother MPJPE < every baseline's, on every clip; the
  number is the smallest margin (best baseline minus smoother, mm).
* ``mpjpe_gain_15pct``: mean over clips of 1 - MPJPE_smoother / MPJPE_best baseline of the
  clip >= 15 %.
* ``accel_half_butterworth``: acceleration error <= 0.5 x Butterworth's, every clip (the
  number is the largest ratio).
* ``skate_3mm``, ``penetration_2mm``, ``float_3mm``: the body's sole points
  (``*_sole_mm`` of :mod:`problems.smooth.metrics`) against the smoother's own plane, every
  clip (the number is the largest value). The same on the file's foot markers (heel, toe,
  mtp; ``skate_mm`` ...) is given beside as ``markers`` for information: on the OpenSim walk
  the clean markers themselves float 47 mm above the floor in stance, so no output can
  meet 3 mm on them.
* ``ground_angle_1deg``, ``ground_offset_2cm``, ``gravity_1deg``: every clip (largest).
* ``root_force_5pct``: RMS residual root force <= 5 % body weight, every clip (largest).
* ``grf_corr_0p8``, ``grf_peak_20pct``: clips with force plates (the OpenSim walk, both
  variants), both feet (smallest correlation, largest peak error).

A value that is NaN (not computed) fails its target, and so does a clip of ``required``
(e.g. the whole corpus) that has no smoother row yet (a partial run passes nothing that
says "every clip"). A clip whose smoother status is not
"solved" is listed in ``failed_solves``; its numbers are still judged as they are.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

SMOOTHER = "smoother"
PLATE_CLIP = "opensim_gait2354_walk"
"""The corpus clips with force plates start with this name."""


def _finite(x) -> float | None:
    return float(x) if isinstance(x, (int, float)) and math.isfinite(x) else None


def _by_clip(rows: Sequence[dict]) -> dict[str, dict[str, dict]]:
    out: dict[str, dict[str, dict]] = {}
    for r in rows:
        out.setdefault(r["clip"], {})[r["method"]] = r
    return out


def _target(name: str, text: str, per_clip: dict[str, float | None], ok: Callable[[float], bool],
            worst: Callable, unit: str) -> dict:
    values = {c: _finite(v) for c, v in per_clip.items()}
    known = [v for v in values.values() if v is not None]
    passed = bool(values) and all(v is not None and ok(v) for v in values.values())
    value = worst(known) if known else None
    missing = [c for c, v in values.items() if v is None]
    value_text = ("n/a" if value is None else f"{value:.3g} {unit}".rstrip()) + (f" (not computed on {', '.join(missing)})"
                                                                         if missing else "")
    return {"id": name, "target": text, "value": value, "unit": unit, "value_text": value_text,
            "pass": passed, "per_clip": values}


def evaluate_targets(rows: Sequence[dict], baselines: Sequence[str], required: Sequence[str] = ()) -> dict:
    """Every item-5 target (module docstring) from the evaluation rows; clips of
    ``required`` without a smoother row count as not computed."""
    clips = _by_clip(rows)
    for c in required:
        clips.setdefault(c, {}).setdefault(SMOOTHER, {"status": "not run", "mpjpe_mm": math.nan})
    sm = {c: m[SMOOTHER] for c, m in clips.items() if SMOOTHER in m}
    best = {c: min((clips[c][b]["mpjpe_mm"] for b in baselines if b in clips[c]), default=math.nan) for c in sm}
    targets = [
        _target("mpjpe_below_every_baseline", "MPJPE lower than every baseline on every clip",
                {c: best[c] - sm[c]["mpjpe_mm"] for c in sm}, lambda v: v > 0, min, "mm margin"),
    ]
    gains = {c: 100.0 * (1.0 - sm[c]["mpjpe_mm"] / best[c]) for c in sm}
    known = [v for v in gains.values() if math.isfinite(v)]
    mean_gain = sum(known) / len(known) if known else math.nan
    t = _target("mpjpe_gain_15pct", "MPJPE >= 15 % below the best baseline on average",
                {"mean over clips": mean_gain}, lambda v: v >= 15.0, min, "% gain")
    t["per_clip_gain_pct"] = {c: _finite(v) for c, v in gains.items()}
    missing = [c for c, v in gains.items() if not math.isfinite(v)]
    if missing:
        t["pass"] = False
        t["value_text"] += f" (mean of {len(known)} clips; not computed on {', '.join(missing)})"
    targets.append(t)
    if "butterworth" in baselines:
        targets.append(_target("accel_half_butterworth", "acceleration error <= 0.5 x Butterworth's",
                               {c: sm[c].get("accel_mm", math.nan) / clips[c].get("butterworth", {}).get(
                                   "accel_mm", math.nan) for c in sm},
                               lambda v: v <= 0.5, max, "ratio"))
    for key, limit, name, text, unit in (
            ("skate_sole_mm", 3.0, "skate_3mm", "foot skate <= 3 mm (sole points, estimated plane)", "mm"),
            ("penetration_sole_mm", 2.0, "penetration_2mm", "penetration <= 2 mm (sole points, estimated plane)",
             "mm"),
            ("float_sole_mm", 3.0, "float_3mm", "float <= 3 mm (sole points, estimated plane)", "mm"),
            ("ground_angle_deg", 1.0, "ground_angle_1deg", "ground normal within 1 deg", "deg"),
            ("ground_offset_mm", 20.0, "ground_offset_2cm", "ground offset within 2 cm", "mm"),
            ("gravity_angle_deg", 1.0, "gravity_1deg", "gravity within 1 deg", "deg"),
            ("root_force_pct", 5.0, "root_force_5pct", "residual root force RMS <= 5 % body weight", "% BW")):
        t = _target(name, text, {c: sm[c].get(key, math.nan) for c in sm}, lambda v, lim=limit: v <= lim, max, unit)
        if key.endswith("_sole_mm"):
            marker = key.replace("_sole_mm", "_mm")
            t["markers"] = {c: _finite(sm[c].get(marker, math.nan)) for c in sm}
        targets.append(t)
    plates = [c for c in sm if "grf_corr_left" in sm[c] or c.startswith(PLATE_CLIP)]
    corr = {f"{c} {side}": sm[c].get(f"grf_corr_{side}", math.nan) for c in plates for side in ("left", "right")}
    peak = {f"{c} {side}": sm[c].get(f"grf_peak_err_{side}_pct", math.nan) for c in plates
            for side in ("left", "right")}
    targets.append(_target("grf_corr_0p8", "per-foot vertical GRF correlation >= 0.8 with the plates",
                           corr, lambda v: v >= 0.8, min, ""))
    targets.append(_target("grf_peak_20pct", "stance peak vertical GRF within 20 % of the plates",
                           peak, lambda v: v <= 20.0, max, "%"))
    return {"targets": targets, "passed": sum(t["pass"] for t in targets), "total": len(targets),
            "failed_solves": [c for c in sm if sm[c]["status"] not in ("solved", "not run")],
            "not_run": [c for c in sm if sm[c]["status"] == "not run"]}
