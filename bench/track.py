"""``python -m bench.track``: the tracker's speed (issue 13 item 7), written to
``results/bench/track.json`` and as a table in ``results/bench/track.md``.

1. Particle propagation throughput of the mapped prior against a per-particle loop of the
   same Function, same run (``problems.track.priors.throughput.propagation_throughput``:
   the RK4 substep Function, the walker stepper, and the whole prior step), for the
   Anthropomorphic Walker prior (its default control law, recorded under "prior") at
   1000 and 5000 particles; target loop / mapped >= 50.
2. Frames per second of the whole tracker split into prior (propagation, incl. the 3D DOFs
   and joints), likelihood and resampling, at 1000 and 5000 particles, on the shared walk
   rendered as keypoints (``KEYPOINT_FRAMES`` frames) and as video (``VIDEO_FRAMES``),
   systematic resampling at N_eff < 0.1 N, look-ahead tau = 3, gamma = 0.9 with the
   "current" trigger; the look-ahead's share of prior + likelihood is reported separately.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import output_problem

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "track.json"
KEYPOINT_FRAMES = 30
VIDEO_FRAMES = 8
PARTICLES = (1000, 5000)


def _write(path: Path, data: dict) -> None:
    """The JSON and, next to it, its Markdown page (same name, .md), both atomically."""
    data["load"] = f"{os.getloadavg()[0]:.1f} (1 min) at the last write"
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1, default=float))
    with atomic_path(path.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(data))


def markdown(data: dict) -> str:
    """The JSON of :func:`main` as a Markdown page (every number from ``data``)."""
    lines = [f"# Tracker benchmark (`{data['command']}`)", "",
             f"Every number from `results/bench/track.json` ({data['date_utc']} UTC, {data['machine']['cpu_count']} "
             f"cores, shared; {data['prior']['timing']}; load average {data.get('load', '?')}). Prior: "
             f"{data['prior']['name']}, control {data['prior']['control']!r}, sigma2_kappa "
             f"{data['prior']['sigma2_kappa']:g}.", "",
             "## Particle propagation: mapped Function against a per-particle loop (target >= 50x)", "",
             "| particles | prior step mapped s | loop s | prior ratio | stepper ratio | RK4 Function ratio | pass |",
             "|---|---|---|---|---|---|---|"]
    for r in data["throughput"]:
        lines.append(f"| {r['n']} | {r['prior_mapped_s']:.4f} | {r['prior_loop_s']:.3f} | {r['prior_ratio']:.0f}x | "
                     f"{r['stepper_ratio']:.0f}x | {r['function_ratio']:.0f}x | {'yes' if r['pass'] else 'NO'} |")
    lines += ["", "The loop time is extrapolated from 20 particles stepped one at a time through the same Function.",
              "", "## Tracker frames per second, split (bootstrap filter, systematic resampling at N_eff < 0.1 N, "
              "look-ahead tau 3)", "",
              "| likelihood | particles | frames | frames/s | prior s/frame | likelihood s/frame | "
              "resampling s/frame | of which look-ahead s/frame |", "|---|---|---|---|---|---|---|---|"]
    for r in data["tracker"]:
        s = r["seconds_per_frame"]
        lines.append(f"| {r['likelihood_kind']} | {r['particles']} | {r['frames']} | {r['frames_per_second']:.2f} | "
                     f"{s['prior']:.3f} | {s['likelihood']:.3f} | {s['resampling']:.4f} | {s['lookahead']:.3f} |")
    return "\n".join(lines) + "\n"


def tracker_split(kind: str, n: int, frames: int, seed: int = 0) -> dict:
    """Seconds per frame in prior, likelihood, resampling (and look-ahead) for N particles."""
    from problems.track.synthetic_clips import make_clip, observations
    from problems.track.initialise import Spread, best_phase, initial_sampler, start_pose, walking_line
    from problems.track.inputs import with_part_models
    from problems.track.pipeline import make_prior, track
    from problems.track.priors.body_pose import JOINT_NAMES
    from problems.track.resampling import resampler
    from problems.track.smc import LookAhead, SMCConfig

    clip = make_clip("walk")
    obs = observations(clip, kind, JOINT_NAMES, seed)
    prior, extra = make_prior("anthropomorphic", obs.fps, clip.motion.subject.height_m, likelihood=kind)
    rng = np.random.default_rng(seed)
    guess = best_phase(prior, obs.likelihood, walking_line(obs.ground, obs.fps), rng, extra=extra)
    obs = with_part_models(obs, start_pose(prior, guess, rng, extra), prior.joint_names, clip.motion.subject.height_m)
    config = SMCConfig(n_particles=n, ess_fraction=0.1, scheme=resampler("systematic"),
                       lookahead=LookAhead(3, 0.9, "current"))
    result = track(prior, obs.likelihood, initial_sampler(prior, guess, Spread(), extra), config, rng,
                   "anthropomorphic", n_frames=frames)
    t = result.smc.timings
    per = {k: t[k] / frames for k in ("prior", "likelihood", "resampling", "lookahead")}
    return {"likelihood_kind": kind, "particles": n, "frames": frames, "seconds_total": result.seconds,
            "frames_per_second": frames / result.seconds, "seconds_per_frame": per,
            "simulated_frames_per_frame": t["simulated_frames"] / frames,
            "resampled_fraction": float(result.smc.resampled.mean()),
            "frames_per_second_without_lookahead_estimate":
                frames / max(result.seconds - t["lookahead"], 1e-9)}


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.track", description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(OUT), help="output JSON (default results/bench/track.json); the Markdown table goes next to it (.md)")
    p.add_argument("--no-video", action="store_true", help="skip the image-likelihood timings")
    args = p.parse_args(argv)
    if problem := output_problem(args.out):
        p.error(problem)
    from problems.track.priors.anthropomorphic import AnthropomorphicPrior
    from problems.track.priors.throughput import propagation_throughput

    data: dict = {"command": "python -m bench.track" + ("" if argv is None else " " + " ".join(argv)),
                  "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                              "processor": platform.processor() or platform.machine()},
                  "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
                  "throughput": [], "tracker": []}
    prior = AnthropomorphicPrior(fps=30.0)
    data["prior"] = {"name": "anthropomorphic", "control": prior.control, "sigma2_kappa": prior.stiffness.sigma2_kappa,
                     "timing": "fastest of 3 repeats per measurement, run in one /work/coord slot job"}
    for n in PARTICLES:
        r = propagation_throughput(prior, n, frames=3, loop_particles=20, seed=0)
        r["target_ratio"] = 50.0
        r["pass"] = bool(r["prior_ratio"] >= 50.0)
        data["throughput"].append(r)
        print(f"throughput N={n}: prior loop/mapped {r['prior_ratio']:.0f}x, function {r['function_ratio']:.0f}x, "
              f"stepper {r['stepper_ratio']:.0f}x; {r['prior_rate_mapped']:.0f} particle-frames/s", flush=True)
        _write(Path(args.out), data)
    for kind in ("keypoints",) + (() if args.no_video else ("video",)):
        for n in PARTICLES:
            r = tracker_split(kind, n, KEYPOINT_FRAMES if kind == "keypoints" else VIDEO_FRAMES)
            data["tracker"].append(r)
            s = r["seconds_per_frame"]
            print(f"tracker {kind} N={n}: {r['frames_per_second']:.2f} frames/s; per frame prior {s['prior']:.3f} s, "
                  f"likelihood {s['likelihood']:.3f} s, resampling {s['resampling']:.4f} s "
                  f"(look-ahead {s['lookahead']:.3f} s)", flush=True)
            _write(Path(args.out), data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
