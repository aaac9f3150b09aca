"""Why the smoother's last stage ends uncertified (issue 12 item 1): the exact Hessian at
its end point against the energy itself along its most negative direction.

``python -m bench.smooth_curvature [--seconds 1] [--rate 60] [--clip PATH]`` smooths the
first ``--seconds`` of the clip (default the shared DeepMimic walk, ``tests/data``) with the
smoother's defaults on one thread, keeps the last stage and its end point x, and there:

* the Gauss-Newton and the exact Hessian over the unknowns off their bounds (dense, so for
  short cuts only): the lowest eigenvalues, how many are negative, the gradient's
  component along each negative eigenvector, and g^T H^-1 g / 2 over the positive
  eigenspace (the Newton decrement the certificate asks for once the negative part is gone);
* along the lowest exact eigenvector v (unit norm in the unknowns' own units: m, rad,
  quaternion components): the energy's second and first central differences at steps
  1e-7 ... 1e-3 (does the Hessian describe the energy beyond the first step?) and each
  term's change at +-1e-6 and +-1e-5;
* the same differences of E_root along the same v at the same x with the unilateral
  projection's softplus width (``ContactConstants.push_scale``) 25 times wider.

Writes ``results/bench/smooth_curvature.json`` and ``.md`` atomically.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp

from problems.common.atomic import atomic_path
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth import smoother
from problems.smooth.foot_compare import cut
from problems.smooth.stage import Stage

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "bench" / "smooth_curvature.json"
STEPS = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3)
WIDER = 25.0


def _last_stage(motion: Motion, options: smoother.SmoothOptions) -> tuple:
    """Run the smoother, keeping the last stage solve's (stage, solution, p, lower, upper):
    ``smoother._solve`` is wrapped for the run and put back after it."""
    kept = []
    solve = smoother._solve

    def keep(stage, q, theta, p, lower, upper):
        solution = solve(stage, q, theta, p, lower, upper)
        kept.append((stage, solution, p, lower, upper))
        return solution

    smoother._solve = keep
    lines: list[str] = []
    try:
        start = time.perf_counter()
        result = smoother.smooth_motion(motion, options, progress=lines.append)
        wall = time.perf_counter() - start
    finally:
        smoother._solve = solve
    return result, wall, lines, kept[-1]


def _hessian(stage: Stage, x: np.ndarray, p: np.ndarray, free: np.ndarray, model: str) -> np.ndarray:
    s = stage.assembly.sparsity
    upper = sp.csc_matrix((stage.hessian_nonzeros(x, p, exact=model), s.row(), s.colind()), shape=(stage.n_x,) * 2)
    return (upper + sp.triu(upper, 1).T).toarray()[np.ix_(free, free)]


def _differences(value: Callable[[np.ndarray], float], x: np.ndarray, v: np.ndarray) -> list[dict]:
    f0 = value(x)
    rows = []
    for a in STEPS:
        fp, fm = value(x + a * v), value(x - a * v)
        rows.append({"step": a, "curvature": (fp + fm - 2 * f0) / a**2, "slope": (fp - fm) / (2 * a)})
    return rows


def measure(motion: Motion, options: smoother.SmoothOptions) -> dict:
    """Smooth ``motion`` with ``options`` and measure at the last stage's end point x (module
    docstring): the record written to the json (energies in the energy's units, steps in the
    unknowns' own units: m, rad, quaternion components; wall time in s)."""
    result, wall, lines, (stage, solution, p, lower, upper) = _last_stage(motion, options)
    lbx, ubx = stage.bounds(lower, upper)
    x = np.clip(stage.pack(solution.q, solution.theta), lbx, ubx)
    f, g = stage.value_and_gradient(x, p)
    g = g.copy()
    held = ((x <= lbx + 1e-9) & (g > 0)) | ((x >= ubx - 1e-9) & (g < 0)) | (lbx >= ubx)
    free = np.flatnonzero(~held)
    out = {"status": result.status, "reason": result.reason, "wall_s": wall, "progress": lines,
           "n_x": stage.n_x, "free": int(len(free)), "energy": f, "tolerance": stage.tolerance * max(1.0, abs(f))}
    lowest = None
    for model in ("gauss-newton", "exact"):
        w, V = np.linalg.eigh(_hessian(stage, x, p, free, model))
        c = V.T @ g[free]
        neg, pos = w < 0, w > 0
        out[model] = {"lowest": w[:8].tolist(), "largest": float(w[-1]), "negative": int(neg.sum()),
                      "gradient_along_negative": np.abs(c[neg]).tolist(),
                      "decrement_positive_part": float(0.5 * np.sum(c[pos] ** 2 / w[pos])),
                      "decrement": stage.remaining_decrease(x, p, lbx, ubx, model=model)}
        if model == "exact":
            lowest = np.zeros(stage.n_x)
            lowest[free] = V[:, 0]
    n_q = stage.body.n_q
    top = np.argsort(-np.abs(lowest))[:6]
    out["direction"] = [{"frame": int(i // n_q), "unknown": stage.body.q_names[i % n_q] if i < n_q * stage.T
                         else f"theta[{i - n_q * stage.T}]", "component": float(lowest[i])} for i in top]
    out["along_lowest"] = _differences(lambda y: stage.value(y, p), x, lowest)
    base = stage.terms(x, p)
    out["terms_along_lowest"] = {str(a): {k: v - base[k] for k, v in stage.terms(x + a * lowest, p).items()
                                          if abs(v - base[k]) > 1e-9} for a in (-1e-5, -1e-6, 1e-6, 1e-5)}
    contact = replace(options.contact, push_scale=WIDER * options.contact.push_scale)
    relative = motion.root_relative if options.root_relative is None else bool(options.root_relative)
    wider = Stage(stage.body, stage.names, stage.up, stage.T, stage.rate_hz, options.weights, relative, contact,
                  options.contact_segments, 1, options.tolerance, 0, "gauss-newton", threads=1, tilt_prior=None,
                  certify=False)
    root = lambda y: stage.terms(y, p)["root"]  # noqa: E731
    out["root_along_lowest"] = _differences(root, x, lowest)
    out["root_along_lowest_wider"] = {"push_scale": contact.push_scale,
                                      "rows": _differences(lambda y: wider.terms(y, p)["root"], x, lowest)}
    return out


def _finite(value):
    """``value`` with every non-finite float as None (strict JSON)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    return value


def markdown(r: dict) -> str:
    e, gn = r["exact"], r["gauss-newton"]
    lines = [f"# Curvature at the smoother's last-stage end (`{r['command']}`)", "",
             f"Code {r['code']}, one thread, the machine shared (load {r['load'][0]:.1f} -> {r['load'][1]:.1f}). "
             f"Smoother: {r['status']} in {r['wall_s']:.1f} s ({r['reason'] or 'certified'}).", ""]
    lines += ["    " + line for line in r["progress"]]
    lines += ["", f"Last stage: {r['n_x']} unknowns ({r['free']} off their bounds), energy {r['energy']:.6g}, "
              f"tolerance {r['tolerance']:.3g}.", "",
              "| Hessian | lowest eigenvalues | negative | largest | decrement (positive part) | decrement |",
              "|---|---|---|---|---|---|"]
    for name, h in (("Gauss-Newton", gn), ("exact", e)):
        lines.append(f"| {name} | {', '.join(f'{v:.3g}' for v in h['lowest'][:4])} | {h['negative']} | "
                     f"{h['largest']:.3g} | {h['decrement_positive_part']:.4g} | {h['decrement']:.4g} |")
    lines += ["", "Gradient along the exact Hessian's negative eigenvectors: "
              + ", ".join(f"{v:.3g}" for v in e["gradient_along_negative"]) + ".", "",
              "Lowest exact eigenvector, largest components: "
              + ", ".join(f"frame {d['frame']} {d['unknown']} {d['component']:+.3f}" for d in r["direction"]) + ".", "",
              "Along it (central differences of the energy; of E_root; of E_root with push_scale "
              f"{r['root_along_lowest_wider']['push_scale']:g} m/s^2):", "",
              "| step | energy curvature | energy slope | E_root curvature | E_root curvature (wider) |", "|---|---|---|---|---|"]
    for a, b, c in zip(r["along_lowest"], r["root_along_lowest"], r["root_along_lowest_wider"]["rows"]):
        lines.append(f"| {a['step']:g} | {a['curvature']:.3g} | {a['slope']:.4g} | {b['curvature']:.3g} | {c['curvature']:.3g} |")
    lines += ["", "Each term's change along it:", ""]
    for a, terms in r["terms_along_lowest"].items():
        lines.append(f"- step {a}: " + ", ".join(f"{k} {v:+.4g}" for k, v in terms.items()))
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring); writes the json and markdown, returns the exit status 0."""
    ap = argparse.ArgumentParser(prog="python -m bench.smooth_curvature", description=__doc__.splitlines()[0])
    ap.add_argument("--clip", default=str(ROOT / "tests" / "data" / "deepmimic_walk.h5"))
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    load0 = float(Path("/proc/loadavg").read_text().split()[0])
    motion = cut(read_motion(args.clip), args.seconds)
    r = measure(motion, smoother.SmoothOptions(rate_hz=args.rate, threads=1))
    r["command"] = (f"python -m bench.smooth_curvature --seconds {args.seconds:g} --rate {args.rate:g}"
                    + (f" --clip {args.clip}" if args.clip != ap.get_default("clip") else ""))
    r["code"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                               text=True).stdout.strip()
    r["load"] = (load0, float(Path("/proc/loadavg").read_text().split()[0]))
    r["machine"] = platform.platform()
    out = Path(args.out)
    with atomic_path(out) as tmp:
        tmp.write_text(json.dumps(_finite(r), indent=1, allow_nan=False) + "\n")
    with atomic_path(out.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(r))
    print(markdown(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
