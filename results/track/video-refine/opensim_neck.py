"""The OpenSim walk's AW video case with its upper body drawn (issue 13 items 4 and 6; a measured
option, not the committed render): ``python results/track/video-refine/opensim_neck.py OUT.json``.

``render.render_frames`` draws a part only where the clip has its joints; the OpenSim clip has no
neck, so its frames show no upper torso or head (``opensim_parts.txt``). Here the frames are rendered
from the clip's motion with a neck added at the midpoint of the two shoulders (the DeepMimic walk's
neck lies 2.2 cm forward and 2.2 cm below its shoulders' midpoint), so the torso (pelvis to neck) and
the head (neck to head) are drawn; everything else is ``evaluation.run_case`` exactly as the committed
video cases (AW, 100 particles, seed 0, no look-ahead, one sweep per annealing stage), with the errors
against the clip's own 17 joints (the added neck is not scored). Writes the case record (plus
``head_minus_pelvis_m``: the MAP head's offset from the pelvis per 8th frame) to OUT.json.
"""

import dataclasses
import json
import sys
from dataclasses import replace

import numpy as np

import problems.track.pipeline as pipeline
from problems.common.atomic import atomic_path
from problems.track.evaluation import run_case
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import Clip, make_clip, observations


def with_neck(motion):
    """The motion with a ``neck`` joint at the shoulders' midpoint (positions (T, J+1, 3) m)."""
    names = list(motion.names)
    pos = np.asarray(motion.positions, float)
    neck = 0.5 * (pos[:, names.index("l_shoulder")] + pos[:, names.index("r_shoulder")])
    changes = {"names": tuple(names) + ("neck",), "positions": np.concatenate([pos, neck[:, None]], axis=1)}
    if motion.confidence is not None:
        conf = np.asarray(motion.confidence, float)
        changes["confidence"] = np.concatenate([conf, conf[:, names.index("l_shoulder")][:, None]], axis=1)
    return dataclasses.replace(motion, **changes)


def main(out: str) -> int:
    clip = make_clip("opensim_walk")
    drawn = Clip(clip.name, with_neck(clip.motion), clip.camera)
    obs = observations(drawn, "video", JOINT_NAMES, 0)
    case = run_case(clip, "video", "anthropomorphic", 100, 0, obs=obs, tau=-1,
                    annealing=replace(pipeline.ANNEALING, moves=1), keep_dir=None)
    case["render"] = "neck at the shoulders' midpoint (opensim_neck.py)"
    print(f"opensim_walk AW video, upper body drawn: abs / rel {case['abs_mm']:.1f} / {case['rel_mm']:.1f} mm, "
          f"per joint {case['rel_per_joint_mm']}, {case['seconds']:.0f} s, status {case['status']}", flush=True)
    with atomic_path(out) as tmp:
        with open(tmp, "w") as f:
            json.dump(case, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
