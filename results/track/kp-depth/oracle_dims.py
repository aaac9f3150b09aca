"""Oracle diagnostic of the video AW cases' depth (results/track/kp-depth/depth.txt): each case
run as the committed video cases are (``evaluation.run_case(clip, "video", "anthropomorphic",
100, 0, tau=-1, annealing moves 1)``, results/track/video-86d180e) with the default body (de Leva
fractions of the true stature) and with the body's segment lengths fitted to the clip's 3D truth
(``pose_fit3d.fit_dimensions``, as ``floors.representation_floor`` fits them; the walkers'
stature their hip-to-sole length / 0.53), side by side in one job; the truth is used for the
lengths only. One JSON line per case: abs / rel mm, the depth split of ``depth.split`` and the
per-frame errors of the default run against the committed case (identity check).

    python results/track/kp-depth/oracle_dims.py OUT [CLIP ...]     (default: walk opensim_walk)
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from depth import split  # noqa: E402

from problems.track.evaluation import run_case  # noqa: E402
from problems.track.pipeline import ANNEALING  # noqa: E402
from problems.track.pose_fit3d import fit_dimensions  # noqa: E402
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions  # noqa: E402
from problems.track.priors.similarity import leg_length  # noqa: E402
from problems.track.synthetic_clips import make_clip  # noqa: E402

COMMITTED = Path(__file__).resolve().parents[1] / "video-86d180e" / "cases"


def main(argv: list[str]) -> int:
    """Run the cases of the clips in ``argv[1:]`` into OUT = ``argv[0]`` (module doc); exit 2 on bad usage."""
    if not argv or any(name not in ("walk", "opensim_walk", "turning_walk") for name in argv[1:]):
        print("usage: python results/track/kp-depth/oracle_dims.py OUT [walk|opensim_walk|turning_walk ...]",
              file=sys.stderr)
        return 2
    out = Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    for name in argv[1:] or ["walk", "opensim_walk"]:
        clip = make_clip(name)
        truth = np.asarray(clip.motion.positions)
        default = BodyDimensions.for_leg_length(leg_length(clip.motion.subject.height_m))
        fitted = fit_dimensions(truth, clip.motion.names, default, rounds=2, frames=slice(None, None, 3)).dims
        committed = json.loads((COMMITTED / f"{name}_video_anthropomorphic.json").read_text())
        for label, dims in (("default", None), ("truth_lengths", fitted)):
            start = time.perf_counter()
            case = run_case(clip, "video", "anthropomorphic", 100, 0, tau=-1, annealing=replace(ANNEALING, moves=1),
                            keep_dir=out / f"paths_{label}", dims=dims)
            path = np.load(out / f"paths_{label}" / f"{name}_video_anthropomorphic_100_s0.npz")["joints"]
            s = split(path, JOINT_NAMES, clip)
            row = {"clip": name, "body": label, "dims": None if dims is None else asdict(dims),
                   "height_m": case["height_m"], "abs_mm": case["abs_mm"], "rel_mm": case["rel_mm"],
                   "status": case["status"], "lost_at_frame": case["lost_at_frame"],
                   "split": {k: (np.round(v, 2).tolist() if isinstance(v, list) else round(float(v), 2))
                             for k, v in s.items()},
                   "wall_s": time.perf_counter() - start,
                   "max_diff_vs_committed_abs_per_frame_mm": float(np.max(np.abs(
                       np.asarray(case["abs_per_frame"]) - np.asarray(committed["abs_per_frame"])))),
                   "abs_per_frame": case["abs_per_frame"], "rel_per_frame": case["rel_per_frame"]}
            with open(out / "oracle_dims.jsonl", "a") as f:
                f.write(json.dumps(row) + "\n")
            print(name, label, f"abs {row['abs_mm']:.1f} rel {row['rel_mm']:.1f} depth {s['depth']:+.0f} mm "
                  f"({s['depth_pct']:+.2f} %) heading {s['heading']:+.1f} deg; vs committed "
                  f"{row['max_diff_vs_committed_abs_per_frame_mm']:.3g} mm; {row['wall_s']:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
