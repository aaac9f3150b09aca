"""The smoothing evaluation of issue 12 items 4 and 5: every method on every corpus clip in
one run, scored by :mod:`problems.smooth.metrics`, against the item-5 targets.

``python -m problems.smooth.evaluation --out results/smooth`` builds the corpus of
:mod:`problems.smooth.corpus` (seed 0) in memory, runs the smoother
(:func:`problems.smooth.smoother.smooth_motion`, default options) and each baseline of
:data:`problems.smooth.baselines.BASELINES` on every clip, and writes to ``--out``:

* ``metrics.csv``: one row per clip and method (plus the rows ``input``, the corrupted
  track itself over its observed points, and ``clean``, the clean clip against the true
  plane: the floor the data allow), every metric, the method's wall time and status;
* ``metrics.tex``: the main columns as a LaTeX ``tabular`` (plain ``\\hline``, no package
  needed) that ``\\input``'s into any document;
* ``summary.json``: each item-5 target with its number, per-clip values and pass/fail;
  these three are rewritten after every clip (``clips_done`` / ``complete`` say how far a
  run got), the figures at the end;
* ``mpjpe_by_clip`` and ``accel_by_clip`` (.pdf, .png): the methods side by side;
* ``<clip>/``: the smoother's plots (:func:`problems.smooth.plots.write_plots`) for each
  world-frame clip, and ``<clip>.mp4`` (:func:`problems.smooth.video.write_video`) for the
  clip given by ``--video``.

A smoother that raises on a clip is recorded as ``crashed: <error>`` with no numbers (its
targets fail) and the run goes on. The smoother is required: when ``problems.smooth.smoother`` cannot be imported the command
stops with a one-line error (exit 1) before writing anything, unless ``--methods`` leaves it
out on purpose (then ``summary.json`` says the targets were not evaluated).
"""

from __future__ import annotations

import csv
import io
import json
import math
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import FAILED, Parser
from problems.smooth.baselines import BASELINES
from problems.smooth.corpus import CLEAN_CLIPS, CorpusClip, build_corpus, parameters, statistics
from problems.smooth.metrics import Output, output_of_motion, output_of_result, score
from problems.smooth.targets import evaluate_targets

SMOOTHER = "smoother"
METHODS = (SMOOTHER,) + tuple(BASELINES)
REFERENCE_ROWS = ("input", "clean")
COLUMNS = ("clip", "method", "status", "time_s", "plane", "coverage", "mpjpe_mm", "accel_mm", "skate_mm",
           "penetration_mm", "float_mm", "ground_angle_deg", "ground_offset_mm", "gravity_angle_deg",
           "root_force_pct", "grf_corr_left", "grf_corr_right", "grf_peak_err_left_pct", "grf_peak_err_right_pct")


class SmootherUnavailable(RuntimeError):
    """The smoother cannot be imported: the evaluation refuses to run without it."""


def load_smoother() -> Callable:
    """A function Motion -> SmoothResult running the smoother with its default options and
    printing its progress, or :class:`SmootherUnavailable`."""
    try:
        from problems.smooth.smoother import SmoothOptions, smooth_motion
    except ImportError as exc:
        raise SmootherUnavailable(f"the smoother is not available (problems.smooth.smoother: {exc}); "
                                  f"run with --methods {','.join(BASELINES)} to score the baselines only") from None

    def progress(*args, **kwargs) -> None:
        print("      ", *args, file=sys.stderr, flush=True)

    def run(motion):
        return smooth_motion(motion, SmoothOptions(), progress)

    return run


def _row(clip: CorpusClip, method: str, output: Output, status: str, seconds: float) -> dict:
    return {"clip": clip.name, "method": method, "status": status, "time_s": seconds,
            **score(output, clip.motion, clip.root_relative)}


