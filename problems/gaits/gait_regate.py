"""Re-judge stored gait files with the current transcription gate:
``python -m problems.gaits.gait_regate FILE.h5 ...``.

A gait file written before the judge gated on the transcription (issue 16 item 1: the
transcription's own first state must re-simulate within ``judge.TRANSCRIPTION_TOL``)
may say "solved" for an optimum whose transcription is off its own stride; the file's
refined orbit (``x0``) re-simulates, but its cost and controls are not those of an exact
optimum. Each file's transcription first state (``x[0]``) is simulated for one stride
with the stored controls on the model the file records (the current simulator,
``ocp.stride.stride``, events located); a "solved" file whose error exceeds the gate is
relabelled "failed" with the judge's reason text, its ``transcription_error`` attribute
set to the error just measured, and ``regated`` saying by what and at which gait code.
Nothing else in the file changes. Files are rewritten atomically (copy beside it,
attributes edited, rename); exit 2 (nothing written) for a missing or unreadable file or
one whose model parameters differ from the model its attributes describe.
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path
from typing import Sequence

import h5py
import numpy as np

from ocp.stride import NoHeelStrike, stride
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail
from problems.gaits.gait_file import read_gait
from problems.gaits.judge import TRANSCRIPTION_TOL
from problems.gaits.request import GaitRequest
from problems.gaits.table_version import gait_code_version

__all__ = ["transcription_error_of", "main"]


def _model_of(path: Path, data: dict):
    """The model the file's attributes describe; ValueError if its stored parameters differ."""
    a = data["attrs"]
    request = GaitRequest(model=str(a["model"]), slope_deg=float(a["slope_deg"]), speed_kmh=float(a["speed_kmh"]),
                          step_length=float(a["step_length_m"]))
    model = request.build_model()
    for name, stored in data["params"].items():
        if not math.isclose(float(getattr(model.params, name)), float(stored), rel_tol=1e-12, abs_tol=1e-15):
            raise ValueError(f"{path}: stored parameter {name}={float(stored)!r} differs from the model's "
                             f"{float(getattr(model.params, name))!r}")
    return model


def transcription_error_of(path: str | Path) -> float:
    """max |S(x[0]) - x[0]| of the file's transcription first state over one simulated
    stride with its controls (inf if no heel strike), in the state's units (rad, rad/s)."""
    path = Path(path)
    data = read_gait(path)
    model = _model_of(path, data)
    x_ocp = np.asarray(data["x"])[0]
    p = model.control_vector({k: float(v) for k, v in data["control"].items()})
    try:
        step = stride(model, x_ocp, p, t_max=3 * float(data["attrs"]["period_s"]) + 1.0)
    except (NoHeelStrike, RuntimeError):
        return math.inf
    return float(np.max(np.abs(step.x_plus - x_ocp)))


def regate(path: Path, version: str) -> tuple[str, str, float]:
    """(status before, status after, transcription error now) of one file, rewritten if relabelled."""
    error = transcription_error_of(path)
    before = str(read_gait(path)["attrs"]["status"])
    if before != "solved" or error <= TRANSCRIPTION_TOL:
        return before, before, error
    reason = f"transcription re-simulates with error {error:.2e} > {TRANSCRIPTION_TOL:.0e}"
    with atomic_path(path) as tmp:
        shutil.copy2(path, tmp)
        with h5py.File(tmp, "r+") as f:
            old = str(f.attrs.get("reason", ""))
            f.attrs["status"] = "failed"
            f.attrs["reason"] = reason if not old else f"{reason}; {old}"
            f.attrs["transcription_error"] = error
            f.attrs["regated"] = (f"relabelled failed by python -m problems.gaits.gait_regate (transcription gate "
                                  f"{TRANSCRIPTION_TOL:.0e}, gait code {version}); was solved with transcription "
                                  "error recorded before the gate existed")
    return before, "failed", error


def parser() -> Parser:
    p = Parser(prog="python -m problems.gaits.gait_regate", description=__doc__.split("\n\n")[1],
               epilog="example: python -m problems.gaits.gait_regate results/gaits/kneed_free/gait_slope_*.h5")
    p.add_argument("files", nargs="+", type=Path, help="gait files (.h5) written by the gait CLIs")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    for path in args.files:
        try:
            _model_of(path, read_gait(path))
        except (OSError, KeyError, ValueError) as exc:
            fail(f"{path}: not a readable gait file ({exc})" if not isinstance(exc, ValueError) else str(exc))
    version = gait_code_version()
    for path in args.files:
        before, after, error = regate(path, version)
        print(f"{path}: {before} -> {after} (transcription re-simulates with error {error:.3g}, gate "
              f"{TRANSCRIPTION_TOL:.0e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
