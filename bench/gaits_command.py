"""Whole-command wall time of the main gait command, ``python -m problems.cyclic_gaits
--slope 4.3`` (5 km/h, 0.7 m, defaults as a user runs it: knee sequence, table warm start,
plot), as a fresh process each time, median of ``runs``; optionally the same command in
another source tree (e.g. an export of an earlier commit) right after, for a ratio under
the same load. Used by ``python -m bench.gaits --main-command``; on its own,
``python -m bench.gaits_command --out results/bench/gaits_main_command.txt`` times the
command in this tree and writes the runs as plain text (command, commit, load, wall and
CPU seconds per run, exit codes, status line) without touching ``gaits.json``."""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMAND = ("-m", "problems.cyclic_gaits", "--slope", "4.3")


def time_command(tree: Path, runs: int = 3, timeout_s: float = 600.0) -> dict:
    """Wall seconds of ``runs`` runs of the command with ``tree`` as the working directory
    (so ``python -m`` imports that tree's code), each into a fresh output directory; the
    exit codes, the status line the command printed and its per-candidate progress lines
    (stderr: 'knee sequence NAME: status, cost (seconds since start)'); ``cpu_s`` is each
    run's user + system CPU seconds (the command and the processes it waited for)."""
    walls, cpus, codes, lasts, progress = [], [], [], [], []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as out:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            done = subprocess.run([sys.executable, *COMMAND, "--out", str(Path(out) / "gait")], cwd=tree,
                                  capture_output=True, text=True, timeout=timeout_s,
                                  env={**os.environ, "PYTHONPATH": str(tree)})
            walls.append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        codes.append(done.returncode)
        lines = [line for line in done.stdout.splitlines() if line.strip()]
        lasts.append(next((line for line in lines if line.startswith("status")), lines[-1] if lines else ""))
        progress.append([line.strip() for line in done.stderr.splitlines() if line.strip().startswith("knee sequence")])
    return dict(tree=str(tree), command="python " + " ".join(COMMAND), runs=runs, wall_s=walls,
                median_s=statistics.median(walls), cpu_s=cpus, exit_codes=codes, status_lines=lasts, candidates=progress,
                loadavg=os.getloadavg())


def command_markdown(result: dict) -> list[str]:
    """The timings as a markdown table."""
    lines = ["", "## Main command, whole-command wall time (issue 16 item 3)", "",
             f"`{result['after']['command']}`, each run a fresh process, median of {result['after']['runs']} "
             "(`python -m bench.gaits --main-command`); the before tree, if given, was timed right after in the same "
             "job.", "", "| code | wall s per run | median s | exit codes | load average after | result |",
             "|---|---|---|---|---|---|"]
    for label in ("before", "after"):
        r = result.get(label)
        if r:
            lines.append(f"| {label} ({r['tree']}) | {', '.join(f'{w:.1f}' for w in r['wall_s'])} | "
                         f"{r['median_s']:.1f} | {r['exit_codes']} | {r['loadavg'][0]:.1f} | {r['status_lines'][-1][:90]} |")
    return lines


def text_report(result: dict, commit: str, dirty: list[str]) -> str:
    """The runs of ``time_command`` as the plain text of ``results/bench/gaits_main_command.txt``."""
    lines = [f"command: {result['command']}  (each run a fresh process, --out a fresh temporary directory)",
             f"measured by: python -m bench.gaits_command --runs {result['runs']} --out OUT",
             f"commit: {commit}" + (f" (uncommitted changes in the code: {', '.join(dirty)})" if dirty
                                       else " (no uncommitted change in problems/, ocp/, dynamics/)"),
             f"measured at: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores, "
             f"load average after the runs {result['loadavg'][0]:.2f} / {result['loadavg'][1]:.2f} / "
             f"{result['loadavg'][2]:.2f} (1/5/15 min)",
             "run  wall_s  cpu_s  exit  status"]
    for k, (wall, cpu, code, status) in enumerate(zip(result["wall_s"], result["cpu_s"], result["exit_codes"],
                                                       result["status_lines"]), start=1):
        lines.append(f"{k:>3}  {wall:6.2f}  {cpu:5.2f}  {code:>4}  {status}")
    lines.append(f"median wall: {result['median_s']:.2f} s; median CPU: {statistics.median(result['cpu_s']):.2f} s")
    for k, candidates in enumerate(result["candidates"], start=1):
        lines.extend(f"run {k} {line}" for line in candidates)
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Whole-command wall and CPU time of the main gait command "
                                "(python -m problems.cyclic_gaits --slope 4.3), run in this tree.")
    p.add_argument("--runs", type=int, default=3, help="runs of the command, each a fresh process (default 3)")
    p.add_argument("--out", type=Path, required=True, help="text file to write (atomically)")
    args = p.parse_args(argv)
    if args.runs < 1:
        print("error: --runs must be at least 1", file=sys.stderr)
        return 2
    result = time_command(Path.cwd(), runs=args.runs)

    def git(*cmd: str) -> str:
        return subprocess.run(["git", *cmd], capture_output=True, text=True).stdout.strip()

    text = text_report(result, git("rev-parse", "--short", "HEAD"),
                       [line[3:] for line in git("status", "--short", "--untracked-files=no", "--",
                                                     "problems", "ocp", "dynamics").splitlines()])
    tmp = args.out.with_name(f".{args.out.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, args.out)
    print(text, end="")
    return 0 if all(code == 0 for code in result["exit_codes"]) else 1


if __name__ == "__main__":
    sys.exit(main())
