"""The tables and bar figures of the smoothing evaluation (:mod:`problems.smooth.evaluation`),
made from its rows (one dict per corpus clip and method, keys :data:`COLUMNS`).

* :func:`not_run_rows`: the rows with a "not run" row for every case a partial run lacks;
* :func:`csv_text`: every column, one row per clip and method;
* :func:`tex_table`: the main columns as a LaTeX ``tabular`` (plain ``\\hline``, no package
  needed) that ``\\input``'s into any document; n/a cells are ``--``;
* :func:`text_table`: the same for the terminal;
* :func:`markdown_tables`: per clip and method the main numbers, and the item-5 targets,
  as GitHub markdown (``metrics.md``, for the READMEs);
* :func:`draw_bars`: MPJPE and acceleration error of each method side by side per clip
  (PDF and 300-dpi PNG).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Sequence

import numpy as np

COLUMNS = ("clip", "method", "status", "iterations", "time_s", "cpu_s", "plane", "coverage", "mpjpe_mm", "accel_mm",
           "skate_mm", "penetration_mm", "float_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm",
           "ground_angle_deg", "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left",
           "grf_corr_right", "grf_peak_err_left_pct", "grf_peak_err_right_pct")
"""Columns of ``metrics.csv`` (lengths in mm, angles in deg, forces in % body weight; time_s wall
and cpu_s process CPU seconds of the method, all its threads)."""
NUMERIC = tuple(c for c in COLUMNS if c not in ("clip", "method", "status", "plane"))

TEX_COLUMNS = (("mpjpe_mm", "MPJPE", 1), ("accel_mm", "accel.", 1), ("skate_mm", "skate", 1),
               ("penetration_mm", "pen.", 1), ("float_mm", "float", 1), ("skate_sole_mm", "skate$_s$", 1),
               ("penetration_sole_mm", "pen.$_s$", 1), ("float_sole_mm", "float$_s$", 1),
               ("ground_angle_deg", r"$\angle n$", 2), ("ground_offset_mm", r"$\Delta d$", 1),
               ("gravity_angle_deg", r"$\angle g$", 2), ("root_force_pct", r"$r_f$", 1),
               ("grf_corr_left", r"$r_L$", 2), ("grf_corr_right", r"$r_R$", 2))


NOT_RUN = "not run"


def not_run_rows(rows: Sequence[dict], clips: Sequence[str], methods: Sequence[str]) -> list[dict]:
    """``rows`` in the order of ``clips``, each clip followed by a row with status "not run"
    (and no numbers) for every method of ``methods`` it has no row of: a partial evaluation
    is a table with its missing cases listed, never filled in."""
    by_clip: dict[str, list[dict]] = {}
    for r in rows:
        by_clip.setdefault(r["clip"], []).append(r)
    out: list[dict] = []
    for clip in list(clips) + [c for c in by_clip if c not in clips]:
        have = by_clip.get(clip, [])
        out += have
        done = {r["method"] for r in have}
        out += [{"clip": clip, "method": m, "status": NOT_RUN} for m in methods if m not in done]
    return out


def fmt(value, digits: int = 2) -> str:
    """A cell: strings as they are, finite numbers with ``digits`` decimals, else ''."""
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def csv_text(rows: Sequence[dict]) -> str:
    """``metrics.csv``: a header of :data:`COLUMNS` and one line per row ('' where n/a)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([fmt(r.get(c, math.nan), 4) for c in COLUMNS])
    return buf.getvalue()


def rows_from_csv(text: str) -> list[dict]:
    """The rows of :func:`csv_text` back (numbers as floats, '' as NaN)."""
    rows = []
    for r in csv.DictReader(io.StringIO(text)):
        rows.append({k: ((float(v) if v else math.nan) if k in NUMERIC else v) for k, v in r.items()})
    return rows


def _tex(text: str) -> str:
    return text.replace("_", r"\_")


def tex_table(rows: Sequence[dict], command: str) -> str:
    """A LaTeX tabular of the main metrics, one block of rows per clip; n/a cells are '--'."""
    head = " & ".join(["clip", "method"] + [h for _, h, _ in TEX_COLUMNS])
    lines = [f"% made by: {command}",
             r"% MPJPE, accel. (mm/frame$^2$), skate, pen., float (foot markers; $_s$: the body's sole points), "
             r"$\Delta d$ in mm; angles in deg; $r_f$ RMS residual root force in \% body weight; "
             r"$r_L, r_R$ vertical GRF correlation with the plates",
             r"\begin{tabular}{ll" + "r" * len(TEX_COLUMNS) + "}", r"\hline", head + r" \\", r"\hline"]
    last = None
    for r in rows:
        clip = _tex(r["clip"]) if r["clip"] != last else ""
        if r["clip"] != last and last is not None:
            lines.append(r"\hline")
        last = r["clip"]
        cells = ([fmt(r.get(k, math.nan), d) or "--" for k, _, d in TEX_COLUMNS] if r.get("status") != NOT_RUN
                 else [rf"\multicolumn{{{len(TEX_COLUMNS)}}}{{l}}{{{NOT_RUN}}}"])
        lines.append(" & ".join([clip, _tex(r["method"])] + cells) + r" \\")
    lines += [r"\hline", r"\end{tabular}", ""]
    return "\n".join(lines)


