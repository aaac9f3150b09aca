"""How sharply one frame's image likelihood sees depth and heading on the walk render (issue 13
item 6), no tracking: ``PYTHONPATH=. python results/track/video-s15/landscape.py AB_DIR [SOLE_PX] > OUT.txt``.

The truth's pose (the tracker's 18 joints, world frame, m) at frames 0, 10 and 20 of the walk's
video render (seed 0, as the committed case) is turned about the vertical through its pelvis by
-20..+20 deg (+ = ccw, towards the camera) and shifted along the horizontal viewing ray through the
pelvis by -0.3..+0.3 m (+ = farther), and scored by the tracking image likelihood (with SOLE_PX, an optional second argument, the likelihood
built with ``sole_sd_px=SOLE_PX``: ``problems/track/sole.py``'s depth cue; default 0 = off, as the tracker)
(``inputs.with_part_models``: per-part mixtures fitted on frame 0 at the truth's pose, and again at
the AW MAP path's frame-0 pose, AB_DIR/walk_anthropomorphic.npz, as the tracker fits them at its
start pose). Printed: log-likelihood (natural log units) relative to the untouched truth, and the
MAP path's own score at that frame relative to the truth's.
"""

import sys

import numpy as np

from problems.track.likelihood_image import ImageLikelihood
from problems.track.inputs import with_part_models
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import make_clip, observations

YAWS_DEG = np.arange(-20.0, 20.1, 5.0)
SHIFTS_M = np.array([-0.3, -0.15, 0.0, 0.15, 0.3])


def turned_shifted(pose: np.ndarray, centre: np.ndarray, yaw_deg: float, shift: np.ndarray) -> np.ndarray:
    """Joints (J, 3) turned by ``yaw_deg`` about the vertical through ``centre``, then moved by ``shift``."""
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (pose - centre) @ R.T + centre + shift


def main(ab_dir: str, sole_px: float = 0.0) -> int:
    clip = make_clip("walk")
    obs = observations(clip, "video", JOINT_NAMES, 0)
    names = list(clip.motion.names)
    truth = np.asarray(clip.motion.positions)[:, [names.index(n) for n in JOINT_NAMES]]
    path = np.load(f"{ab_dir}/walk_anthropomorphic.npz")["path"]
    cam = clip.camera
    for label, pose0 in (("part mixtures fitted at the truth's frame 0", truth[0]),
                         ("part mixtures fitted at the MAP's frame 0", path[0])):
        lk = with_part_models(obs, pose0, JOINT_NAMES, clip.motion.subject.height_m).likelihood
        if sole_px > 0:
            lk = ImageLikelihood(lk.frames, lk.camera, lk.body, lk.background, dict(zip(lk.body.part_names, lk.foreground)),
                                 sole_sd_px=sole_px)
        for k in (0, 10, 20):
            pelvis = truth[k, 0]
            ray = pelvis - cam.center
            ray[2] = 0.0
            ray /= np.linalg.norm(ray)
            bodies = np.array([turned_shifted(truth[k], pelvis, y, d * ray) for d in SHIFTS_M for y in YAWS_DEG])
            ll = np.asarray(lk.log_likelihood(k, bodies, JOINT_NAMES)).reshape(len(SHIFTS_M), len(YAWS_DEG))
            ll = ll - ll[list(SHIFTS_M).index(0.0), list(YAWS_DEG).index(0.0)]
            print(f"{label}, frame {k}: rows shift along the ray (m, + = farther), columns yaw (deg) "
                  + " ".join(f"{y:+.0f}" for y in YAWS_DEG))
            for i, d in enumerate(SHIFTS_M):
                print(f"  {d:+.2f} " + " ".join(f"{v:6.1f}" for v in ll[i]) + f"   best yaw {YAWS_DEG[ll[i].argmax()]:+.0f}")
            own = np.asarray(lk.log_likelihood(k, np.stack([path[k], truth[k]]), JOINT_NAMES))
            print(f"  the MAP path's frame {k} scores {own[0] - own[1]:+.1f} against the truth's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], *(float(v) for v in sys.argv[2:3])))
