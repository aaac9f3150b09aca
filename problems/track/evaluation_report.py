"""Files of the tracking evaluation: metrics.csv / metrics.json, a LaTeX table, figures
(PDF + 300-dpi PNG), all written atomically into the output directory."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from types import MappingProxyType
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.figures import save_figure, subplots

TARGETS_MM = MappingProxyType({"keypoints": (40.0, 80.0), "video": (70.0, 120.0)})
"""Issue 13 item 6 targets per likelihood: (pelvis-relative, absolute) mean joint error, mm."""

COLUMNS = ("clip", "likelihood", "prior", "particles", "frames", "abs_mm", "rel_mm", "target_rel_mm",
           "target_abs_mm", "pass", "seconds", "frames_per_second", "resampled_fraction", "filter_abs_mm",
           "filter_rel_mm", "set")
"""metrics.csv's columns; ``filter_abs_mm`` / ``filter_rel_mm``: the errors of the filter's own
MAP path before ``map_refine`` (keypoints; empty when not refined); ``set``: "main" (the
clips), "occlusion" (the occluded walk's pair) or "sweep" (the particle sweep: its main-size
row repeats the walk's main case)."""


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _rows(cases: Sequence[dict], which: str = "main") -> list[dict]:
    rows = []
    for c in cases:
        rel_t, abs_t = TARGETS_MM[c["likelihood"]]
        rows.append({k: c.get(k) for k in COLUMNS} | {
            "target_rel_mm": rel_t, "target_abs_mm": abs_t, "set": which,
            "pass": bool(c["rel_mm"] <= rel_t and c["abs_mm"] <= abs_t)})
    return rows


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def _latex(rows: list[dict], occlusion: dict | None) -> str:
    lines = [r"\begin{tabular}{lllrrrrl}", r"\hline",
             r"clip & likelihood & prior & $N$ & abs.\ (mm) & rel.\ (mm) & target (mm) & pass \\", r"\hline"]
    for r in rows:
        clip = r["clip"].replace("_", r"\_")
        lines.append(f"{clip} & {r['likelihood']} & {r['prior']} & {r['particles']} & {r['abs_mm']:.0f} & {r['rel_mm']:.0f} & "
                     f"{r['target_rel_mm']:.0f} / {r['target_abs_mm']:.0f} & {'yes' if r['pass'] else 'no'} \\\\")
    lines.append(r"\hline")
    if occlusion is None:
        return "\n".join(lines + [r"\end{tabular}", ""])
    w, k = occlusion["walker"], occlusion["kinematic"]
    lines.append(f"\\multicolumn{{8}}{{l}}{{occluded second, rel.: walker {w['rel_mm']:.0f} mm, kinematic "
                 f"{k['rel_mm']:.0f} mm ({100 * occlusion['reduction']:.0f} \\% lower)}} \\\\")
    lines += [r"\hline", r"\end{tabular}", ""]
    return "\n".join(lines)


def _error_figure(out: Path, cases: Sequence[dict]) -> str:
    """errors_per_frame: pelvis-relative and absolute error of each case against time."""
    fig, ax = subplots(1, 2, figsize=(10, 3.6))
    for c in cases:
        t = np.arange(c["frames"]) / c["fps"]
        ax[0].plot(t, c["rel_per_frame"], label=f"{c['clip']} ({c['likelihood']})")
        ax[1].plot(t, c["abs_per_frame"])
    ax[0].set(xlabel="time (s)", ylabel="pelvis-relative error (mm)")
    ax[1].set(xlabel="time (s)", ylabel="absolute error (mm)")
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "errors_per_frame.png")
    return "errors_per_frame"


def _figures(out: Path, cases: Sequence[dict], walker: dict | None, kinematic: dict, sweep: Sequence[dict],
             occlusion_frames: tuple[int, int]) -> list[str]:
    names = [_error_figure(out, cases)]
    if walker is not None:
        names.append(_occlusion_figure(out, walker, kinematic, occlusion_frames))
    if sweep:
        names.append(_sweep_figure(out, sweep))
    return names


