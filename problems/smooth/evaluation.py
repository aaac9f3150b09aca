"""The smoothing evaluation of issue 12 items 4 and 5: every method on every corpus clip,
scored by :mod:`problems.smooth.metrics`, against the item-5 targets; resumable per clip.

``python -m problems.smooth.evaluation --out results/smooth`` builds the corpus of
:mod:`problems.smooth.corpus` (seed 0) in memory and, clip by clip, runs the smoother
(:func:`problems.smooth.smoother.smooth_motion`, default options) and each baseline of
:data:`problems.smooth.baselines.BASELINES`, and writes to ``--out``:

* ``clips/<clip>.json``: the rows of one corpus clip (``input``: the corrupted track over its
  observed points; ``clean``: the clean clip against the true plane, the floor the data
  allow; ``start``: the smoother's initial 3 Hz kinematic fit of the input, so that the
  table says what its physics stages add; then each method), the seed, the smoother's output rate and code revision
  (``git describe``-like: commit, ``+dirty`` when ``problems/smooth`` had uncommitted
  changes) and its stages. Written as soon as the clip is done. A later run **resumes**: a
  clip whose file already has every requested method (same seed) is skipped, a clip that
  lacks some methods gets only those (``--redo`` recomputes everything);
* ``metrics.csv``, ``metrics.tex``, ``metrics.md`` (:mod:`problems.smooth.tables`) and ``summary.json``
  (each item-5 target with its number, per-clip values, pass/fail; :mod:`problems.smooth.targets`):
  rebuilt after every clip from **all** clip files of ``--out`` that belong to the corpus
  (also those of earlier runs), so a stopped run still counts what it finished;
  ``summary.json`` says which clips are in (``clips_done``/``clips_missing``) and the code
  revision of each smoother row;
* ``mpjpe_by_clip`` and ``accel_by_clip`` (.pdf, .png), at the end (``--replot`` redraws
  them from the clip files);
* ``arrays/<clip>-accel_where.npz`` (and ``-grf_check.npz`` with plates): the smoother's
  per-frame arrays, so that ``python -m problems.smooth.accel_where --load`` and
  ``python -m problems.smooth.grf_check --load`` analyse every case without a solve;
* ``<clip>/``: the smoother's plots (:func:`problems.smooth.plots.write_plots`) for each
  world-frame clip, and ``<clip>.mp4`` (:func:`problems.smooth.video.write_video`) for the
  clip given by ``--video``.

Splitting (:mod:`problems.smooth.cases`): ``--only`` names the cases (corpus clips) to run,
``--part k/n`` keeps every n-th of them, ``--reverse`` walks them from the end, and
``--budget`` starts no case after that many seconds. Each case is claimed while it runs
(``clips/<case>.claim``), so two jobs on one ``--out`` never compute the same case; a job
stopped by its time limit loses only the case it was computing (no file: "not run").
The tables list every corpus case a run lacks as a "not run" row, with no numbers.
``--threads`` sets the smoother's Hessian threads (1 in a shared job slot; results do not
depend on it); ``--seconds`` builds a shorter corpus (each clip's first seconds) to
smoke-test a run's scripts: its clip files record their length and never count for
another length.

A smoother that raises on a clip is recorded as ``crashed: <error>`` with no numbers (its
targets fail) and the run goes on. The smoother is required: when ``problems.smooth.smoother``
cannot be imported the command stops with a one-line error (exit 1) before writing anything,
unless ``--methods`` leaves it out on purpose (then ``summary.json`` says the targets were
not evaluated). Progress goes to stderr: the clip, its position in the run, each method's
time and MPJPE, the smoother's own progress lines, and the time elapsed.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from dataclasses import fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import FAILED
from problems.smooth.baselines import BASELINES
from problems.smooth.cases import CLIP_DIR, claim, claim_owner, clip_path, read_record, to_json, write_record
from problems.smooth.corpus import (CLEAN_CLIPS, CLIP_SECONDS, VARIANTS, CorpusClip, build_corpus, parameters,
                                   statistics)
from problems.smooth.evaluation_args import build_parser, chosen_cases
from problems.smooth.metrics import (Output, clean_soles, fitted_soles, kinematic_output, output_of_motion,
                                    output_of_result, score)
from problems.smooth.tables import COLUMNS, csv_text, draw_bars, markdown_tables, not_run_rows, tex_table, text_table
from problems.smooth.targets import evaluate_targets

if TYPE_CHECKING:
    from problems.smooth.result import SmoothResult

SMOOTHER = "smoother"
METHODS = (SMOOTHER,) + tuple(BASELINES)
REFERENCE_ROWS = ("input", "clean", "start")
ARRAY_DIR = "arrays"
"""Subdirectory of ``--out`` with the smoother's per-frame arrays of each case (:func:`save_arrays`)."""
DEFAULT_RATE_HZ = 120.0
"""The smoother's default output rate (``SmoothOptions.rate_hz``), recorded with each clip."""
REPO = Path(__file__).resolve().parents[2]


