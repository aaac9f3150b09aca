"""The video of one smoothing run (issue 12 item 3): what the CLI's ``--video out.mp4`` writes.

:func:`write_video` renders, side by side, the input (left) and the result (right) as stick
figures seen from one fixed 3D viewing direction (orthographic; azimuth
:data:`AZIMUTH_DEG` from the world x axis about ``up``, elevation :data:`ELEVATION_DEG`),
on the same scale in both panels, with the result's estimated ground plane drawn as a
0.5 m grid. The view's centre follows the result's pelvis in the plane (the viewing
direction never changes), so a long walk stays in the picture. A pelvis-relative input is
drawn about its own pelvis (placed at the result's pelvis) without a ground, since it has
no position in the world.

Left joints are blue, right joints orange, the trunk grey; missing input joints are not
drawn. The video runs in real time at the result's rate divided by the smallest integer
that brings it to at most 60 frames/s (120 Hz -> 60 fps); each video frame shows the
result's frame and the input frame nearest in time. OpenCV ``VideoWriter`` with the
``mp4v`` codec writes a temporary ``.mp4`` beside the target, renamed onto it when complete.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

from problems.mocap.motion import Motion
from problems.smooth.result import SmoothResult

PANEL_W, PANEL_H = 640, 540
AZIMUTH_DEG = -60.0
ELEVATION_DEG = 15.0
MAX_VIDEO_FPS = 60.0
GRID_M = 0.5
VIEW_HALF_HEIGHT_M = 1.3          # half the panel height, in metres at the pelvis

BONES = (("pelvis", "lumbar"), ("lumbar", "neck"), ("neck", "head"), ("neck", "l_shoulder"),
         ("neck", "r_shoulder"), ("l_shoulder", "l_elbow"), ("l_elbow", "l_wrist"), ("r_shoulder", "r_elbow"),
         ("r_elbow", "r_wrist"), ("pelvis", "l_hip"), ("pelvis", "r_hip"), ("l_hip", "l_knee"),
         ("l_knee", "l_ankle"), ("r_hip", "r_knee"), ("r_knee", "r_ankle"), ("l_ankle", "l_heel"),
         ("l_ankle", "l_mtp"), ("l_heel", "l_mtp"), ("l_mtp", "l_toe"), ("r_ankle", "r_heel"),
         ("r_ankle", "r_mtp"), ("r_heel", "r_mtp"), ("r_mtp", "r_toe"))
NECKLESS = (("lumbar", "head"), ("lumbar", "l_shoulder"), ("lumbar", "r_shoulder"))
COLORS_BGR = {"l": (200, 110, 30), "r": (30, 130, 240), "c": (110, 110, 110)}


def _view_axes(up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Screen right and screen up (unit 3-vectors) of the fixed orthographic view."""
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    x = np.array([1.0, 0.0, 0.0]) - up[0] * up
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.array([0.0, 1.0, 0.0])
    y = np.cross(up, x)
    az, el = math.radians(AZIMUTH_DEG), math.radians(ELEVATION_DEG)
    horizontal = math.cos(az) * x + math.sin(az) * y            # towards the camera, in the plane
    toward = math.cos(el) * horizontal + math.sin(el) * up
    right = np.cross(up, toward)
    right /= np.linalg.norm(right)
    screen_up = np.cross(toward, right)
    return right, screen_up


class _Projector:
    def __init__(self, right: np.ndarray, screen_up: np.ndarray, centre: np.ndarray):
        self.right, self.up, self.centre = right, screen_up, centre
        self.scale = PANEL_H / (2.0 * VIEW_HALF_HEIGHT_M)

    def __call__(self, p: np.ndarray) -> np.ndarray:
        d = np.asarray(p) - self.centre
        return np.stack([PANEL_W / 2 + self.scale * (d @ self.right),
                         PANEL_H * 0.45 - self.scale * (d @ self.up)], axis=-1)


