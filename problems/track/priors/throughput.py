"""Particle propagation throughput: all particles at once against a per-particle loop of
the same Function (issue 13 item 7; called by bench/track.py).

Three ratios, each loop timed on ``loop_particles`` particles and scaled to N (the loop's
cost is linear in N):

* ``function``: the walker's RK4 ``substep`` Function evaluated once on N columns
  against N single-column calls of the same Function (same inputs);
* ``stepper``: ``WalkerStepper.advance`` of one frame for the N particles against the
  same advance for one particle at a time (same Functions, events and all);
* ``prior``: ``prior.step`` of the whole set against ``prior.step`` of one-particle sets.

Times are wall-clock seconds (``time.perf_counter``, the fastest of ``frames`` repeats of
the same frame from the same state); rates are particle-frames per second.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Sequence

import numpy as np

from problems.track.priors.compiled import evaluate


def _timed(fn, repeat: int) -> float:
    """Fastest of ``repeat`` runs (s): the least disturbed by other processes."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def propagation_throughput(prior, n: int, frames: int = 3, loop_particles: int = 20, seed: int = 0) -> dict:
    """Throughput of a walker prior (``AnthropomorphicPrior``/``KneedPrior``) for n particles.

    Returns a dict with, per level (function, stepper, prior), ``<level>_mapped_s`` and
    ``<level>_loop_s`` (s per frame for all n particles; the loop extrapolated from
    ``loop_particles``), ``<level>_ratio`` (loop / mapped) and ``prior_rate_mapped``
    (particle-frames/s), plus ``n``, ``frames``, ``loop_particles``.
    """
    rng = np.random.default_rng(seed)
    state = prior.initial(n, rng, speed_sd=0.3, step_sd=0.05, phase=0.3)
    stepper = prior.stepper
    m = min(loop_particles, n)
    if prior.fixed_controls is not None:
        p = np.tile(prior.fixed_controls, (n, 1))
    else:
        p = stepper_controls(prior, state, rng)
    w = np.zeros((n, stepper.n_w))
    h = np.full(n, 1.0 / (stepper.fps * stepper.substeps))
    f = stepper.functions["substep"]
    args = (state.x, p, state.active, w, h)
    evaluate(f, *args, maps=stepper._maps)
    out = {"n": n, "frames": frames, "loop_particles": m}
    out["function_mapped_s"] = _timed(lambda: evaluate(f, *args, maps=stepper._maps), frames) * stepper.substeps
    out["function_loop_s"] = _timed(lambda: [evaluate(f, *(a[i:i + 1] for a in args)) for i in range(m)],
                                    frames) * stepper.substeps * n / m
    out["stepper_mapped_s"] = _timed(lambda: stepper.advance(state.x, p, state.active, w), frames)
    out["stepper_loop_s"] = _timed(lambda: [stepper.advance(state.x[i:i + 1], p[i:i + 1], state.active[i:i + 1],
                                                            w[i:i + 1]) for i in range(m)], frames) * n / m
    out["prior_mapped_s"] = _timed(lambda: prior.step(state, rng), frames)
    singles = [state.take([i]) for i in range(m)]
    out["prior_loop_s"] = _timed(lambda: [prior.step(s, rng) for s in singles], frames) * n / m
    for level in ("function", "stepper", "prior"):
        out[f"{level}_ratio"] = out[f"{level}_loop_s"] / out[f"{level}_mapped_s"]
    out["prior_rate_mapped"] = n / out["prior_mapped_s"]
    return out


def stepper_controls(prior, state, rng: np.random.Generator) -> np.ndarray:
    """One frame's sampled controls (N, np) of a walker prior's particles."""
    return prior.sample_controls(state, rng)[0]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m problems.track.priors.throughput``: print the ratios as JSON."""
    parser = argparse.ArgumentParser(prog="python -m problems.track.priors.throughput", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prior", choices=("anthropomorphic", "kneed"), default="anthropomorphic",
                        help="walker prior to time")
    parser.add_argument("--particles", type=int, nargs="+", default=[1000, 5000], help="particle counts N")
    parser.add_argument("--frames", type=int, default=3, help="frames timed per measurement (each 1/30 s)")
    parser.add_argument("--loop-particles", type=int, default=20,
                        help="particles stepped one at a time for the loop (its time is scaled to N)")
    args = parser.parse_args(argv)
    if min(args.particles) < 1 or args.frames < 1 or args.loop_particles < 1:
        print("error: --particles, --frames and --loop-particles must be positive", file=sys.stderr)
        return 2
    if args.prior == "anthropomorphic":
        from problems.track.priors.anthropomorphic import AnthropomorphicPrior

        prior = AnthropomorphicPrior(fps=30.0)
    else:
        from problems.track.priors.kneed import KneedPrior

        prior = KneedPrior(fps=30.0)
    out = [propagation_throughput(prior, n, args.frames, args.loop_particles) for n in args.particles]
    print(json.dumps({"prior": args.prior, "results": out}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
