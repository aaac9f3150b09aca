"""Synthetic truth for the tracker: any motion file seen by a camera, rendered as noisy 2D
keypoints with dropouts (a keypoint file with the 3D truth in ``/reference/joints`` and
the camera in ``/camera``) and as video frames (shaded body parts over a textured
background, with sensor noise).

Keypoint model: each visible keypoint gets a detector score c ~ U(0.3, 1) and pixel noise
N(0, (noise_px / c)^2) per axis (a low score means a poorer detection); a fraction
``dropout`` of keypoints is dropped at random (NaN, score 0), and so are keypoints outside
the image, behind the camera, or inside an :class:`Occluder`'s rectangle while it is on.

Video model: a fixed colour texture (noise at four scales) as background,
the body parts of :class:`problems.track.body_shape.BodyShape` (convex hulls of the
projected tapered cylinders) painted far to near, each shaded like a lit cylinder across
its width, an optional occluder box (grey), then Gaussian sensor noise (``sensor_noise``
in 8-bit grey levels) per pixel and channel. Frames are uint8 BGR as OpenCV.

``python -m problems.track.render motion.h5 [--camera cam.yml] --keypoints out.h5
--video out.mp4``: without ``--camera`` it uses :func:`default_camera` (side view of the
whole clip), written with ``--camera-out``.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Iterator, Sequence

import cv2
import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import Parser, output_problem
from problems.mocap.keypoints import Keypoints, write_keypoints
from problems.mocap.motion import Motion, MotionError
from problems.mocap.motion_file import read_motion
from problems.track.body_shape import BodyShape
from problems.track.camera import Camera, CameraError, look_at, read_camera, write_camera

GROUP_COLOURS_BGR = MappingProxyType({"torso": (170, 90, 40), "head": (120, 160, 215), "arms": (110, 150, 205),
                                      "legs": (60, 50, 45), "feet": (30, 30, 30)})
"""Base colours of the part groups (BGR, 0..255): shirt, skin, trousers, shoes."""


@dataclass(frozen=True)
class Occluder:
    """An image rectangle (x0, y0, x1, y1) px that hides the body in frames start..stop-1."""

    rect: tuple[float, float, float, float]
    start: int
    stop: int

    def active(self, frame: int) -> bool:
        return self.start <= frame < self.stop

    def covers(self, uv: np.ndarray) -> np.ndarray:
        x0, y0, x1, y1 = self.rect
        return (uv[..., 0] >= x0) & (uv[..., 0] <= x1) & (uv[..., 1] >= y0) & (uv[..., 1] <= y1)


def truth(motion: Motion) -> np.ndarray:
    """The 3D truth (T, J, 3) m: the clean reference positions if the file has them."""
    return motion.positions if motion.reference_positions is None else motion.reference_positions


def default_camera(motion: Motion, image_size: tuple[int, int] = (640, 480), azimuth_deg: float = 90.0,
                   focal_px: float | None = None, eye_height_m: float = 1.2, margin_m: float = 0.8) -> Camera:
    """A camera seeing the whole clip: it looks at the centre of the pelvis (else mean
    joint) trajectory from ``azimuth_deg`` off the direction of travel (90 = from the
    subject's left side), ``eye_height_m`` above the lowest joint, far enough that the
    travelled extent plus ``margin_m`` on each side fits the image width; the focal length
    defaults to the image width (53 deg horizontal field of view)."""
    X = truth(motion)
    up = np.asarray(motion.up)
    root = X[:, motion.names.index("pelvis")] if "pelvis" in motion.names else np.nanmean(X, axis=1)
    root = root[np.all(np.isfinite(root), axis=1)]
    ground = float(np.nanmin(X @ up))
    travel = root[-1] - root[0]
    travel -= (travel @ up) * up
    if np.linalg.norm(travel) < 1e-6:
        travel = np.cross(up, [0.0, 1.0, 0.0]) if abs(up[1]) < 0.9 else np.cross(up, [1.0, 0.0, 0.0])
    travel /= np.linalg.norm(travel)
    side = np.cross(up, travel)  # the subject's left
    a = np.radians(azimuth_deg)
    toward = np.cos(a) * travel + np.sin(a) * side  # from the clip towards the camera
    centre = 0.5 * (root.min(axis=0) + root.max(axis=0))
    extent = float(np.ptp(root @ travel)) * abs(np.sin(a)) + float(np.ptp(root @ side)) * abs(np.cos(a))
    w, _ = image_size
    f = float(w) if focal_px is None else float(focal_px)
    distance = max((extent / 2 + margin_m) * f / (w / 2), 2.5)
    eye = centre + distance * toward
    eye = eye - (eye @ up - ground - eye_height_m) * up
    return look_at(eye, centre, up, f, image_size)


def render_keypoints(motion: Motion, camera: Camera, rng: np.random.Generator, noise_px: float = 2.0,
                     dropout: float = 0.05, occluder: Occluder | None = None) -> Keypoints:
    """Noisy detections of the motion's 3D truth seen by ``camera`` (see the module doc)."""
    if not (noise_px >= 0 and 0 <= dropout < 1):
        raise ValueError(f"need noise_px >= 0 and 0 <= dropout < 1, got {noise_px}, {dropout}")
    X = truth(motion)
    uv = camera.project(X)
    T, J, _ = uv.shape
    score = rng.uniform(0.3, 1.0, (T, J))
    noisy = uv + rng.normal(size=uv.shape) * (noise_px / score)[..., None]
    w, h = camera.image_size
    keep = np.all(np.isfinite(noisy), axis=-1) & (rng.uniform(size=(T, J)) >= dropout)
    keep &= (noisy[..., 0] >= -0.5) & (noisy[..., 0] <= w - 0.5) & (noisy[..., 1] >= -0.5) & (noisy[..., 1] <= h - 0.5)
    if occluder is not None:
        frames = np.array([occluder.active(k) for k in range(T)])
        keep &= ~(frames[:, None] & occluder.covers(uv))
    positions = np.where(keep[..., None], noisy, np.nan)
    return Keypoints(fps=motion.fps, image_size=camera.image_size, names=motion.names, positions=positions,
                     confidence=np.where(keep, score, 0.0),
                     source=f"problems.track.render of {motion.source or 'a motion'}: noise {noise_px:g} px/score, "
                            f"dropout {dropout:g}", camera=camera.as_dict(),
                     reference_positions=X, reference_names=motion.names)


def background_texture(image_size: tuple[int, int], seed: int = 0) -> np.ndarray:
    """A fixed colour texture (h, w, 3) uint8: noise at scales 4, 16, 48, 128 px (random
    values on a coarse lattice, cubic-interpolated to full size), summed."""
    w, h = image_size
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w, 3), np.float32)
    for scale, amp in ((4, 0.25), (16, 0.35), (48, 0.5), (128, 0.6)):
        coarse = rng.normal(size=(h // scale + 2, w // scale + 2, 3)).astype(np.float32)
        fine = cv2.resize(coarse, ((w // scale + 2) * scale, (h // scale + 2) * scale), interpolation=cv2.INTER_CUBIC)
        fine = fine[scale:scale + h, scale:scale + w]
        img += amp * fine / (fine.std() + 1e-12)
    img = (img - img.min()) / (np.ptp(img) + 1e-12)
    return np.clip(40 + 180 * img, 0, 255).astype(np.uint8)


def draw_body(image: np.ndarray, body: BodyShape, camera: Camera, joints: np.ndarray,
              names: Sequence[str]) -> None:
    """Paint the body's parts (far to near) into ``image`` (h, w, 3) uint8 BGR, in place,
    each shaded across its width like a cylinder lit from the camera."""
    h, w = image.shape[:2]
    colours = {p.name: GROUP_COLOURS_BGR[p.group] for p in body.parts}
    q, width, _ = body.quads(camera, joints, names)
    index = {name: i for i, name in enumerate(body.part_names)}
    for name, polygon, _ in body.polygons(camera, joints, names):
        x0, y0 = np.floor(polygon.min(axis=0)).astype(int)
        x1, y1 = np.ceil(polygon.max(axis=0)).astype(int)
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w - 1), min(y1, h - 1)
        if x1 < x0 or y1 < y0:
            continue
        mask = np.zeros((y1 - y0 + 1, x1 - x0 + 1), np.uint8)
        cv2.fillConvexPoly(mask, np.round((polygon - [x0, y0]) * 16).astype(np.int32), 1, cv2.LINE_8, shift=4)
        ys, xs = np.nonzero(mask)
        i = index[name]
        a, b = q[i, 0], q[i, 1]
        d = b - a
        L = float(np.linalg.norm(d))
        px = np.stack([xs + x0, ys + y0], axis=1) - a
        if L > 1e-9:
            s = np.clip(px @ d / L ** 2, 0, 1)
            lateral = np.abs(px[:, 0] * d[1] - px[:, 1] * d[0]) / L
        else:
            s, lateral = np.zeros(len(xs)), np.linalg.norm(px, axis=1)
        half = np.maximum(width[i, 0] + s * (width[i, 1] - width[i, 0]), 1e-6)
        shade = 0.45 + 0.55 * np.sqrt(np.clip(1 - (lateral / half) ** 2, 0, 1))
        image[ys + y0, xs + x0] = np.clip(np.outer(shade, colours[name]), 0, 255).astype(np.uint8)


def draw_outline(image: np.ndarray, body: BodyShape, camera: Camera, joints: np.ndarray, names: Sequence[str],
                 colour: tuple[int, int, int] = (0, 255, 255), thickness: int = 1) -> None:
    """Draw the outlines of the body's projected parts (convex hulls) into ``image`` (BGR
    uint8, in place): the overlay of a tracked pose (J, 3) m."""
    for _, polygon, _ in body.polygons(camera, joints, names):
        cv2.polylines(image, [np.round(polygon * 16).astype(np.int32)], True, colour, thickness, cv2.LINE_AA, shift=4)


def drawn_joints(motion: Motion) -> tuple[tuple[str, ...], np.ndarray]:
    """(names, positions (T, J', 3) m) of the joints the video render draws: the truth's
    (:func:`truth`), plus a ``neck`` at the shoulders' midpoint when the clip has both shoulders
    and no neck. A part is drawn only where its joints exist, and the OpenSim walk has no neck:
    without it its frames show no upper torso or head (the torso runs pelvis to neck), while
    the person has both (results/track/video-refine/opensim_parts.txt; the DeepMimic walk's
    neck lies 2.2 cm forward of and 2.2 cm below its shoulders' midpoint)."""
    names, X = tuple(motion.names), np.asarray(truth(motion), float)
    if "neck" in names or not {"l_shoulder", "r_shoulder"} <= set(names):
        return names, X
    neck = 0.5 * (X[:, names.index("l_shoulder")] + X[:, names.index("r_shoulder")])
    return names + ("neck",), np.concatenate([X, neck[:, None]], axis=1)


def render_frames(motion: Motion, camera: Camera, rng: np.random.Generator, sensor_noise: float = 3.0,
                  occluder: Occluder | None = None, height_m: float | None = None) -> Iterator[np.ndarray]:
    """The video frames (h, w, 3) uint8 BGR of the motion's truth (see the module doc), its
    parts drawn from :func:`drawn_joints`."""
    names, X = drawn_joints(motion)
    body = BodyShape(names, motion.subject.height_m if height_m is None else height_m, motion.subject.sex)
    texture = background_texture(camera.image_size)
    for k in range(X.shape[0]):
        image = texture.copy()
        if np.all(np.isfinite(X[k])):
            draw_body(image, body, camera, X[k], names)
        if occluder is not None and occluder.active(k):
            x0, y0, x1, y1 = (int(round(v)) for v in occluder.rect)
            cv2.rectangle(image, (x0, y0), (x1, y1), (128, 128, 128), thickness=-1)
        noisy = image + rng.normal(0.0, sensor_noise, image.shape)
        yield np.clip(np.round(noisy), 0, 255).astype(np.uint8)


def write_video(path: str | os.PathLike[str], frames: Iterator[np.ndarray], fps: float,
                image_size: tuple[int, int]) -> int:
    """Write frames atomically as MP4 (mp4v); returns the number of frames."""
    path = Path(path)
    with atomic_path(path) as tmp:
        target = tmp.with_suffix(path.suffix or ".mp4")  # VideoWriter picks the container by suffix
        writer = cv2.VideoWriter(str(target), cv2.VideoWriter_fourcc(*"mp4v"), fps, image_size)
        if not writer.isOpened():
            raise OSError(f"cannot open a video writer for {path}")
        n = 0
        try:
            for frame in frames:
                writer.write(frame)
                n += 1
        finally:
            writer.release()
        os.replace(target, tmp)
    return n


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.track.render",
                    description="Render a motion file as noisy 2D keypoints and/or video from a camera.")
    parser.add_argument("motion", help="motion file (HDF5, FORMATS.md); its clean reference positions are used if present")
    parser.add_argument("--camera", help="camera file (OpenCV FileStorage .yml/.xml); default: a side view of the clip")
    parser.add_argument("--camera-out", help="write the camera used here (.yml/.xml)")
    parser.add_argument("--keypoints", help="output keypoint file (HDF5) with the 3D truth and the camera")
    parser.add_argument("--video", help="output video (.mp4)")
    parser.add_argument("--noise-px", type=float, default=2.0, help="keypoint pixel noise at score 1 (px); default 2")
    parser.add_argument("--dropout", type=float, default=0.05, help="fraction of keypoints dropped; default 0.05")
    parser.add_argument("--sensor-noise", type=float, default=3.0,
                        help="video sensor noise, standard deviation in 8-bit grey levels; default 3")
    parser.add_argument("--width", type=int, default=640, help="image width of the default camera (px)")
    parser.add_argument("--height", type=int, default=480, help="image height of the default camera (px)")
    parser.add_argument("--azimuth", type=float, default=90.0,
                        help="default camera: degrees from the direction of travel (90 = the subject's left side)")
    parser.add_argument("--occlude", nargs=6, type=float, metavar=("X0", "Y0", "X1", "Y1", "T0", "T1"),
                        help="occluder box (px) shown from T0 to T1 (s): hides keypoints and paints the video")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    args = parser.parse_args(argv)
    if not (args.keypoints or args.video or args.camera_out):
        parser.error("nothing to do: give --keypoints, --video and/or --camera-out")
    if args.noise_px < 0 or not 0 <= args.dropout < 1 or args.sensor_noise < 0 or args.width < 2 or args.height < 2:
        parser.error("need --noise-px >= 0, 0 <= --dropout < 1, --sensor-noise >= 0, --width/--height >= 2")
    if args.camera_out and Path(args.camera_out).suffix.lower() not in (".yml", ".yaml", ".xml"):
        parser.error(f"--camera-out must end in .yml, .yaml or .xml, got {args.camera_out}")
    for target in (args.camera_out, args.keypoints, args.video):
        if target and (problem := output_problem(target)):
            parser.error(problem)
    try:
        motion = read_motion(args.motion)
        camera = (read_camera(args.camera) if args.camera else
                  default_camera(motion, (args.width, args.height), azimuth_deg=args.azimuth))
    except (MotionError, CameraError, ValueError) as exc:
        parser.error(str(exc))
    if not np.all(np.isfinite(truth(motion))) and args.video:
        print("warning: frames with missing joints are rendered as background only", file=sys.stderr)
    occluder = None
    if args.occlude:
        x0, y0, x1, y1, t0, t1 = args.occlude
        occluder = Occluder((x0, y0, x1, y1), int(round(t0 * motion.fps)), int(round(t1 * motion.fps)))
    rng = np.random.default_rng(args.seed)
    if args.camera_out:
        write_camera(args.camera_out, camera)
    if args.keypoints:
        kp = render_keypoints(motion, camera, rng, args.noise_px, args.dropout, occluder)
        write_keypoints(args.keypoints, kp)
        print(f"{args.keypoints}: {kp.n_frames} frames, {len(kp.names)} keypoints, "
              f"{100 * kp.present.mean():.1f} % present")
    if args.video:
        n = write_video(args.video, render_frames(motion, camera, rng, args.sensor_noise, occluder), motion.fps,
                        camera.image_size)
        print(f"{args.video}: {n} frames {camera.image_size[0]}x{camera.image_size[1]} at {motion.fps:g} fps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