class SmootherUnavailable(RuntimeError):
    """The smoother cannot be imported: the evaluation refuses to run without it."""


def load_smoother(rate_hz: float | None = None, threads: int | None = None) -> Callable:
    """A function Motion -> SmoothResult running the smoother with its default options (the
    output rate ``rate_hz`` and the Hessian threads ``threads`` if given) and printing its
    progress, or :class:`SmootherUnavailable`."""
    try:
        from problems.smooth.smoother import SmoothOptions, smooth_motion
    except ImportError as exc:
        raise SmootherUnavailable(f"the smoother is not available (problems.smooth.smoother: {exc}); "
                                  f"run with --methods {','.join(BASELINES)} to score the baselines only") from None

    def progress(*args, **kwargs) -> None:
        print("      ", *args, file=sys.stderr, flush=True)

    given = {k: v for k, v in (("rate_hz", rate_hz), ("threads", threads)) if v is not None}
    if "threads" in given and "threads" not in {f.name for f in fields(SmoothOptions)}:
        raise SmootherUnavailable("this smoother has no 'threads' option: run without --threads")
    options = SmoothOptions(**given)

    def run(motion):
        return smooth_motion(motion, options, progress)

    return run


def code_revision() -> str:
    """The commit of the tree (short hash), ``+dirty`` when ``problems/smooth`` has
    uncommitted changes; ``unknown`` outside a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "problems/smooth"], cwd=REPO,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


# -- one clip ------------------------------------------------------------------------------------
def _row(clip: CorpusClip, method: str, output: Output, status: str, seconds: float,
         iterations: float = math.nan, cpu_seconds: float = math.nan) -> dict:
    return {"clip": clip.name, "method": method, "status": status, "iterations": iterations, "time_s": seconds,
            "cpu_s": cpu_seconds, **score(output, clip.motion, clip.root_relative)}


def reference_rows(clip: CorpusClip) -> list[dict]:
    """The ``input``, ``clean`` and ``start`` rows of a clip: the clean one with the sole
    points of the kinematic fit of the clean clip; ``start`` the smoother's initial kinematic
    fit of the input (its 3 Hz time constant, whole-foot gaps filled as the smoother's default
    ``SmoothOptions.fill_foot_gaps`` says), which says what its physics stages add."""
    soles = clean_soles(clip.motion)[0]
    clean = output_of_motion(clip.motion, clean=True)
    clean = Output(fps=clean.fps, names=clean.names, positions=clean.positions, soles=soles)
    from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions
    start = kinematic_output(clip.motion, INIT_SMOOTHNESS_S, SmoothOptions().fill_foot_gaps)
    return [_row(clip, "input", output_of_motion(clip.motion), "", 0.0),
            _row(clip, "clean", clean, "", 0.0),
            _row(clip, "start", start, "", 0.0)]


def evaluate_clip(clip: CorpusClip, methods: Sequence[str], smoother: Callable | None,
                  after_smoothing: Callable[[CorpusClip, object], None] | None = None
                  ) -> tuple[list[dict], list[dict]]:
    """(rows of ``methods`` on ``clip``, the smoother's stage reports)."""
    rows: list[dict] = []
    stages: list[dict] = []
    for method in methods:
        start, cpu = time.perf_counter(), time.process_time()
        if method == SMOOTHER:
            try:
                result = smoother(clip.motion)
            except Exception as exc:  # noqa: BLE001 - a crash on one clip is recorded, not fatal
                seconds = time.perf_counter() - start
                message = f"crashed: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
                print(f"   {method}: {message}", file=sys.stderr, flush=True)
                rows.append({"clip": clip.name, "method": method, "status": message, "time_s": seconds,
                             **{k: math.nan for k in COLUMNS[5:]}, "plane": "none"})
                continue
            seconds = time.perf_counter() - start
            rows.append(_row(clip, method, output_of_result(result, clip.motion), result.status, seconds,
                             float(result.iterations), time.process_time() - cpu))
            stages = [{"rate_hz": s.rate_hz, "frames": s.n_frames, "status": s.solver_status,
                       "iterations": s.iterations, "objective": s.objective, "wall_time_s": s.wall_time_s}
                      for s in result.stages]
            if after_smoothing is not None:
                after_smoothing(clip, result)
        else:
            out = BASELINES[method](clip.motion)
            seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
            output = output_of_motion(out)
            if not clip.root_relative:          # the body's sole points under the filtered track
                output = replace(output, soles=fitted_soles(out, np.asarray(out.positions))[0])
            rows.append(_row(clip, method, output, "solved", seconds, cpu_seconds=cpu))
        print(f"   {method:15s} {seconds:7.1f} s  MPJPE {rows[-1]['mpjpe_mm']:6.1f} mm  {rows[-1]['status']}",
              file=sys.stderr, flush=True)
    return rows, stages


def _same_corpus(record: dict | None, seed: int, seconds: float) -> bool:
    """A clip file made from this corpus: the same seed and clip length (files without a
    length were made at :data:`CLIP_SECONDS`)."""
    return record is not None and record.get("seed") == seed and record.get("seconds", CLIP_SECONDS) == seconds


def collect(out: Path, corpus: Sequence[CorpusClip], seed: int,
            seconds: float = CLIP_SECONDS) -> tuple[list[dict], dict[str, dict]]:
    """(rows of every corpus clip that has a file of this seed and clip length, in corpus
    order with the methods in :data:`METHODS` order; the records by clip)."""
    order = {m: i for i, m in enumerate(REFERENCE_ROWS + METHODS)}
    rows: list[dict] = []
    records: dict[str, dict] = {}
    for clip in corpus:
        record = read_record(clip_path(out, clip.name))
        if not _same_corpus(record, seed, seconds):
            continue
        records[clip.name] = record
        rows += sorted(record["rows"], key=lambda r: order.get(r["method"], len(order)))
    return rows, records


def write_tables(out: Path, corpus: Sequence[CorpusClip], seed: int, methods: Sequence[str],
                 command: str, seconds: float = CLIP_SECONDS) -> dict:
    """Rebuild metrics.csv, metrics.tex and summary.json from the clip files; returns the summary."""
    rows, records = collect(out, corpus, seed, seconds)
    smoothed = [c.name for c in corpus if c.name in records
                and any(r["method"] == SMOOTHER for r in records[c.name]["rows"])]
    baselines = [m for m in BASELINES if any(r["method"] == m for r in rows)]
    summary = {
        "command": command, "seed": seed, "clip_seconds": seconds, "corpus": parameters(),
        "clips_done": [c.name for c in corpus if c.name in records],
        "clips_missing": [c.name for c in corpus if c.name not in records],
        "complete": len(records) == len(corpus),
        "smoother_code": {c: records[c].get("code", "unknown") for c in smoothed},
        "smoother_rate_hz": {c: records[c].get("rate_hz", DEFAULT_RATE_HZ) for c in smoothed},
        "smoother_stages": {c: records[c].get("stages", []) for c in smoothed},
        "clips": [statistics(c) for c in corpus if c.name in records],
        "smoother_missing": [c.name for c in corpus if c.name not in smoothed],
        "targets": (evaluate_targets(rows, baselines, [c.name for c in corpus]) if smoothed
                    else "not evaluated: the smoother was not run (--methods)"),
    }
    table = not_run_rows(rows, [c.name for c in corpus], METHODS)
    with atomic_path(out / "metrics.csv") as tmp:
        tmp.write_text(csv_text(table))
    with atomic_path(out / "metrics.tex") as tmp:
        tmp.write_text(tex_table(table, command))
    with atomic_path(out / "metrics.md") as tmp:
        tmp.write_text(markdown_tables(table, summary["targets"], command))
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(to_json(summary), indent=2, allow_nan=False, default=str) + "\n")
    return summary


