"""Ranking margins and speed of the two likelihoods on a synthetic render (the numbers of
the README's "Cameras, renders and likelihoods"): ``python -m problems.track.likelihood_check``.

Scene: ``tests/data/deepmimic_walk.h5`` seen by :func:`problems.track.render.default_camera`
(640 x 480, the person about 130 px tall); background model from every 30th frame, part
mixtures from the true pose of the first evaluated frame. Margins: log-likelihood of the
true pose minus the best of the poses translated by ``radius`` in 8 directions parallel to
the image plane. Speed: one call with N particles (the truth plus 5 cm translations and
2 cm per-joint noise), median of ``repeats``.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.cli import Parser
from problems.mocap.motion_file import read_motion
from problems.track.background import BackgroundModel, features
from problems.track.body_shape import BodyShape
from problems.track.flow import GridFlow
from problems.track.likelihood_image import ImageLikelihood, fit_foreground
from problems.track.likelihood_keypoints import KeypointLikelihood
from problems.track.render import default_camera, render_frames, render_keypoints, truth

WALK = Path(__file__).resolve().parents[2] / "tests" / "data" / "deepmimic_walk.h5"


def _timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.track.likelihood_check", description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=1000, help="particles per timed call; default 1000")
    parser.add_argument("--repeats", type=int, default=5, help="timed calls (median); default 5")
    parser.add_argument("--frames", type=int, default=8, help="frames rendered from frame 40; default 8")
    args = parser.parse_args(argv)
    if args.particles < 1 or args.repeats < 1 or args.frames < 2:
        parser.error("need --particles >= 1, --repeats >= 1, --frames >= 2")
    m = read_motion(WALK)
    cam = default_camera(m)
    clip = lambda s: replace(m, positions=m.positions[s], confidence=None, reference_positions=None)  # noqa: E731
    bg = BackgroundModel.fit(list(render_frames(clip(slice(None, None, 30)), cam, np.random.default_rng(1))))
    first = 40
    frames = list(render_frames(clip(slice(first, first + args.frames)), cam, np.random.default_rng(2)))
    X = truth(m)[first:first + args.frames]
    body = BodyShape(m.names, m.subject.height_m)
    image = ImageLikelihood(frames, cam, body, bg, fit_foreground(frames[:1], X[:1], m.names, cam, body, bg))
    kp = render_keypoints(clip(slice(first, first + args.frames)), cam, np.random.default_rng(3))
    keypoints = KeypointLikelihood([(kp, cam)])
    angles = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    for name, lik, flow in (("image, appearance only", image, False), ("image, appearance + flow", image, True),
                            ("keypoints (2 px noise/score, 5 % dropout)", keypoints, False)):
        margins = []
        for k in range(1, args.frames):
            for radius in (0.05, 0.10):
                shifts = np.concatenate([np.zeros((1, 3)), [radius * (np.cos(a) * cam.R[0] + np.sin(a) * cam.R[1])
                                                             for a in angles]])
                ll = lik.log_likelihood(k, X[k][None] + shifts[:, None], m.names,
                                        previous=X[k - 1][None] + shifts[:, None] if flow else None)
                margins.append((radius, ll[0] - ll[1:].max()))
        for radius in (0.05, 0.10):
            v = [d for r, d in margins if r == radius]
            print(f"{name}: margin at {100 * radius:.0f} cm: min {min(v):.2f}, median {np.median(v):.2f} "
                  f"(frames 1..{args.frames - 1}; positive = truth ranked first)")
    rng = np.random.default_rng(0)
    N, k = args.particles, args.frames // 2
    poses = X[k][None] + rng.normal(0, 0.05, (N, 1, 3)) + rng.normal(0, 0.02, (N, len(m.names), 3))
    before = poses - (X[k] - X[k - 1])
    image.log_likelihood(k, poses, m.names, previous=before)  # measurements of frame k cached, as in tracking
    for name, fn in (("image, appearance only", lambda: image.log_likelihood(k, poses, m.names)),
                     ("image, appearance + flow", lambda: image.log_likelihood(k, poses, m.names, previous=before)),
                     ("keypoints", lambda: keypoints.log_likelihood(k, poses, m.names))):
        print(f"{name}: {1e3 * _timed(fn, args.repeats):.1f} ms per call with {N} particles")
    t_meas = _timed(lambda: (features(frames[k]), GridFlow.measure(frames[k], frames[k - 1], image.stride)), args.repeats)
    print(f"image measurements per frame (features + DIS flow, once per frame): {1e3 * t_meas:.1f} ms")
    print(f"(machine load average over the last minute: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