def _occlusion_figure(out: Path, walker: dict, kinematic: dict, occlusion_frames: tuple[int, int]) -> str:
    fig, ax = subplots(figsize=(6, 3.6))
    t = np.arange(walker["frames"]) / walker["fps"]
    ax.plot(t, walker["rel_per_frame"], label="walker prior (AW)")
    ax.plot(t, kinematic["rel_per_frame"], label="kinematic prior")
    a, b = (f / walker["fps"] for f in occlusion_frames)
    ax.axvspan(a, b, color="0.85", label="legs occluded")
    ax.set(xlabel="time (s)", ylabel="pelvis-relative error (mm)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out / "occlusion.png")
    return "occlusion"


def _sweep_figure(out: Path, sweep: Sequence[dict]) -> str:
    fig, ax = subplots(1, 2, figsize=(9, 3.4))
    n = [s["particles"] for s in sweep]
    ax[0].plot(n, [s["rel_mm"] for s in sweep], "o-", label="pelvis-relative")
    ax[0].plot(n, [s["abs_mm"] for s in sweep], "s-", label="absolute")
    ax[0].set(xscale="log", xlabel="particles N", ylabel="mean joint error (mm)")
    ax[0].legend(fontsize=8)
    ax[1].plot(n, [s["seconds"] for s in sweep], "o-")
    ax[1].set(xscale="log", yscale="log", xlabel="particles N", ylabel="tracking time (s)")
    for a in ax:  # the sweep's counts as the ticks (the log axis's minor labels overlap)
        a.set_xticks(n, [str(k) for k in n], fontsize=7)
        a.minorticks_off()
    fig.tight_layout()
    save_figure(fig, out / "particle_sweep.png")
    return "particle_sweep"


def write_report(out: Path, cases: Sequence[dict], walker: dict | None, kinematic: dict | None,
                 occlusion: dict | None, sweep: Sequence[dict], occlusion_frames: tuple[int, int], command: str,
                 not_run: Sequence[str] = ()) -> None:
    """metrics.csv (main cases), metrics.json (everything, per-frame errors included),
    table.tex, errors_per_frame / occlusion / particle_sweep figures; ``occlusion`` None (a
    case of the pair not run): no occlusion line or figure; ``not_run``: keys of the cases
    not run (``evaluation --report-only``)."""
    out.mkdir(parents=True, exist_ok=True)
    rows = _rows(cases)
    pair = [] if occlusion is None else [walker, kinematic]
    _write_text(out / "metrics.csv", _csv(rows + _rows(pair, "occlusion") + _rows(sweep, "sweep")))
    _write_text(out / "table.tex", _latex(rows, occlusion))
    figures = _figures(out, cases, walker if occlusion is not None else None, kinematic, sweep, occlusion_frames)
    summary = {"command": command, "cases": cases,
               "occlusion": None if occlusion is None else occlusion | {"frames": list(occlusion_frames)},
               "occlusion_cases": pair, "sweep": sweep, "figures": figures, "not_run": list(not_run),
               "pass": {f"{r['clip']}/{r['likelihood']}": r["pass"] for r in rows}}
    _write_text(out / "metrics.json", json.dumps(summary, indent=1, default=float))


def write_video_report(out: Path, cases: Sequence[dict], command: str) -> None:
    """The video cases alone (``evaluation --video-only``): metrics.csv, metrics.json,
    table.tex and the errors_per_frame figure."""
    out.mkdir(parents=True, exist_ok=True)
    rows = _rows(cases)
    _write_text(out / "metrics.csv", _csv(rows))
    _write_text(out / "table.tex", _latex(rows, None))
    summary = {"command": command, "cases": cases, "figures": [_error_figure(out, cases)],
               "pass": {f"{r['clip']}/{r['likelihood']}/{r['prior']}": r["pass"] for r in rows}}
    _write_text(out / "metrics.json", json.dumps(summary, indent=1, default=float))