# -- the command -------------------------------------------------------------------------------------
def _run_case(out: Path, clip: CorpusClip, methods: Sequence[str], smoother: Callable | None,
              after_smoothing: Callable, args, code: str | None, rate: float, head: str) -> bool:
    """Compute the methods ``clip``'s file lacks and write the file; False when nothing was to do."""
    path = clip_path(out, clip.name)
    record = None if args.redo else read_record(path)
    if not _same_corpus(record, args.seed, args.seconds):
        record = None
    if record is not None and SMOOTHER in methods and record.get("rate_hz", DEFAULT_RATE_HZ) != rate:
        record["rows"] = [r for r in record["rows"] if r["method"] != SMOOTHER]   # made at another rate
    have = {r["method"] for r in record["rows"]} if record is not None else set()
    todo = [m for m in methods if m not in have]
    if not todo and all(r in have for r in REFERENCE_ROWS):
        print(f"{head}: done in {path}, skipped", file=sys.stderr, flush=True)
        return False
    print(f"{head}: {', '.join(todo)}", file=sys.stderr, flush=True)
    rows, stages = evaluate_clip(clip, todo, smoother, after_smoothing)
    kept = [r for r in (record["rows"] if record is not None else []) if r["method"] not in REFERENCE_ROWS]
    write_record(path, {"clip": clip.name, "seed": args.seed, "seconds": args.seconds, "rows": reference_rows(clip) + kept + rows,
                        "code": code if SMOOTHER in todo else (record or {}).get("code"),
                        "rate_hz": rate if SMOOTHER in todo else (record or {}).get("rate_hz"),
                        "stages": stages if SMOOTHER in todo else (record or {}).get("stages", [])})
    return True



