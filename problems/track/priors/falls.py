"""How fast unobserved walker particles fall: ``python -m problems.track.priors.falls``.

N particles start on the table gait nearest 5 km/h, 0.7 m (unit walker; speed sd 0.5
km/h, step sd 0.05 m across particles, heading 0) and are stepped ``--seconds`` s at
``--fps`` with no observation. A particle falls when its hip drops below half the leg
length (or its state is not finite); the prior then freezes it. Reported per case: the
fallen fraction after each whole second, the loss in the first second (%), the first
whole second by which half had fallen, ``loss_percent_per_s`` = 100 x fallen fraction
at the end / seconds, and ``hazard_percent_per_s`` = 100 (1 - S^(1/T)), S the surviving
fraction after T s (the per-second loss of the survivors, constant-hazard reading).

Cases (``CASES``): each walker (AW, KW) with each control law ("thesis": the committed
(3.15)-(3.16) / 4.1.4 priors; "feedback": ``stride_feedback``), noise-free and with the
tracking noise. Noise-free means no control noise: the thesis laws with the gait's own
controls on every frame (``fixed_controls``, the deterministic walker; all particles on
that one gait, no spread, as the committed reproduction test), the feedback laws
without any control noise (AW: sigma_kappa = 0, the impulse at its mean, no gait walk).
The KW starts every particle on its one committed gait (``initial`` ignores the speed
and step spread for the walker state). "Tracking noise" is each
prior's default noise as ``pipeline.make_prior`` builds it, with the tracker's heading
row; the 3D DOFs' Table 3.1 noise is always on (it does not move the walker).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Sequence

import numpy as np

CASES = ("aw-thesis-free", "aw-thesis-noise", "aw-feedback-free", "aw-feedback-noise",
         "kw-thesis-free", "kw-thesis-noise", "kw-feedback-free", "kw-feedback-noise")
TRACKING_HEADING_ROW = (0.75, 0.0, 0.0, 30.0)
"""The tracker's heading row of Table 3.1 (``tracking_calibration.TRACKING_HEADING_ROW``, repeated here:
priors do not import the pipeline)."""


def build(case: str, fps: float = 30.0, height_m: float | None = None, aw_sigma2_kappa: float | None = None):
    """The prior of ``case`` (one of ``CASES``); ``aw_sigma2_kappa`` replaces the AW
    feedback law's per-frame stiffness variance (noisy case)."""
    from problems.track.priors.dofs3d import DofParams
    from problems.track.priors.stride_feedback import GaitWalk

    walker, control, noise = case.split("-")
    rows = {"torso_up": DofParams(*TRACKING_HEADING_ROW)}
    if walker == "aw":
        from problems.track.priors.anthropomorphic import AnthropomorphicPrior, StiffnessPrior

        cls = AnthropomorphicPrior
        quiet = {"stiffness": StiffnessPrior(sigma2_kappa=0.0, iota_variance=0.0), "gait_walk": GaitWalk(0.0, 0.0)}
    else:
        from problems.track.priors.kneed import KneedFeedbackNoise, KneedPrior

        cls, quiet = KneedPrior, {"noise": KneedFeedbackNoise(0.0, 0.0, 0.0)}
    prior = cls(fps=fps, height_m=height_m, dof_rows=rows, control=control)
    if noise == "noise" and walker == "aw" and control == "feedback" and aw_sigma2_kappa is not None:
        return cls(fps=fps, height_m=height_m, dof_rows=rows, control=control,
                   stiffness=StiffnessPrior(sigma2_kappa=aw_sigma2_kappa))
    if noise == "noise":
        return prior
    if control == "thesis":
        return cls(fps=fps, height_m=height_m, dof_rows=rows, control=control,
                   fixed_controls=prior.reference_gait(5.0, 0.7)[1])
    return cls(fps=fps, height_m=height_m, dof_rows=rows, control=control, **quiet)


def fall_rate(prior, n: int, seconds: float, seed: int = 0, spread: bool = True) -> dict:
    """Fallen fractions of ``n`` unobserved particles of ``prior`` (module docstring);
    ``spread`` False starts every particle on the one 5 km/h, 0.7 m gait."""
    rng = np.random.default_rng(seed)
    state = prior.initial(n, rng, speed_sd=0.5 * spread, step_sd=0.05 * spread)
    per_second = []
    frames = int(round(seconds * prior.fps))
    for f in range(frames):
        state = prior.step(state, rng)
        if (f + 1) % int(round(prior.fps)) == 0 or f + 1 == frames:
            per_second.append(float(state.fallen.mean()))
    fallen = per_second[-1]
    half = next((i + 1 for i, f in enumerate(per_second) if f >= 0.5), None)
    return {"n": n, "seconds": seconds, "fps": prior.fps, "seed": seed, "initial_spread": spread,
            "fallen_fraction_per_second": per_second, "fallen": int(round(fallen * n)),
            "first_second_loss_percent": 100.0 * per_second[0], "half_fallen_by_s": half,
            "loss_percent_per_s": 100.0 * fallen / seconds,
            "hazard_percent_per_s": 100.0 * (1.0 - (1.0 - fallen) ** (1.0 / seconds)) if fallen < 1 else 100.0}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m problems.track.priors.falls", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--case", choices=CASES, nargs="+", default=list(CASES), help="cases to run")
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate (Hz)")
    parser.add_argument("--seconds", type=float, default=10.0, help="time stepped without observations (s)")
    parser.add_argument("--particles", type=int, default=1000, help="particles N")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--aw-sigma2-kappa", type=float, default=None,
                        help="per-frame stiffness variance of the AW feedback law's noisy case "
                             "((N m/rad/kg)^2, unit walker; default the prior's 0.05; the thesis's is 1.0)")
    args = parser.parse_args(argv)
    if not (args.fps > 0 and math.isfinite(args.fps)) or not args.seconds > 0 or args.particles < 1:
        print("error: --fps, --seconds and --particles must be positive", file=sys.stderr)
        return 2
    if args.aw_sigma2_kappa is not None and not (args.aw_sigma2_kappa >= 0 and math.isfinite(args.aw_sigma2_kappa)):
        print("error: --aw-sigma2-kappa must be a finite number >= 0", file=sys.stderr)
        return 2
    out = {}
    for case in args.case:
        out[case] = fall_rate(build(case, args.fps, aw_sigma2_kappa=args.aw_sigma2_kappa), args.particles, args.seconds, args.seed,
                              spread=case.split("-")[1:] != ["thesis", "free"])
        print(f"{case}: {out[case]['fallen']} of {args.particles} fell in {args.seconds:g} s "
              f"({out[case]['loss_percent_per_s']:.2f} %/s)", file=sys.stderr, flush=True)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