def evaluate(clips: Sequence[CorpusClip], methods: Sequence[str], smoother: Callable | None,
             after_smoothing: Callable[[CorpusClip, object], None] | None = None,
             after_clip: Callable[[list[dict], int], None] | None = None) -> list[dict]:
    """Score ``methods`` (and the reference rows) on every clip; returns the rows.
    ``after_smoothing(clip, result)`` is called with each smoother result (plots, video),
    ``after_clip(rows so far, clips done)`` after each clip (partial outputs)."""
    rows: list[dict] = []
    for done, clip in enumerate(clips, start=1):
        print(f"{clip.name}: {clip.motion.n_frames} frames at {clip.motion.fps:g} Hz", file=sys.stderr, flush=True)
        rows.append(_row(clip, "input", output_of_motion(clip.motion), "", 0.0))
        rows.append(_row(clip, "clean", output_of_motion(clip.motion, clean=True), "", 0.0))
        for method in methods:
            start = time.perf_counter()
            if method == SMOOTHER:
                try:
                    result = smoother(clip.motion)
                except Exception as exc:  # noqa: BLE001 - a crash on one clip is recorded, not fatal
                    seconds = time.perf_counter() - start
                    message = f"crashed: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
                    print(f"   {method}: {message}", file=sys.stderr, flush=True)
                    rows.append({"clip": clip.name, "method": method, "status": message, "time_s": seconds,
                                 **{k: math.nan for k in COLUMNS[4:]}, "plane": "none"})
                    continue
                seconds = time.perf_counter() - start
                rows.append(_row(clip, method, output_of_result(result), result.status, seconds))
                if after_smoothing is not None:
                    after_smoothing(clip, result)
            else:
                out = BASELINES[method](clip.motion)
                seconds = time.perf_counter() - start
                rows.append(_row(clip, method, output_of_motion(out), "solved", seconds))
            print(f"   {method:15s} {seconds:7.1f} s  MPJPE {rows[-1]['mpjpe_mm']:6.1f} mm", file=sys.stderr,
                  flush=True)
        if after_clip is not None:
            after_clip(rows, done)
    return rows


# -- writing -----------------------------------------------------------------------------------
def _fmt(value, digits: int = 2) -> str:
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def csv_text(rows: Sequence[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_fmt(r.get(c, math.nan), 4) for c in COLUMNS])
    return buf.getvalue()


TEX_COLUMNS = (("mpjpe_mm", "MPJPE", 1), ("accel_mm", "accel.", 1), ("skate_mm", "skate", 1),
               ("penetration_mm", "pen.", 1), ("float_mm", "float", 1), ("ground_angle_deg", r"$\angle n$", 2),
               ("ground_offset_mm", r"$\Delta d$", 1), ("gravity_angle_deg", r"$\angle g$", 2),
               ("root_force_pct", r"$r_f$", 1))


def _tex(text: str) -> str:
    return text.replace("_", r"\_")


def tex_table(rows: Sequence[dict]) -> str:
    """A LaTeX tabular of the main metrics, one block of rows per clip; n/a cells are '--'."""
    head = " & ".join(["clip", "method"] + [h for _, h, _ in TEX_COLUMNS])
    lines = [r"% made by: python -m problems.smooth.evaluation --out results/smooth",
             r"% MPJPE, accel. (mm/frame$^2$), skate, pen., float, $\Delta d$ in mm; angles in deg; "
             r"$r_f$ RMS residual root force in \% body weight",
             r"\begin{tabular}{ll" + "r" * len(TEX_COLUMNS) + "}", r"\hline", head + r" \\", r"\hline"]
    last = None
    for r in rows:
        clip = _tex(r["clip"]) if r["clip"] != last else ""
        if r["clip"] != last and last is not None:
            lines.append(r"\hline")
        last = r["clip"]
        cells = [_fmt(r.get(k, math.nan), d) or "--" for k, _, d in TEX_COLUMNS]
        lines.append(" & ".join([clip, _tex(r["method"])] + cells) + r" \\")
    lines += [r"\hline", r"\end{tabular}", ""]
    return "\n".join(lines)


