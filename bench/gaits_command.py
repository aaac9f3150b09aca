"""Whole-command wall time of the main gait command, ``python -m problems.cyclic_gaits
--slope 4.3`` (5 km/h, 0.7 m, defaults as a user runs it: knee sequence, table warm start,
plot), as a fresh process each time, median of ``runs``; optionally the same command in
another source tree (e.g. an export of an earlier commit) right after, for a ratio under
the same load. Used by ``python -m bench.gaits --main-command``."""

from __future__ import annotations

import os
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
    (stderr: 'knee sequence NAME: status, cost (seconds since start)')."""
    walls, codes, lasts, progress = [], [], [], []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            done = subprocess.run([sys.executable, *COMMAND, "--out", str(Path(out) / "gait")], cwd=tree,
                                  capture_output=True, text=True, timeout=timeout_s,
                                  env={**os.environ, "PYTHONPATH": str(tree)})
            walls.append(time.perf_counter() - start)
        codes.append(done.returncode)
        lines = [line for line in done.stdout.splitlines() if line.strip()]
        lasts.append(next((line for line in lines if line.startswith("status")), lines[-1] if lines else ""))
        progress.append([line.strip() for line in done.stderr.splitlines() if line.strip().startswith("knee sequence")])
    return dict(tree=str(tree), command="python " + " ".join(COMMAND), runs=runs, wall_s=walls,
                median_s=statistics.median(walls), exit_codes=codes, status_lines=lasts, candidates=progress,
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
