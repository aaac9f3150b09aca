"""The README's cyclic-gaits override example (point feet, trapezoidal) runs as written.

The example is read from README.md itself, so the line a user copies is the one tested:
it must solve (exit 0) with the transcription's exact orbit within the 1e-4 gate; and, as
the comment above it says, the same problem on 80 intervals fails that gate, because the
second-order method's discretisation error (about 1.2e-4 there, scaling as h^2) exceeds it.
About 1.5 s in all (two 4-state NLPs, 0.03 s solves).
"""
from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np

from problems.gaits import cyclic as cyclic_gaits
from problems.gaits.gait_file import read_gait

README = Path(__file__).resolve().parents[2] / "README.md"
EXAMPLE_PREFIX = "python -m problems.cyclic_gaits --model anthropomorphic --param foot_radius=0"


def readme_example_args() -> list[str]:
    """The arguments of the README's override example (the one line starting with the prefix)."""
    lines = [line.strip() for line in README.read_text().splitlines() if line.strip().startswith(EXAMPLE_PREFIX)]
    assert len(lines) == 1, lines
    return shlex.split(lines[0])[3:]


def test_readme_override_example_solves_and_80_intervals_fail_the_gate(tmp_path):
    args = readme_example_args()
    assert "--out" not in args
    code = cyclic_gaits.main([*args, "--out", str(tmp_path / "example"), "--no-plot"])
    gait = read_gait(tmp_path / "example" / "gait.h5")
    assert code == 0 and gait["attrs"]["status"] == "solved"
    assert gait["params"]["foot_radius"] == 0.0
    exact_orbit = np.max(np.abs(gait["x0"] - gait["x"][0]))
    assert exact_orbit <= 1e-4 and gait["attrs"]["resim_error"] <= 1e-4

    nodes = args.index("--nodes") + 1
    coarse = [*args[:nodes], "80", *args[nodes + 1:]]
    code = cyclic_gaits.main([*coarse, "--out", str(tmp_path / "n80"), "--no-plot"])
    gait80 = read_gait(tmp_path / "n80" / "gait.h5")
    assert code == 1 and gait80["attrs"]["status"] == "failed"
    assert "exact orbit" in gait80["attrs"]["reason"]
    # second order: the exact orbit's distance shrinks about as h^2 from 80 to the example's intervals
    ratio = np.max(np.abs(gait80["x0"] - gait80["x"][0])) / exact_orbit
    assert 0.7 * (int(args[nodes]) / 80) ** 2 <= ratio <= 1.3 * (int(args[nodes]) / 80) ** 2