def text_table(rows: Sequence[dict]) -> str:
    keys = ("mpjpe_mm", "accel_mm", "skate_mm", "penetration_mm", "float_mm", "ground_angle_deg",
            "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "time_s")
    head = f"{'clip':30s} {'method':15s}" + "".join(f"{k.replace('_mm', '').replace('_deg', '')[:10]:>11s}"
                                                  for k in keys)
    out = [head]
    for r in rows:
        out.append(f"{r['clip']:30s} {r['method']:15s}" + "".join(f"{_fmt(r.get(k, math.nan), 2) or 'n/a':>11s}"
                                                                for k in keys))
    return "\n".join(out)


def _bars(rows: Sequence[dict], methods: Sequence[str], key: str, label: str, path: Path) -> list[Path]:
    from problems.common.figures import save_figure, subplots

    clips = list(dict.fromkeys(r["clip"] for r in rows))
    fig, ax = subplots(figsize=(10, 4.2), constrained_layout=True)
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        values = [next((r[key] for r in rows if r["clip"] == c and r["method"] == m), math.nan) for c in clips]
        ax.bar(np.arange(len(clips)) + (i - (len(methods) - 1) / 2) * width, values, width, label=m)
    ax.set_xticks(np.arange(len(clips)))
    ax.set_xticklabels([c.replace("_gait2354", "").replace("deepmimic_", "") for c in clips], rotation=20)
    ax.set_ylabel(label)
    ax.set_xlabel("corpus clip")
    ax.legend(fontsize=8, ncol=len(methods), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    ax.grid(axis="y", alpha=0.3)
    return list(save_figure(fig, path))


def _draw_bars(rows: Sequence[dict], out: Path) -> None:
    present = {r["method"] for r in rows}
    shown = [m for m in ("input",) + METHODS if m in present]
    _bars(rows, shown, "mpjpe_mm", "MPJPE (mm)", out / "mpjpe_by_clip")
    _bars(rows, shown, "accel_mm", "acceleration error (mm/frame$^2$)", out / "accel_by_clip")


def replot(out: Path, parser: Parser) -> int:
    """Redraw the bar figures from ``out/metrics.csv``."""
    path = out / "metrics.csv"
    if not path.is_file():
        parser.error(f"--replot: no {path}")
    with path.open() as f:
        rows = [{k: (float(v) if k.endswith(("_mm", "_deg", "_pct")) and v else (math.nan if k.endswith(
            ("_mm", "_deg", "_pct")) else v)) for k, v in r.items()} for r in csv.DictReader(f)]
    _draw_bars(rows, out)
    return 0


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.smooth.evaluation",
                    description="Run the smoother and the baselines on the seeded corruption corpus and "
                                "score them against the clean clips (issue 12 items 4 and 5).")
    parser.add_argument("--out", required=True, type=Path, help="output directory (e.g. results/smooth)")
    parser.add_argument("--seed", type=int, default=0, help="corpus seed (integer >= 0; default 0)")
    parser.add_argument("--clips", default=",".join(CLEAN_CLIPS),
                        help=f"comma-separated clean clips to corrupt (default all: {','.join(CLEAN_CLIPS)})")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help=f"comma-separated methods (default all: {','.join(METHODS)})")
    parser.add_argument("--video", default="deepmimic_jump-global",
                        help="corpus clip whose smoother result is rendered to <clip>.mp4 ('' for none)")
    parser.add_argument("--no-plots", action="store_true", help="skip the smoother's per-clip plots")
    parser.add_argument("--replot", action="store_true",
                        help="only redraw the bar figures from --out's metrics.csv (e.g. of a run stopped "
                             "before its end); evaluates nothing")
    args = parser.parse_args(argv)
    if args.replot:
        return replot(args.out, parser)
    clips = [c for c in args.clips.split(",") if c]
    methods = [m for m in args.methods.split(",") if m]
    bad = [c for c in clips if c not in CLEAN_CLIPS] + [m for m in methods if m not in METHODS]
    if bad or not clips or not methods:
        parser.error(f"unknown or empty --clips/--methods {', '.join(bad) or '(empty)'} "
                     f"(clips: {', '.join(CLEAN_CLIPS)}; methods: {', '.join(METHODS)})")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    if args.out.exists() and not args.out.is_dir():
        parser.error(f"--out {args.out} exists and is not a directory")
    try:
        smoother = load_smoother() if SMOOTHER in methods else None
    except SmootherUnavailable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return FAILED

    out = args.out
    corpus = build_corpus(args.seed, clips=clips)

    def after_smoothing(clip: CorpusClip, result) -> None:
        if not args.no_plots and not clip.root_relative:
            from problems.smooth.plots import write_plots
            write_plots(result, clip.motion, out / clip.name)
        if clip.name == args.video:
            from problems.smooth.video import write_video
            write_video(result, clip.motion, out / f"{clip.name}.mp4")

    command = "python -m problems.smooth.evaluation " + " ".join(argv if argv is not None else sys.argv[1:])
    summary: dict = {}

    def write_tables(rows: list[dict], done: int) -> None:
        out.mkdir(parents=True, exist_ok=True)
        _write_text(out / "metrics.csv", csv_text(rows))
        _write_text(out / "metrics.tex", tex_table(rows))
        summary.clear()
        summary.update({
            "command": command, "seed": args.seed, "methods": methods, "corpus": parameters(),
            "clips_done": done, "clips_total": len(corpus), "complete": done == len(corpus),
            "clips": [statistics(c) for c in corpus[:done]],
            "targets": evaluate_targets(rows, [m for m in methods if m != SMOOTHER]) if SMOOTHER in methods
            else "not evaluated: the smoother was not run (--methods)"})
        _write_text(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False, default=str) + "\n")

    rows = evaluate(corpus, methods, smoother, after_smoothing, write_tables)
    _draw_bars(rows, out)
    print(text_table(rows))
    if isinstance(summary["targets"], dict):
        for t in summary["targets"]["targets"]:
            print(f"{'PASS' if t['pass'] else 'FAIL'}  {t['target']}: {t['value_text']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
