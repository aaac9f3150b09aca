"""The contact split (or another option) on whole corpus cases against the committed default rows
(issue 12 items 5-6).

``python -m bench.smooth_split_case --case deepmimic_walk-global --out DIR [--variant split]``
smooths the whole corpus case (seed 0, :func:`problems.smooth.case_solve.build_case`) at
``--rate`` (60 Hz, the corpus run's rate) with the smoother's defaults and the variant's
options (one thread): ``split`` (``SmoothOptions.contact_split``, the default) or
``end_frames=N`` (``SmoothOptions.end_frames``), scores it as the evaluation does
(:func:`problems.smooth.metrics.score`) and writes ``DIR/CASE-VARIANT.json``: the smoother row a corpus run's ``clips/CASE.json`` holds (for
``results/smooth/dforce_lever/whatif.py``), its stages (rate, status, iterations; and energy,
decrement), wall and CPU s, and the largest and
RMS distance of its joints from the committed default result's
(``--against``'s ``arrays/CASE-accel_where.npz``, ``result``).

``python -m bench.smooth_split_case --report DIR`` prints (and writes ``DIR/README.md``) the
item-5 metrics, status, iterations and CPU s of every case and variant in DIR side by side with the
committed default row of ``--against`` (``clips/CASE.json``; the default is not re-run: no
smoother code changed since that run's commit).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from problems.common.atomic import atomic_path

if TYPE_CHECKING:
    from problems.smooth.smoother import SmoothOptions

ROOT = Path(__file__).resolve().parents[1]
METRICS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
           "ground_offset_mm", "gravity_angle_deg", "root_force_pct")


def default_row(against: Path, case: str) -> dict:
    """The committed smoother row of ``case`` in the run ``against`` (with its stages)."""
    record = json.loads((against / "clips" / f"{case}.json").read_text())
    row = next(r for r in record["rows"] if r["method"] == "smoother")
    return {**row, "stages": record.get("stages"), "code": record.get("code")}


def variant_options(variant: str, rate: float) -> "SmoothOptions":
    """The smoother's options of a variant (module docstring); ValueError for another name."""
    from problems.smooth import smoother

    options = smoother.SmoothOptions(rate_hz=rate, threads=1)
    if variant == "split":
        return replace(options, contact_split=True)
    if variant.startswith("end_frames=") and variant[11:].isdigit():
        return replace(options, end_frames=int(variant[11:]))
    raise ValueError(f"unknown --variant {variant!r} (split, end_frames=N)")


