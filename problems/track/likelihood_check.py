"""Ranking margins and speed of the two likelihoods on a synthetic render (the numbers of
the README's "Cameras, renders and likelihoods"): ``python -m problems.track.likelihood_check``.

Scene: ``tests/data/deepmimic_walk.h5`` seen by :func:`problems.track.render.default_camera`
(640 x 480, the person about 130 px tall); background model from every 30th frame, part
mixtures from the true pose of the first evaluated frame. Margins: log-likelihood of the
true pose minus the best of the poses translated by ``radius`` in 8 directions parallel to
the image plane. Speed: one call with N particles (the truth plus 5 cm translations and
2 cm per-joint noise), median of ``repeats``.

Profiles (``--profiles``): is the optimum of the image likelihood (appearance + flow) at the
truth? The true pose is moved rigidly along the horizontal viewing direction (depth),
across it (lateral), vertically, rotated about the vertical through the pelvis (heading),
scaled about the pelvis's ground point, and each joint alone is moved along the three
axes; per profile the offset of the maximum over a grid, its mean over frames and the
log-likelihood drop at the grid's ends. A maximum away from 0 is a bias of the likelihood;
a small drop is a direction the images hardly determine (monocular depth); "flat": both
drops below 0.5 (a joint no part uses, or one hidden behind the body).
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


def _rotate_z(X: np.ndarray, angle: float, about: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return (X - about) @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T + about


def profiles(lik: ImageLikelihood, cam, X: np.ndarray, names: Sequence[str], steps: int = 9,
             joints: Sequence[str] | None = None) -> list[str]:
    """Lines of the profile report of the module doc, frames 1.. of the truth X (T, J, 3) m
    (z up), the flow term from the same move applied to frame k - 1; per-joint profiles for
    ``joints`` (default all)."""
    pelvis = list(names).index("pelvis")
    frames = range(1, X.shape[0])
    grid = np.linspace(-1.0, 1.0, steps)
    rigid = {"depth (m)": 0.3, "lateral (m)": 0.1, "vertical (m)": 0.1, "heading (deg)": 30.0, "scale (-)": 0.1}
    lines = []

    def moved(kind: str, amount: float, Xk: np.ndarray, view: np.ndarray) -> np.ndarray:
        ground = Xk[pelvis] * [1.0, 1.0, 0.0]
        if kind.startswith("depth"):
            return Xk + amount * view
        if kind.startswith("lateral"):
            return Xk + amount * np.cross([0.0, 0.0, 1.0], view)
        if kind.startswith("vertical"):
            return Xk + [0.0, 0.0, amount]
        if kind.startswith("heading"):
            return _rotate_z(Xk, np.radians(amount), ground)
        return ground + (1.0 + amount) * (Xk - ground)

    def profile(make) -> tuple[float, float, float]:
        best, drops = [], []
        for k in frames:
            view = X[k, pelvis] - cam.center
            view[2] = 0.0
            view /= np.linalg.norm(view)
            ll = lik.log_likelihood(k, np.stack([make(a, X[k], view) for a in grid]), names,
                                    previous=np.stack([make(a, X[k - 1], view) for a in grid]))
            best.append(grid[np.argmax(ll)])
            drops.append((ll[steps // 2] - ll[0], ll[steps // 2] - ll[-1]))
        d = np.mean(drops, axis=0)
        return float(np.mean(best)), float(d[0]), float(d[1])

    for kind, scale in rigid.items():
        b, lo, hi = profile(lambda a, Xk, view: moved(kind, a * scale, Xk, view))
        lines.append(f"profile {kind}: maximum at {b * scale:+.3f} on average (grid +-{scale:g}, "
                     f"{steps} steps); drop at -/+{scale:g}: {lo:.1f} / {hi:.1f}")
    for j, name in enumerate(names):
        if joints is not None and name not in joints:
            continue
        parts = []
        for axis, unit in (("depth", None), ("lateral", None), ("up", np.array([0.0, 0.0, 1.0]))):
            def one(a, Xk, view, j=j, axis=axis, unit=unit):
                u = unit if unit is not None else (view if axis == "depth" else np.cross([0.0, 0.0, 1.0], view))
                out = Xk.copy()
                out[j] += 0.1 * a * u
                return out
            b, lo, hi = profile(one)
            parts.append(f"{axis} flat (drops {lo:.1f}/{hi:.1f})" if max(abs(lo), abs(hi)) < 0.5 else
                         f"{axis} {100 * 0.1 * b:+.0f} cm (drops {lo:.1f}/{hi:.1f})")
        lines.append(f"profile joint {name}: maximum at " + ", ".join(parts) + " (grid +-10 cm)")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.track.likelihood_check", description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=1000, help="particles per timed call; default 1000")
    parser.add_argument("--repeats", type=int, default=5, help="timed calls (median); default 5")
    parser.add_argument("--frames", type=int, default=8, help="frames rendered from frame 40; default 8")
    parser.add_argument("--profiles", action="store_true",
                        help="also print the likelihood profiles around the true pose (module doc)")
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
    if args.profiles:
        for line in profiles(image, cam, X, m.names):
            print(line)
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
