"""What a prior does with no observations: ``python -m problems.track.priors.drift``.

N particles start on the 5 km/h, 0.7 m gait (heading 0, no initial spread) and are
stepped ``--seconds`` s at ``--fps``. Printed as JSON per prior: the fraction of walkers
fallen, the standard deviation of the heading (rad; the kinematic prior: its torso-up
DOF) and of the pelvis position (m), the median pelvis height (m) of the upright ones,
and the standard deviation of each 3D DOF (rad, ``state.DOF_NAMES``) over the upright ones.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

import numpy as np

from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.priors.state import DOF, DOF_NAMES

PRIORS = ("anthropomorphic", "kneed", "kinematic")


def build(name: str, fps: float) -> object:
    """The prior ``name`` at ``fps`` with its defaults."""
    if name == "anthropomorphic":
        from problems.track.priors.anthropomorphic import AnthropomorphicPrior

        return AnthropomorphicPrior(fps=fps)
    if name == "kneed":
        from problems.track.priors.kneed import KneedPrior

        return KneedPrior(fps=fps)
    from problems.track.priors.kinematic import KinematicPrior

    return KinematicPrior(fps=fps)


def drift(prior, n: int, seconds: float, seed: int = 0) -> dict:
    """Spread of ``n`` unobserved particles after ``seconds`` s (see the module docstring)."""
    rng = np.random.default_rng(seed)
    state = prior.initial(n, rng)
    for _ in range(int(round(seconds * prior.fps))):
        state = prior.step(state, rng)
    pelvis = prior.joints(state)[:, JOINT_NAMES.index("pelvis")]
    fallen = getattr(state, "fallen", np.zeros(n, dtype=bool))
    heading = getattr(state, "heading", state.psi[:, DOF["torso_up"]])
    return {"n": n, "seconds": seconds, "fps": prior.fps, "fallen_fraction": float(fallen.mean()),
            "heading_sd_rad": float(np.std(heading)), "pelvis_xy_sd_m": np.std(pelvis[:, :2], axis=0).tolist(),
            "upright_pelvis_height_median_m": float(np.median(pelvis[~fallen, 2])) if (~fallen).any() else None,
            "dof_sd_rad": dict(zip(DOF_NAMES, np.std(state.psi[~fallen], axis=0).round(4).tolist()))}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m problems.track.priors.drift", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prior", choices=PRIORS, nargs="+", default=list(PRIORS), help="priors to run")
    parser.add_argument("--fps", type=float, nargs="+", default=[30.0], help="frame rates (Hz)")
    parser.add_argument("--seconds", type=float, default=1.0, help="time stepped without observations (s)")
    parser.add_argument("--particles", type=int, default=2000, help="particles N")
    args = parser.parse_args(argv)
    if min(args.fps) <= 0 or args.seconds <= 0 or args.particles < 1:
        print("error: --fps, --seconds and --particles must be positive", file=sys.stderr)
        return 2
    out = {name: [drift(build(name, fps), args.particles, args.seconds) for fps in args.fps] for name in args.prior}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