def solve_case(case: str, rate: float, against: Path, variant: str = "split") -> dict:
    """The variant's row of ``case`` (module docstring)."""
    from problems.smooth import smoother
    from problems.smooth.case_solve import build_case
    from problems.smooth.metrics import output_of_result, score

    clip = build_case(case, 0)
    options = variant_options(variant, rate)
    lines: list[str] = []
    start, cpu = time.perf_counter(), time.process_time()
    result = smoother.smooth_motion(clip.motion, options, progress=lines.append)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    row = score(output_of_result(result, clip.motion), clip.motion, clip.root_relative)
    out = {"clip": case, "method": "smoother", "variant": variant, "status": result.status, "iterations": float(result.iterations),
           "time_s": wall, "cpu_s": cpu, **{k: (v if isinstance(v, str) else float(v)) for k, v in row.items()},
           "code": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                  text=True).stdout.strip(),
           "stages": [[s.rate_hz, s.solver_status, s.iterations] for s in result.stages],
           "stage_energy_decrement": [[s.objective, s.remaining_decrease] for s in result.stages], "progress": lines}
    ref = against / "arrays" / f"{case}-accel_where.npz"
    if ref.exists():
        with np.load(ref) as f:
            # a pelvis-relative case's arrays are not in the result's world frame: no distance there
            default = None if bool(f["relative"]) else f["result"]
        joints = result.joints
        if default is not None and len(joints) != len(default) and (len(joints) - 1) % max(len(default) - 1, 1) == 0:
            joints = joints[::(len(joints) - 1) // (len(default) - 1)]       # the default's at the clip's frames
        if default is not None and default.shape == joints.shape:
            gap = np.linalg.norm(joints - default, axis=-1) * 1000
            out["joints_from_default_mm"] = {"max": float(gap.max()), "rms": float(np.sqrt(np.mean(gap**2)))}
    return out


def report(folder: Path, against: Path) -> str:
    """Markdown: every split row of ``folder`` beside the committed default (module docstring)."""
    lines = [f"# Options on whole corpus cases (`python -m bench.smooth_split_case --report {folder} --against {against}`)",
             "",
             f"Variant rows: `python -m bench.smooth_split_case --case CASE --variant VARIANT --out {folder}` (each at "
             f"its code, one thread, 60 Hz, smooth slot, the machine shared: CPU s are the measure); default rows: the committed "
             f"run {against.name} (`clips/CASE.json`).", "",
             "| case | variant | code | status | stages: Hz status iterations | iterations | CPU s | " + " | ".join(METRICS)
             + " | joints from default max / RMS mm |", "|" + "---|" * (8 + len(METRICS))]
    rows = [json.loads(path.read_text()) for path in sorted(folder.glob("*.json"))]
    for case in dict.fromkeys(r["clip"] for r in rows):
        for name, row in [("default", default_row(against, case))] + [(r.get("variant", "split"), r) for r in rows
                                                                      if r["clip"] == case]:
            stages = "; ".join(f"{s['rate_hz']:g} {s['status']} {s['iterations']}" if isinstance(s, dict) else
                               f"{s[0]:g} {s[1]} {s[2]}" for s in row.get("stages") or [])
            gap = row.get("joints_from_default_mm")
            gap = "-" if gap is None else f"{gap['max']:.1f} / {gap['rms']:.2f}"
            lines.append(f"| {case} | {name} | {row.get('code', '')} | {row['status']} | {stages} | {row['iterations']:.0f} | "
                         f"{row['cpu_s']:.1f} | " + " | ".join(f"{row[k]:.3f}" for k in METRICS)
                         + f" | {gap} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring); exit 0, 2 for bad arguments."""
    ap = argparse.ArgumentParser(prog="python -m bench.smooth_split_case", description=__doc__.splitlines()[0])
    ap.add_argument("--case", help="corpus case (seed 0), e.g. deepmimic_walk-global")
    ap.add_argument("--rate", type=float, default=60.0, help="smoother output rate, Hz (default %(default)s)")
    ap.add_argument("--out", type=Path, help="folder of the variants' rows")
    ap.add_argument("--variant", default="split", help="split or end_frames=N (default %(default)s)")
    ap.add_argument("--report", type=Path, help="only print and write DIR/README.md from DIR's rows")
    ap.add_argument("--against", type=Path, required=True,
                    help="a corpus run (e.g. results/smooth/8eca87a-60hz, restored by "
                         "`git archive dec74f1 results/smooth/8eca87a-60hz | tar -x`)")
    args = ap.parse_args(argv)
    if not (args.against / "clips").is_dir():
        ap.error(f"{args.against}: not a corpus run (no clips/)")
    if args.report is not None:
        if not args.report.is_dir():
            ap.error(f"{args.report}: not a folder of split rows")
        text = report(args.report, args.against)
        with atomic_path(args.report / "README.md") as tmp:
            tmp.write_text(text)
        print(text, end="")
        return 0
    if args.case is None or args.out is None or not args.rate > 0:
        ap.error("need --case and --out (or --report DIR), and --rate > 0")
    if not (args.against / "clips" / f"{args.case}.json").is_file():
        ap.error(f"{args.case}: no committed row in {args.against}/clips")
    try:
        variant_options(args.variant, args.rate)
    except ValueError as exc:
        ap.error(str(exc))
    row = solve_case(args.case, args.rate, args.against, args.variant)
    with atomic_path(args.out / f"{args.case}-{args.variant}.json") as tmp:
        tmp.write_text(json.dumps(row, indent=1, default=float) + "\n")
    print(json.dumps({k: v for k, v in row.items() if k != "progress"}, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