def _ground_grid(img: np.ndarray, project: _Projector, normal: np.ndarray, offset: float,
                 centre: np.ndarray) -> None:
    """A GRID_M grid on the plane n . p = offset around the foot of ``centre``."""
    n = np.asarray(normal, dtype=float)
    a = np.array([1.0, 0.0, 0.0]) - n[0] * n
    a = a / np.linalg.norm(a) if np.linalg.norm(a) > 1e-6 else np.array([0.0, 1.0, 0.0])
    b = np.cross(n, a)
    u0, v0 = centre @ a, centre @ b                    # in-plane coordinates: p = offset n + u a + v b
    c1, c2 = math.floor(u0 / GRID_M) * GRID_M, math.floor(v0 / GRID_M) * GRID_M
    span = 3.0
    for k in np.arange(-span, span + GRID_M / 2, GRID_M):
        for p0, p1 in (((c1 + k, v0 - span), (c1 + k, v0 + span)), ((u0 - span, c2 + k), (u0 + span, c2 + k))):
            ends = np.array([offset * n + p0[0] * a + p0[1] * b, offset * n + p1[0] * a + p1[1] * b])
            q = project(ends).astype(int)
            cv2.line(img, tuple(int(x) for x in q[0]), tuple(int(x) for x in q[1]), (185, 185, 185), 1,
                     cv2.LINE_AA)


def _stick(img: np.ndarray, project: _Projector, names: tuple[str, ...], joints: np.ndarray) -> None:
    index = {n: i for i, n in enumerate(names)}
    bones = BONES if "neck" in index else BONES + NECKLESS
    q = project(joints)
    for a, b in bones:
        if a in index and b in index:
            pa, pb = q[index[a]], q[index[b]]
            if np.all(np.isfinite(pa)) and np.all(np.isfinite(pb)):
                side = a[0] if a[:2] in ("l_", "r_") else (b[0] if b[:2] in ("l_", "r_") else "c")
                cv2.line(img, (int(pa[0]), int(pa[1])), (int(pb[0]), int(pb[1])), COLORS_BGR[side], 3,
                         cv2.LINE_AA)
    for name, i in index.items():
        if np.all(np.isfinite(q[i])):
            side = name[0] if name[:2] in ("l_", "r_") else "c"
            cv2.circle(img, (int(q[i][0]), int(q[i][1])), 4, COLORS_BGR[side], -1, cv2.LINE_AA)


def _panel(title: str, t: float) -> np.ndarray:
    img = np.full((PANEL_H, PANEL_W, 3), 255, dtype=np.uint8)
    cv2.putText(img, title, (12, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 2, cv2.LINE_AA)
    cv2.putText(img, f"t = {t:5.2f} s", (12, PANEL_H - 14), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1,
                cv2.LINE_AA)
    return img


def write_video(result: SmoothResult, motion: Motion, path: Path) -> None:
    """Render the input ``motion`` and its smoothing ``result`` side by side to ``path``
    (mp4, module docstring), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    right, screen_up = _view_axes(motion.up)
    step = max(1, math.ceil(result.fps / MAX_VIDEO_FPS - 1e-9))
    fps = result.fps / step
    res_names = tuple(result.joint_names)
    pelvis_r = list(res_names).index("pelvis")
    pelvis_in = motion.names.index("pelvis") if "pelvis" in motion.names else None
    n = np.asarray(result.ground_normal, dtype=float)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mp4", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)          # mkstemp makes 0600; outputs get the usual permissions
    writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), fps, (2 * PANEL_W, PANEL_H))
    try:
        if not writer.isOpened():
            raise OSError(f"{path}: OpenCV cannot open an mp4v video writer")
        for k in range(0, len(result.t), step):
            t = float(result.t[k])
            joints = np.asarray(result.joints[k])
            centre = joints[pelvis_r] - (joints[pelvis_r] @ n) * n + (float(result.ground_offset) + 0.9) * n
            project = _Projector(right, screen_up, centre)
            k_in = min(motion.n_frames - 1, max(0, int(round(t * motion.fps))))
            inp = np.asarray(motion.positions[k_in])
            left_img, right_img = _panel("input", t), _panel("smoothed", t)
            if motion.root_relative:
                if pelvis_in is not None:
                    inp = inp - inp[pelvis_in] + joints[pelvis_r]
            else:
                _ground_grid(left_img, project, n, float(result.ground_offset), centre)
            _ground_grid(right_img, project, n, float(result.ground_offset), centre)
            _stick(left_img, project, motion.names, inp)
            _stick(right_img, project, res_names, joints)
            writer.write(np.concatenate([left_img, right_img], axis=1))
        writer.release()
        os.replace(tmp, path)
    finally:
        writer.release()
        if os.path.exists(tmp):
            os.unlink(tmp)
