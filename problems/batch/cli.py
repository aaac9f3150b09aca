"""``python -m problems.batch TASK 'GLOB' --out DIR [--workers N] [--scheduler ADDR] [-- OPTIONS]``:
run one task over many clips, resumably.

TASK is ``contact``, ``smooth`` or ``track``; every file matched by GLOB (quoted, so that
the shell does not expand it; ``**`` matches directories recursively) is one clip, run
through the task's own CLI in-process (``python -m problems.TASK CLIP --out OUT OPTIONS``,
OPTIONS being everything after ``--``). DIR receives, per clip, ``<stem>.h5`` (the
task's output), ``logs/<stem>.log`` (its stdout and stderr) and ``<stem>/...`` (any other
file the task wrote into ``{dir}``, e.g. ``-- --plots {dir}/plots``), plus
``status.csv`` (:mod:`problems.batch.table`: one row appended as each clip finishes) and
``summary.pdf``/``.png``. A progress bar goes to stderr.

Rerunning the same command resumes: clips with a row are skipped, failures are kept with
their reasons (``--retry-failed`` runs them again). Exit status: 0 every clip solved, 1
some clip failed/refused/error, 2 bad input (one line, nothing written), 130 interrupted
(Ctrl-C; rerun to resume).
"""

from __future__ import annotations

import glob
import os
import sys
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

from problems.batch.backends import Progress, WorkerDied, outcomes, scheduler_problem
from problems.batch.table import Row, StatusTable, TableError
from problems.batch.tasks import TASKS, ClipOutcome, clip_stem
from problems.common.atomic import atomic_path
from problems.common.cli import BAD_INPUT, FAILED, Parser, output_dir_problem

INTERRUPTED = 130


def build_parser() -> Parser:
    p = Parser(prog="python -m problems.batch",
               description="Run a task (contact, smooth, track) over many clips: one output per clip, a resumable "
                           "status table, a progress bar and a summary figure; local processes or a Dask cluster. "
                           "Everything after -- is passed to the task's CLI (python -m problems.TASK CLIP --out "
                           "DIR/<stem>.h5 OPTIONS); in it {dir} is the clip's private directory (files written there "
                           "land in DIR/<stem>/) and {clip} the clip's stem. DIR gets <stem>.h5, logs/<stem>.log, "
                           "status.csv (one row per finished clip: rerun to resume) and summary.pdf/.png. Exit status "
                           "0 all solved, 1 some clip failed/refused/error, 2 bad input, 130 interrupted.",
               epilog="example: python -m problems.batch contact 'clips/*.h5' --out out/contact --workers 2 -- --quiet")
    p.add_argument("task", choices=sorted(TASKS), help="the task CLI run on every clip")
    p.add_argument("pattern", metavar="GLOB", help="input clips, a quoted glob ('**' recursive)")
    p.add_argument("--out", required=True, type=Path, help="output directory (created; reused to resume)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="local worker processes (default: all cores; 1 = in this process); "
                        "with --scheduler: ignored (the cluster's workers run the clips)")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: local processes); the clips "
                        "must be readable at the same path on every worker")
    p.add_argument("--retry-failed", action="store_true",
                   help="also rerun clips whose latest row is failed/refused/error (default: keep them)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return p


def _split(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    argv = list(argv)
    if "--" in argv:
        k = argv.index("--")
        return argv[:k], argv[k + 1:]
    return argv, []


def _clips(pattern: str, parser: Parser) -> list[str]:
    clips = sorted(p for p in glob.glob(os.path.expanduser(pattern), recursive=True) if Path(p).is_file())
    if not clips:
        parser.error(f"no file matches {pattern!r}")
    stems = Counter(clip_stem(c) for c in clips)
    clash = sorted(s for s, n in stems.items() if n > 1)
    if clash:
        parser.error(f"clips with the same file name would share outputs: {', '.join(clash[:5])} "
                     "(rename them or run separate batches)")
    return clips


def _clean_temporaries(out: Path) -> None:
    """Remove the temporary files of writes a killed run left unfinished (``atomic_path``)."""
    for tmp in out.rglob(".*.tmp"):
        if tmp.is_file():
            tmp.unlink()


def _store(out: Path, outcome: ClipOutcome, table: StatusTable, task: str) -> None:
    """Write the clip's files (each atomically), its log, then its status row (last)."""
    stem = clip_stem(outcome.clip)
    main_name = f"{stem}.h5"
    for rel, data in outcome.files.items():
        target = out / rel if rel == main_name else out / stem / rel
        with atomic_path(target) as tmp:
            tmp.write_bytes(data)
    with atomic_path(out / "logs" / f"{stem}.log") as tmp:
        tmp.write_text(outcome.log)
    table.append(Row(task, outcome.clip, outcome.status, outcome.reason, outcome.metric, outcome.seconds,
                     main_name if main_name in outcome.files else "",
                     datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")))


def main(argv: Sequence[str] | None = None) -> int:
    own, options = _split(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(own)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    problem = output_dir_problem(args.out)
    if problem:
        parser.error(problem)
    clips = _clips(args.pattern, parser)
    table_path = args.out / "status.csv"
    try:
        table = StatusTable.open(table_path, args.task) if table_path.exists() else None
    except TableError as exc:
        parser.error(str(exc))
    if args.scheduler is not None:
        problem = scheduler_problem(args.scheduler)
        if problem:
            parser.error(problem)
    table = table or StatusTable.open(table_path, args.task)
    _clean_temporaries(args.out)
    finished = table.finished(args.retry_failed)
    todo = [c for c in clips if c not in finished]
    bar = Progress(len(clips), len(clips) - len(todo), enabled=not args.no_progress)
    bar.update()
    try:
        for outcome in outcomes(args.task, todo, options, args.workers, args.scheduler):
            _store(args.out, outcome, table, args.task)
            bar.update(outcome.status)
    except KeyboardInterrupt:
        bar.close()
        done = sum(bar.counts.values())
        print(f"interrupted: {done} of {len(todo)} clips finished and recorded in {table_path}; "
              "rerun the same command to resume", file=sys.stderr)
        return INTERRUPTED
    except WorkerDied as exc:
        bar.close()
        print(f"error: {exc}", file=sys.stderr)
        return FAILED
    except OSError as exc:
        bar.close()
        print(f"error: {args.out}: {exc}", file=sys.stderr)
        return BAD_INPUT
    bar.close()
    from problems.batch.summary import write_summary

    matched = set(clips)
    latest = [r for c, r in table.latest().items() if c in matched]
    pdf, _ = write_summary(args.out / "summary", latest, TASKS[args.task].metric[3], args.task)
    counts = Counter(r.status for r in latest)
    print(f"{len(clips)} clips: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
          + f" ({len(clips) - len(todo)} already in {table_path}); figure {pdf}")
    return 0 if counts.get("solved", 0) == len(clips) else FAILED
