"""The batch's summary figure ``DIR/summary.pdf`` + ``.png`` (300 dpi): per clip, the task's
headline number (left) and the wall time (right), coloured by status, from the latest row
of every clip in the status table."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

from problems.batch.table import Row
from problems.common.figures import save_figure, subplots

COLOURS = {"solved": "tab:green", "failed": "tab:orange", "refused": "tab:grey", "error": "tab:red"}


def write_summary(path: str | Path, rows: Sequence[Row], metric_label: str, task: str) -> tuple[Path, Path]:
    """Draw the summary of ``rows`` (one per clip) into ``path`` (.pdf and .png)."""
    rows = sorted(rows, key=lambda r: r.clip)
    names = [Path(r.clip).stem for r in rows]
    height = max(2.5, 0.28 * len(rows) + 1.2)
    fig, (left, right) = subplots(1, 2, figsize=(9, height), sharey=True, constrained_layout=True)
    y = range(len(rows))
    colours = [COLOURS.get(r.status, "tab:purple") for r in rows]
    left.barh(y, [r.metric if math.isfinite(r.metric) else 0.0 for r in rows], color=colours)
    for k, r in enumerate(rows):
        if not math.isfinite(r.metric):
            left.text(0, k, f" {r.status}", va="center", fontsize=7)
    right.barh(y, [r.seconds if math.isfinite(r.seconds) else 0.0 for r in rows], color=colours)
    left.set_yticks(list(y), names, fontsize=7)
    left.invert_yaxis()
    left.set_xlabel(metric_label)
    right.set_xlabel("wall time per clip (s)")
    counts = {s: sum(r.status == s for r in rows) for s in COLOURS}
    fig.suptitle(f"{task} batch: " + ", ".join(f"{v} {k}" for k, v in counts.items() if v), fontsize=10)
    handles = [left.bar(0, 0, color=c, label=s) for s, c in COLOURS.items() if counts[s]]
    right.legend(handles=handles, fontsize=7, loc="lower right")
    return save_figure(fig, path)
