"""How closely a noise-free particle of the priors' stepper reproduces the committed cyclic
gaits: ``python -m problems.track.priors.reproduce [--substeps 8 16 32 64]``.

Reference: ``ocp.simulate.simulate`` (adaptive DOP853, rtol = atol = 1e-11, events located
by dense-output root finding) from the same periodic state with the same controls. The
particle is stepped at 30 fps with ``substeps`` RK4 steps per frame. Reported per walker
and substeps: the largest heel-strike time error (s) and the largest state error at the
frame after each strike (rad, rad/s), over ``steps`` steps (AW: 5 km/h, 0.7 m gait of the
table; KW: results/gaits/kneed_free/gait_slope_+0.0.h5, whose Floquet multiplier of 210 makes
any error grow 210-fold per step, so one step).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

import h5py
import numpy as np

from dynamics.walkers import AnthropomorphicWalker, KneedWalker
from ocp.simulate import simulate
from problems.track.priors.tables import KW_GAIT_DIRECTORY, RESULTS, aw_fixed_point, read_table
from problems.track.priors.walker_step import WalkerStepper

FPS = 30.0


def aw_gait() -> tuple[AnthropomorphicWalker, np.ndarray, np.ndarray]:
    """(walker, x0, controls) of the committed AW gait at 5 km/h, 0.7 m."""
    walker, table = AnthropomorphicWalker(), read_table("anthropomorphic")
    row = int(table.nearest(5.0, 0.7, 0.0)[0, 0])
    controls = table.kappa_iota(row)
    return walker, aw_fixed_point(walker, table.step_length[row], table.pre_impact[row], controls), controls


def kw_gait() -> tuple[KneedWalker, np.ndarray, np.ndarray]:
    """(walker, x0, controls) of the committed level KW gait file."""
    walker = KneedWalker()
    with h5py.File(RESULTS / KW_GAIT_DIRECTORY / "gait_slope_+0.0.h5", "r") as f:
        x0, control = f["x0"][()], {k: float(v) for k, v in f["control"].attrs.items()}
    return walker, x0, walker.control_vector(control)


def reproduction_error(walker, x0: np.ndarray, p: np.ndarray, substeps: int, steps: int,
                       compile_c: bool = True) -> dict:
    """Errors of one noise-free particle against the adaptive reference over ``steps`` steps."""
    stepper = WalkerStepper(walker, FPS, substeps=substeps, compile_c=compile_c)
    nw = np.zeros((1, 0))
    x, active = stepper.settle(x0[None], p[None], np.zeros((1, stepper.n_limits)), nw)
    t, strikes, after = 0.0, [], []
    while len(strikes) < steps and t < 5.0 * steps:
        r = stepper.advance(x, p[None], active, nw)
        x, active = r.x, r.active
        if r.strikes[0]:
            strikes.append(t + r.strike_time[0])
        t += 1.0 / FPS
        if r.strikes[0]:
            after.append((t, x[0].copy()))
    reference = simulate(walker, x0, p, t, max_impacts=steps + 1)
    ref_times = np.array([e.time for e in reference.heel_strikes[:steps]])
    errors = []
    for t_frame, x_frame in after:
        ref = simulate(walker, x0, p, t_frame, max_impacts=steps + 1)
        errors.append(float(np.max(np.abs(ref.states[-1] - x_frame))))
    if len(strikes) != steps or len(ref_times) != steps:
        raise RuntimeError(f"expected {steps} heel strikes, particle {len(strikes)}, reference {len(ref_times)}")
    return {"substeps": substeps, "steps": steps, "strike_time_error_s": float(np.max(np.abs(np.array(strikes) - ref_times))),
            "state_error": float(max(errors))}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m problems.track.priors.reproduce", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--substeps", type=int, nargs="+", default=[8, 16, 32, 64],
                        help="RK4 steps per 1/30 s frame to try (positive integers)")
    parser.add_argument("--aw-steps", type=int, default=2, help="AW steps (heel strikes) compared")
    args = parser.parse_args(argv)
    if min(args.substeps) < 1 or args.aw_steps < 1:
        print("error: --substeps and --aw-steps must be positive", file=sys.stderr)
        return 2
    out = {"anthropomorphic": [reproduction_error(*aw_gait(), s, args.aw_steps) for s in args.substeps],
           "kneed": [reproduction_error(*kw_gait(), s, 1) for s in args.substeps]}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
