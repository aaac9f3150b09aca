"""How much of the synthetic renders' foreground the shadow test removes (the renders draw no shadows):
``PYTHONPATH=. python results/track/sole_shadow/synth_shadow.py > results/track/sole_shadow/synth_shadow.txt``
(walk and OpenSim walk renders of seed 0, as the video cases; every 10th frame: the pixels
``foreground_mask`` marks that ``foreground_mask(keep_shadows=False)`` does not, and how far the lowest
foreground row moves up, px)."""
import numpy as np
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import make_clip, observations
from problems.track.sole import column_bottoms
for name in ("walk", "opensim_walk"):
    obs = observations(make_clip(name), "video", JOINT_NAMES, 0)
    bg = obs.background
    removed, total, dbottom = 0, 0, []
    for k in range(0, obs.n_frames, 10):
        full = bg.foreground_mask(obs.frames[k]); free = bg.foreground_mask(obs.frames[k], keep_shadows=False)
        removed += (full & ~free).sum(); total += full.sum()
        cb_full, cb_free = column_bottoms(full), column_bottoms(free)
        dbottom.append(int(cb_full.max() - cb_free.max()))
    print(name, f"shadow-free mask removes {removed} of {total} foreground px ({100 * removed / total:.2f} %) on every 10th frame; "
          f"lowest foreground row moves up by {dbottom} px")
