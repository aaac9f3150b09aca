"""Why the committed vtest track (results/track/vtest) is lost at frame 48: per frame, where the projected MAP
body lies on the foreground (which connected component: the one followed from the start box, as
video_follow.follow_blob, or another), and the MAP body's stance-leg angle (the lower heel's hip-to-ankle line
from the vertical) and pelvis height. Reads the committed track.h5 and camera; recomputes the background model and masks exactly as
problems.track.real_video (25 frames spread over the video). Usage: loss.py OUT.csv [FRAMES.jpg]
(FRAMES.jpg: crops of frames 0, 20, 30, 39, 41, 44, 46, 47, red = projected MAP pelvis, green = the followed blob's
centroid). Pixels, metres, degrees."""
import csv, sys
import cv2
import numpy as np
from problems.mocap.motion_file import read_motion
from problems.track.background import BackgroundModel, body_mask
from problems.track.body_shape import BodyShape
from problems.track.camera import read_camera
from problems.track.likelihood_image import VideoFrames
from problems.track.real_video import START_BOX, VIDEO
from problems.track.video_follow import follow_blob

RUN = "results/track/vtest"
m = read_motion(f"{RUN}/track.h5"); cam = read_camera(f"{RUN}/vtest_camera.yml")
names, X = list(m.names), m.positions
video = VideoFrames(str(VIDEO), keep=2)
picks = np.unique(np.linspace(0, video.n_frames - 1, 25).astype(int))
bg = BackgroundModel.fit([video[int(k)].copy() for k in picks])
T = X.shape[0]
masks = [bg.foreground_mask(video[k]) for k in range(T)]
blob = follow_blob(masks, START_BOX)
body = BodyShape(names, height_m=1.75)
J = lambda k, n: X[k, names.index(n)]  # noqa: E731
rows = []
for k in range(T):
    n, lab, st, cen = cv2.connectedComponentsWithStats(masks[k].astype(np.uint8), connectivity=8)
    his = lab[int(round(blob[k, 1])), int(round(blob[k, 0]))] if np.isfinite(blob[k, 0]) else 0
    if his == 0 and np.isfinite(blob[k, 0]):  # centroid off the blob: the component whose centroid it is
        his = int(np.argmin(np.hypot(*(cen[1:] - blob[k, :2]).T))) + 1
    bm = body_mask(cam, body, X[k], names)
    fg = bm & masks[k]
    labels, counts = np.unique(lab[fg], return_counts=True)
    on_his = int(counts[labels == his].sum()) if his else 0
    other = [(int(c), int(l)) for l, c in zip(labels, counts) if l not in (0, his)]
    big_other = max(other) if other else (0, 0)
    pelvis_uv = cam.project(J(k, "pelvis")[None])[0]
    under = lab[int(np.clip(round(pelvis_uv[1]), 0, lab.shape[0] - 1)), int(np.clip(round(pelvis_uv[0]), 0, lab.shape[1] - 1))]
    heels = [J(k, "l_heel"), J(k, "r_heel")]
    stance = min(range(2), key=lambda i: heels[i][2])
    hip = J(k, ("l_hip", "r_hip")[stance]); ankle = J(k, ("l_ankle", "r_ankle")[stance])
    leg = hip - ankle
    rows.append({"frame": k, "body_px": int(bm.sum()), "body_on_fg": round(fg.sum() / max(bm.sum(), 1), 3),
                 "on_followed_blob": round(on_his / max(bm.sum(), 1), 3),
                 "on_other_blobs": round((fg.sum() - on_his) / max(bm.sum(), 1), 3),
                 "largest_other_blob_px_under_body": big_other[0],
                 "other_blob_centroid_u": round(float(cen[big_other[1], 0]), 1) if big_other[0] else "",
                 "other_blob_area": int(st[big_other[1], cv2.CC_STAT_AREA]) if big_other[0] else "",
                 "pelvis_on": "followed" if under == his and his else ("other" if under else "background"),
                 "followed_area": int(st[his, cv2.CC_STAT_AREA]) if his else "",
                 "pelvis_u": round(float(pelvis_uv[0]), 1), "followed_u": round(float(blob[k, 0]), 1),
                 "stance_leg_deg": round(float(np.degrees(np.arctan2(np.hypot(*leg[:2]), leg[2]))), 1),
                 "pelvis_z_m": round(float(J(k, "pelvis")[2]), 3)})
with open(sys.argv[1], "w", newline="") as f:
    w = csv.DictWriter(f, list(rows[0]), lineterminator="\n"); w.writeheader(); w.writerows(rows)
if len(sys.argv) > 2:
    tiles = []
    for k in (0, 20, 30, 39, 41, 44, 46, 47):
        im = np.ascontiguousarray(video[k].copy())
        uv = cam.project(J(k, "pelvis")[None])[0]
        cv2.circle(im, (int(uv[0]), int(uv[1])), 4, (0, 0, 255), -1)
        cv2.circle(im, (int(blob[k, 0]), int(blob[k, 1])), 4, (0, 255, 0), -1)
        crop = np.ascontiguousarray(im[130:370, 200:600])
        cv2.putText(crop, f"frame {k}", (5, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 0), 2)
        tiles.append(crop)
    cv2.imwrite(sys.argv[2], np.vstack([np.hstack(tiles[:4]), np.hstack(tiles[4:])]))
