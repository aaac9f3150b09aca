"""Which code computed a gait-table row (issue 16 item 7): the git commit of the gait
code, recorded in every row next to the point policy (``table_points.POINT_POLICY``), so
that resuming a table with other gait code or another policy is refused by the store
(``ocp.sweep_store.SettingsMismatch``) instead of mixing two code versions in one table."""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

GAIT_CODE_PATHS = ("ocp", "dynamics", "problems/gaits", "problems/common")
"""What computes a point (NLP, simulator and judge, walker models, table policy): a commit
that changes none of these leaves the table's code version unchanged."""


def _git(root: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(root), *args], check=True, capture_output=True,
                          text=True, timeout=30).stdout


def gait_code_version(root: Path | None = None) -> str:
    """The last commit that changed ``GAIT_CODE_PATHS`` in the checkout at ``root``
    (default: the one this package is imported from), 12 hex digits; with uncommitted
    changes to those paths '+dirty.' and 8 hex digits of their diff's SHA-1 (another edit
    is another version); 'unknown' outside a git checkout or without git."""
    root = Path(__file__).resolve().parents[2] if root is None else Path(root)
    try:
        if Path(_git(root, "rev-parse", "--show-toplevel").strip()).resolve() != root.resolve():
            return "unknown"
        commit = _git(root, "log", "-1", "--format=%H", "--", *GAIT_CODE_PATHS).strip()[:12]
        diff = _git(root, "diff", "HEAD", "--", *GAIT_CODE_PATHS)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if not commit:
        return "unknown"
    if diff:
        return f"{commit}+dirty.{hashlib.sha1(diff.encode()).hexdigest()[:8]}"
    return commit