def text_table(rows: Sequence[dict]) -> str:
    """The main columns as fixed-width text ('n/a' where a metric does not apply)."""
    keys = ("mpjpe_mm", "accel_mm", "skate_mm", "penetration_mm", "float_mm", "float_sole_mm",
            "ground_angle_deg", "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "time_s")
    head = f"{'clip':30s} {'method':15s}" + "".join(f"{k.replace('_mm', '').replace('_deg', '')[:10]:>11s}"
                                                  for k in keys)
    out = [head]
    for r in rows:
        out.append(f"{r['clip']:30s} {r['method']:15s}" + "".join(f"{fmt(r.get(k, math.nan), 2) or 'n/a':>11s}"
                                                                for k in keys))
    return "\n".join(out)


def _bars(rows: Sequence[dict], methods: Sequence[str], key: str, label: str, path: Path) -> list[Path]:
    from problems.common.figures import save_figure, subplots

    clips = list(dict.fromkeys(r["clip"] for r in rows))
    fig, ax = subplots(figsize=(10, 4.2), constrained_layout=True)
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        values = [next((r.get(key, math.nan) for r in rows if r["clip"] == c and r["method"] == m), math.nan) for c in clips]
        ax.bar(np.arange(len(clips)) + (i - (len(methods) - 1) / 2) * width, values, width, label=m)
    ax.set_xticks(np.arange(len(clips)))
    ax.set_xticklabels([c.replace("_gait2354", "").replace("deepmimic_", "") for c in clips], rotation=20)
    ax.set_ylabel(label)
    ax.set_xlabel("corpus clip")
    ax.legend(fontsize=8, ncol=len(methods), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    ax.grid(axis="y", alpha=0.3)
    return list(save_figure(fig, path))


def draw_bars(rows: Sequence[dict], methods: Sequence[str], out: Path) -> list[Path]:
    """``out/mpjpe_by_clip`` and ``out/accel_by_clip`` (.pdf, .png) for ``methods`` (in
    this order, those present in ``rows``)."""
    present = {r["method"] for r in rows}
    shown = [m for m in methods if m in present]
    return (_bars(rows, shown, "mpjpe_mm", "MPJPE (mm)", out / "mpjpe_by_clip")
            + _bars(rows, shown, "accel_mm", "acceleration error (mm/frame$^2$)", out / "accel_by_clip"))


MD_COLUMNS = (("status", "status", None), ("mpjpe_mm", "MPJPE", 1), ("accel_mm", "accel", 2),
              ("skate_sole_mm", "skate sole", 1), ("penetration_sole_mm", "pen. sole", 2),
              ("float_sole_mm", "float sole", 1), ("skate_mm", "skate mk", 1), ("penetration_mm", "pen. mk", 2),
              ("float_mm", "float mk", 1), ("ground_angle_deg", "ground deg", 2),
              ("ground_offset_mm", "offset err", 1), ("gravity_angle_deg", "gravity deg", 2),
              ("root_force_pct", "root F %BW", 2), ("grf_corr_left", "GRF r L", 2), ("grf_corr_right", "GRF r R", 2),
              ("grf_peak_err_left_pct", "peak err L %", 0), ("grf_peak_err_right_pct", "peak err R %", 0),
              ("time_s", "time s", 0), ("cpu_s", "CPU s", 0))


def markdown_tables(rows: Sequence[dict], targets: dict | str, command: str) -> str:
    """``metrics.md``: one markdown table of every row (n/a cells empty) and the item-5
    targets with pass/fail, headed by the command that made them."""
    lines = [f"Made by `{command}` (rebuilt from the clip files after every clip).", "",
             "MPJPE (mm; pelvis-aligned on -relative), accel (mm/frame^2), skate/pen./float (mm) of the body's "
             "sole points (sole) and of the file's foot markers (mk) against the method's plane (the smoother's "
             "own; the true one for the others; none on -relative), ground angle (deg) and offset error (mm), "
             "gravity angle (deg), RMS root force (% body weight), vertical GRF correlation and stance peak "
             "error against the plates.", "",
             "| clip | method | " + " | ".join(h for _, h, _ in MD_COLUMNS) + " |",
             "|---|---|" + "---|" * len(MD_COLUMNS)]
    for r in rows:
        cells = [fmt(r.get(k, math.nan), d) if d is not None else str(r.get(k, "")) for k, _, d in MD_COLUMNS]
        lines.append(f"| {r['clip']} | {r['method']} | " + " | ".join(cells) + " |")
    lines.append("")
    if isinstance(targets, dict):
        lines += [f"Item-5 targets: **{targets['passed']} of {targets['total']} pass**.", "",
                  "| target | value | pass |", "|---|---|---|"]
        lines += [f"| {t['target']} | {t['value_text']} | {'PASS' if t['pass'] else 'FAIL'} |"
                  for t in targets["targets"]]
    else:
        lines.append(f"Item-5 targets: {targets}.")
    return "\n".join(lines) + "\n"