def save_arrays(out: Path, clip: CorpusClip, result: SmoothResult) -> list[Path]:
    """Write the smoother's per-frame arrays of ``clip`` for the diagnoses' ``--load``:
    ``arrays/<clip>-accel_where.npz`` (:func:`problems.smooth.accel_where.arrays_of`) and, on a
    clip with force plates, ``arrays/<clip>-grf_check.npz`` (:func:`problems.smooth.grf_check.arrays_of`);
    atomically. The written paths."""
    from problems.smooth import accel_where, grf_check
    makers = [("accel_where", accel_where.arrays_of)]
    if clip.motion.reference_grf is not None:
        makers.append(("grf_check", grf_check.arrays_of))
    written = []
    for name, make in makers:
        path = out / ARRAY_DIR / f"{clip.name}-{name}.npz"
        arrays = make(clip, result)
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)
        written.append(path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser(METHODS)
    args = parser.parse_args(argv)
    clips = [c for c in args.clips.split(",") if c]
    variants = [v for v in args.variants.split(",") if v]
    methods = [m for m in args.methods.split(",") if m]
    bad = ([c for c in clips if c not in CLEAN_CLIPS] + [v for v in variants if v not in VARIANTS]
           + [m for m in methods if m not in METHODS])
    if bad or not clips or not methods or not variants:
        parser.error(f"unknown or empty --clips/--variants/--methods {', '.join(bad) or '(empty)'} "
                     f"(clips: {', '.join(CLEAN_CLIPS)}; variants: {', '.join(VARIANTS)}; "
                     f"methods: {', '.join(METHODS)})")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    if args.rate is not None and not (math.isfinite(args.rate) and args.rate > 0):
        parser.error(f"--rate must be a positive number of Hz, got {args.rate}")
    if args.threads is not None and args.threads < 1:
        parser.error(f"--threads must be an integer >= 1, got {args.threads}")
    if args.budget is not None and not (math.isfinite(args.budget) and args.budget >= 0):
        parser.error(f"--budget must be a number of seconds >= 0, got {args.budget}")
    out = args.out
    if out.exists() and not out.is_dir():
        parser.error(f"--out {out} exists and is not a directory")
    if args.seconds is None:
        args.seconds = CLIP_SECONDS
        full_corpus = build_corpus(args.seed)
    elif not (math.isfinite(args.seconds) and args.seconds > 0):
        parser.error(f"--seconds must be a positive number of s, got {args.seconds}")
    else:
        try:
            full_corpus = build_corpus(args.seed, clips=clips, seconds=args.seconds)
        except ValueError as exc:
            parser.error(f"--seconds {args.seconds:g}: {exc}")
    command = "python -m problems.smooth.evaluation " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.replot:
        if not (out / CLIP_DIR).is_dir():
            parser.error(f"--replot: no {out / CLIP_DIR}")
        rows, _ = collect(out, full_corpus, args.seed, args.seconds)
        write_tables(out, full_corpus, args.seed, methods, command, args.seconds)
        draw_bars(rows, ("input", "start") + METHODS, out)
        return 0
    try:
        smoother = load_smoother(args.rate, args.threads) if SMOOTHER in methods else None
    except SmootherUnavailable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return FAILED
    chosen = chosen_cases(full_corpus, clips, variants, args, parser)
    code = code_revision() if SMOOTHER in methods else None
    rate = DEFAULT_RATE_HZ if args.rate is None else float(args.rate)

    def after_smoothing(clip: CorpusClip, result) -> None:
        save_arrays(out, clip, result)
        if not args.no_plots and not clip.root_relative:
            from problems.smooth.plots import write_plots
            write_plots(result, clip.motion, out / clip.name)
        if clip.name == args.video:
            from problems.smooth.video import write_video
            write_video(result, clip.motion, out / f"{clip.name}.mp4")

    start = time.perf_counter()
    for k, clip in enumerate(chosen, start=1):
        elapsed = time.perf_counter() - start
        if args.budget is not None and elapsed > args.budget:
            left = ", ".join(c.name for c in chosen[k - 1:])
            print(f"budget of {args.budget:g} s used ({elapsed:.0f} s): not started: {left}", file=sys.stderr)
            break
        head = (f"[{k}/{len(chosen)}] {clip.name}: {clip.motion.n_frames} frames at {clip.motion.fps:g} Hz, "
                f"{elapsed:.0f} s elapsed")
        with claim(out / CLIP_DIR, clip.name) as mine:
            if not mine:
                owner = claim_owner(out / CLIP_DIR / f"{clip.name}.claim")
                print(f"{head}: claimed by {owner or 'another job'}, skipped", file=sys.stderr, flush=True)
                continue
            if _run_case(out, clip, methods, smoother, after_smoothing, args, code, rate, head):
                write_tables(out, full_corpus, args.seed, methods, command, args.seconds)
    summary = write_tables(out, full_corpus, args.seed, methods, command, args.seconds)
    rows, _ = collect(out, full_corpus, args.seed, args.seconds)
    if rows:
        if not args.no_plots:
            draw_bars(rows, ("input", "start") + METHODS, out)
        print(text_table(rows))
    if isinstance(summary["targets"], dict):
        for t in summary["targets"]["targets"]:
            print(f"{'PASS' if t['pass'] else 'FAIL'}  {t['target']}: {t['value_text']}")
    print(f"{len(summary['clips_done'])} of {len(full_corpus)} corpus clips in {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
