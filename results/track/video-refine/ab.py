"""A/B of ``problems.track.heading_refine`` on the video cases (issue 13 item 6), one filter run
per case: ``python results/track/video-refine/ab.py OUT PRIOR CLIP [CLIP ...]``.

Each case is ``evaluation.run_case(clip, "video", PRIOR, 100, 0, tau=-1, annealing=moves 1)``,
exactly the committed video cases' settings (``python -m problems.track.evaluation --video-only
--video-particles 100``), with ``pipeline.refined_path`` patched in-process so that the video
MAP path goes through ``heading_refine.refine_headings``: the case's ``filter_*`` numbers are the
filter's own MAP path (A), ``abs_mm`` / ``rel_mm`` the refined one (B). Writes OUT/CLIP_PRIOR.json
(the case record + the turns) and OUT/CLIP_PRIOR.npz (the filter's MAP path, for reruns of the
refinement without the filter); a case already in OUT is skipped.
"""

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import problems.track.pipeline as pipeline
from problems.track.evaluation import run_case
from problems.track.heading_refine import refine_headings
from problems.track.likelihood_image import ImageLikelihood
from problems.track.synthetic_clips import joint_errors, make_clip


def main(out: str, prior: str, clips: list[str]) -> int:
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    original = pipeline.refined_path
    for name in clips:
        target = out_dir / f"{name}_{prior}.json"
        if target.exists():
            continue
        captured = {}

        def patched(prior_, likelihood, path):
            inner = getattr(likelihood, "likelihood", likelihood)
            if not isinstance(inner, ImageLikelihood):
                return original(prior_, likelihood, path)
            start = time.perf_counter()
            res = refine_headings(path, inner, prior_.joint_names)
            two = refine_headings(path, inner, prior_.joint_names, ahead=2)
            captured.update(ahead2=dict(zip(("abs_mm", "rel_mm"), errors(two.joints, prior_.joint_names))),
                            ahead2_turns=two.turns_deg)
            captured.update(path=path.copy(), turns=res.turns_deg, frames=res.frames, heels=res.heels,
                            gains=res.gains, refine_only_s=time.perf_counter() - start)
            return res.joints

        clip = make_clip(name)

        def errors(joints, names):
            absolute, relative, _ = joint_errors(joints, names, np.asarray(clip.motion.positions), clip.motion.names)
            return float(absolute.mean()), float(relative.mean())

        pipeline.refined_path = patched
        case = run_case(clip, "video", prior, 100, 0, tau=-1,
                        annealing=replace(pipeline.ANNEALING, moves=1))
        case.update({k: v for k, v in captured.items() if k != "path"})
        np.savez_compressed(out_dir / f"{name}_{prior}.npz", path=captured["path"])
        target.write_text(json.dumps(case))
        print(f"{name} {prior}: filter {case['filter_abs_mm']:.0f} / {case['filter_rel_mm']:.0f} -> refined "
              f"{case['abs_mm']:.0f} / {case['rel_mm']:.0f} mm (abs / rel), turns {case['turns']}, "
              f"refine {case['refine_only_s']:.0f} s, status {case['status']}; ahead 2: {case['ahead2']}, turns "
              f"{case['ahead2_turns']}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], sys.argv[2], sys.argv[3:]))
