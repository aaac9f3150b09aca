"""The bouncing-ball study of thesis 5.2 and its CLI: for each plane (tilted 10 degrees,
level) and surface (hard, soft), simulate, sample, estimate (:mod:`problems.contact.bouncing_ball`)
and decompose the forces.

``python -m problems.bouncing_ball --out DIR`` prints true vs estimated parameters per plane
and surface, and writes ``DIR/bouncing_ball.json`` and one figure per plane,
``DIR/bouncing_ball_<plane>.png`` and ``.pdf`` (height over time and the force decomposition
for both surfaces).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from dynamics.contact import THESIS, ContactLaw
from ocp.differences import ALIGNMENTS
from problems.common.atomic import atomic_path
from problems.common.cli import FAILED, Parser, fail
from problems.common.figures import save_figure, subplots
from problems.contact.bouncing_ball import (HARD, SCENES, SOFT, TILTED, Decomposition, Estimate, Scene, Surface,
                                            decompose, estimate, sample, simulate)


@dataclass(frozen=True)
class SurfaceResult:
    surface: Surface
    t: np.ndarray
    centres: np.ndarray
    heights: np.ndarray        # lowest point above the true plane, m
    estimate: Estimate
    decomposition: Decomposition


@dataclass(frozen=True)
class Study:
    name: str
    scene: Scene
    fps: float
    results: tuple[SurfaceResult, ...]


def build(scene: Scene = TILTED, surfaces: Sequence[Surface] = (HARD, SOFT), fps: float = 200.0, *,
          name: str = "tilted", estimate_plane: bool = False, alignment: str = "centred",
          law: ContactLaw = THESIS) -> Study:
    """Simulate, sample at ``fps`` and estimate for each surface (pure: no files).

    200 Hz by default: the fastest change in the contact force is the ball's passage
    through the distance sigmoid's band (h(-60 d) from 0.88 to 0.12 over 3.3 cm), which at
    the impact speed from a 10 cm drop (1.4 m/s) takes ~24 ms, about 5 frames at 200 Hz;
    contact itself lasts 0.2-0.4 s. The centred second difference's error is then ~0.2 %
    in dN (1 % at 100 Hz).
    """
    results = []
    for surface in surfaces:
        trajectory = simulate(scene, surface, law)
        t, centres = sample(trajectory, fps)
        est = estimate(centres, fps, scene, estimate_plane=estimate_plane, alignment=alignment, law=law)
        heights = centres @ scene.plane.n - scene.plane.offset - scene.radius_m
        results.append(SurfaceResult(surface, t, centres, heights, est, decompose(centres, fps, scene, est, law)))
    return Study(name, scene, fps, tuple(results))


def summary(study: Study) -> dict:
    """JSON-ready numbers of a study."""
    rows = []
    for r in study.results:
        e = r.estimate
        true_n = study.scene.plane.n
        angle = math.degrees(math.acos(min(1.0, float(e.plane.n @ true_n))))
        rows.append({
            "surface": r.surface.name,
            "true": {"kN": r.surface.kN, "dN": r.surface.dN, "dT": r.surface.dT},
            "estimated": {"kN": e.kN, "dN": e.dN, "dT": e.dT},
            "relative_error": {k: getattr(e, k) / getattr(r.surface, k) - 1 for k in ("kN", "dN", "dT")},
            "plane_estimated": e.plane_estimated,
            "plane_angle_error_deg": angle,
            "plane_offset_error_m": e.plane.offset - study.scene.plane.offset,
            "explained": r.decomposition.explained,
            "max_penetration_m": float(-np.min(r.heights)),
            "cost": e.cost, "status": e.status, "iterations": e.iterations,
        })
    return {"plane": study.name, "normal": list(study.scene.plane.normal), "offset": study.scene.plane.offset,
            "fps": study.fps, "alignment": study.results[0].estimate.alignment if study.results else None,
            "surfaces": rows}


def plot(study: Study, path) -> None:
    """Height over time (top) and the force decomposition along the plane normal (bottom),
    one column per surface; PNG (300 dpi) and PDF, written atomically."""
    n = study.scene.plane.n
    fig, axes = subplots(2, len(study.results), figsize=(5.5 * len(study.results), 6.5),
                             sharex=True, squeeze=False)
    for col, r in enumerate(study.results):
        e, dec = r.estimate, r.decomposition
        ax = axes[0, col]
        ax.plot(r.t, 100 * r.heights, color="k")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_title(f"{r.surface.name}: kN {r.surface.kN:g} -> {e.kN:.2f}, dN {r.surface.dN:g} -> {e.dN:.2f}")
        ax.set_ylabel("lowest point above plane (cm)")
        ax = axes[1, col]
        ax.plot(dec.t, dec.net @ n, color="k", lw=1.0, label="net m a")
        ax.plot(dec.t, dec.gravity @ n, color="tab:green", label="gravity")
        ax.plot(dec.t, dec.measured_contact @ n, color="tab:blue", label="contact (m a - m g)")
        ax.plot(dec.t, dec.model_contact @ n, color="tab:red", ls="--", label="contact model")
        ax.plot(dec.t, dec.root @ n, color="tab:purple", lw=0.8, label="root force")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("force along the normal (N)")
        if col == 0:
            ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Bouncing ball, {study.name} plane (n = {np.round(n, 3).tolist()}, offset "
                 f"{study.scene.plane.offset:g} m), {study.fps:g} Hz, {study.results[0].estimate.alignment} differences")
    fig.tight_layout()
    save_figure(fig, path)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"must be positive and finite, got {text}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.bouncing_ball",
                    description="Bouncing ball on a hard and a soft surface (thesis 5.2): simulate, "
                                "then estimate stiffness and damping from the sampled positions.")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--fps", default="200", help="sample rate of the positions, Hz (default 200)")
    parser.add_argument("--plane", choices=("tilted", "level", "both"), default="both",
                        help="tilted: 10 deg, offset 5 cm; level: z = 0 (default both)")
    parser.add_argument("--estimate-plane", action="store_true",
                        help="estimate the plane's normal and offset too")
    parser.add_argument("--alignment", choices=ALIGNMENTS, default="centred",
                        help="where the forward differences are evaluated (default centred; euler = thesis)")
    args = parser.parse_args(argv)
    try:
        fps = _positive(args.fps)
    except ValueError as exc:
        fail(f"--fps {exc}")
    if fps < 10:
        fail(f"--fps must be at least 10 Hz to see a bounce, got {args.fps}")
    names = ("tilted", "level") if args.plane == "both" else (args.plane,)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        fail(f"--out {out} exists and is not a directory")
    report = []
    ok = True
    print(f"{'plane':7s} {'surface':7s} {'kN true':>8s} {'kN est':>8s} {'dN true':>8s} {'dN est':>8s} "
          f"{'dT true':>8s} {'dT est':>8s} {'explained':>9s}  status")
    for name in names:
        study = build(SCENES[name], fps=fps, name=name, estimate_plane=args.estimate_plane,
                      alignment=args.alignment)
        report.append(summary(study))
        for r in study.results:
            e, s = r.estimate, r.surface
            ok &= e.converged
            print(f"{name:7s} {s.name:7s} {s.kN:8.3f} {e.kN:8.3f} {s.dN:8.3f} {e.dN:8.3f} {s.dT:8.3f} "
                  f"{e.dT:8.3f} {r.decomposition.explained:9.5f}  {e.status}")
        plot(study, out / f"bouncing_ball_{name}.png")
    with atomic_path(out / "bouncing_ball.json") as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out / 'bouncing_ball.json'} and {len(names)} figure(s) in {out}")
    if not ok:
        print("error: an estimate did not converge", file=sys.stderr)
        return FAILED
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
