"""A camera for a video without calibration (issue 13 item 8): from people of known height
standing on the ground, and optionally the horizon (the ground's vanishing line).

Model: no distortion, principal point at the image centre, square pixels. World frame as
the motion file: z up, the ground is z = 0, the camera's optical centre is at (0, 0, H)
and its optical axis points along +y, pitched down by ``pitch`` and rolled by ``roll``
about the axis (R's rows: x = cos(roll) x0 + sin(roll) y0, y = -sin(roll) x0 + cos(roll) y0,
z = (0, cos pitch, -sin pitch), with x0 = (1, 0, 0), y0 = (0, -sin pitch, -cos pitch)).

Each person i is a vertical segment of height h_i from a ground point (X_i, Y_i, 0): its
foot pixel (mid-point between the feet) and head pixel (top of the head) are measured.
Least squares over (pitch, roll, H) [and f with ``fit_focal``] and the people's ground
positions minimises the pixel residuals of all feet and heads, plus the distances (px)
of the given horizon pixels to the predicted vanishing line l ~ K^-T R (0, 0, 1). With the
focal length fixed (``focal_px``, or from an assumed horizontal field of view) two people
determine the camera; fitting f needs at least three people at different depths and is
poorly conditioned for a small field of view. The scale of the world is that of the
assumed heights: a 5 % error in h scales H and every distance by 5 %.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from problems.common.cli import Parser, output_problem
from problems.track.camera import MIN_DEPTH, Camera, write_camera


@dataclass(frozen=True)
class Person:
    """Foot pixel (x, y), head pixel (x, y) and height (m) of one upright person."""

    foot_px: tuple[float, float]
    head_px: tuple[float, float]
    height_m: float


def rotation(pitch: float, roll: float) -> np.ndarray:
    """World -> camera rotation of the module doc (radians)."""
    s, c = math.sin(pitch), math.cos(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    # x = cr x0 + sr y0, y = -sr x0 + cr y0 with x0 = (1, 0, 0), y0 = (0, -s, -c), z = (0, c, -s),
    # written out element by element (the same IEEE operations as the vector form, without its arrays)
    return np.array([[cr * 1.0 + sr * 0.0, cr * 0.0 + sr * -s, cr * 0.0 + sr * -c],
                     [-sr * 1.0 + cr * 0.0, -sr * 0.0 + cr * -s, -sr * 0.0 + cr * -c],
                     [0.0, c, -s]])


def ground_camera(image_size: tuple[int, int], focal_px: float, pitch: float, roll: float,
                  height_m: float) -> Camera:
    """The camera of the module doc."""
    K, R, t = _ground_arrays(image_size, focal_px, pitch, roll, height_m)
    return Camera(K, np.zeros(5), R, t, image_size)


def _ground_arrays(image_size: tuple[int, int], focal_px: float, pitch: float, roll: float,
                   height_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K (3, 3) px, R (3, 3), t (3,) m of ``ground_camera``."""
    w, h = image_size
    K = np.array([[focal_px, 0.0, (w - 1) / 2], [0.0, focal_px, (h - 1) / 2], [0.0, 0.0, 1.0]])
    R = rotation(pitch, roll)
    return K, R, -R @ np.array([0.0, 0.0, height_m])


def _pinhole(K: np.ndarray, R: np.ndarray, t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``Camera.project`` of a distortion-free camera, the same arithmetic without building
    a validated ``Camera`` (the fit's residuals call it ~10^4 times): pixels (N, 2) of world
    points (N, 3) m, NaN behind the camera."""
    pc = points @ R.T + t
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(pc[:, 2] >= MIN_DEPTH, pc[:, 2], np.nan)
        x, y = pc[:, 0] / z, pc[:, 1] / z
    return np.stack([K[0, 0] * x + K[0, 2], K[1, 1] * y + K[1, 2]], axis=-1)


def horizon_line(camera: Camera) -> np.ndarray:
    """The ground's vanishing line (a, b, c), a x + b y + c = 0 in pixels, a^2 + b^2 = 1."""
    return _horizon(camera.K, camera.R)


def _horizon(K: np.ndarray, R: np.ndarray) -> np.ndarray:
    line = np.linalg.inv(K).T @ (R @ np.array([0.0, 0.0, 1.0]))
    return line / np.hypot(line[0], line[1])


def _ground_point(camera: Camera, pixel: np.ndarray) -> np.ndarray:
    d = camera.ray(pixel)
    c = camera.center
    s = -c[2] / d[2] if d[2] < -1e-9 else 10.0 * c[2]
    return (c + s * d)[:2]


def camera_from_people(image_size: tuple[int, int], people: Sequence[Person],
                       horizon_px: Sequence[tuple[float, float]] = (), focal_px: float | None = None,
                       fov_deg: float = 60.0, fit_focal: bool = False) -> tuple[Camera, dict[str, float]]:
    """Fit the camera (see the module doc); returns it and a report: pitch_deg, roll_deg,
    height_m, focal_px, rms_px and max_px of the residuals."""
    if len(people) < 2 or (fit_focal and len(people) < 3):
        raise ValueError(f"need at least {3 if fit_focal else 2} people, got {len(people)}")
    if any(not (p.height_m > 0) for p in people):
        raise ValueError("every person's height must be positive")
    w, _ = image_size
    f0 = float(focal_px) if focal_px is not None else (w / 2) / math.tan(math.radians(fov_deg) / 2)
    feet = np.array([p.foot_px for p in people], dtype=float)
    heads = np.array([p.head_px for p in people], dtype=float)
    heights = np.array([p.height_m for p in people], dtype=float)
    horizon = np.asarray(horizon_px, dtype=float).reshape(-1, 2)

    def unpack(x):
        pitch, roll, H = x[:3]
        f = math.exp(x[3]) * f0 if fit_focal else f0
        return pitch, roll, H, f, x[3 + fit_focal:].reshape(-1, 2)

    def residuals(x):
        pitch, roll, H, f, ground = unpack(x)
        K, R, t = _ground_arrays(image_size, f, pitch, roll, max(H, 1e-3))
        zeros = np.zeros((len(people), 1))
        r = [(_pinhole(K, R, t, np.hstack([ground, zeros])) - feet).ravel(),
             (_pinhole(K, R, t, np.hstack([ground, heights[:, None]])) - heads).ravel()]
        if len(horizon):
            line = _horizon(K, R)
            r.append(horizon @ line[:2] + line[2])
        r = np.concatenate(r)
        return r if np.isfinite(r).all() else np.nan_to_num(r, nan=1e4)  # the check: ~50 us less per call

    best = None
    for pitch0 in np.radians([10.0, 25.0, 40.0, 55.0, 70.0]):
        for H0 in (3.0, 8.0, 20.0):
            cam0 = ground_camera(image_size, f0, pitch0, 0.0, H0)
            ground0 = np.array([_ground_point(cam0, p) for p in feet])
            x0 = np.concatenate([[pitch0, 0.0, H0], [0.0] if fit_focal else [], ground0.ravel()])
            sol = least_squares(residuals, x0, x_scale="jac")
            if best is None or sol.cost < best.cost:
                best = sol
    pitch, roll, H, f, _ = unpack(best.x)
    camera = ground_camera(image_size, f, pitch, roll, H)
    r = residuals(best.x)
    report = {"pitch_deg": math.degrees(pitch), "roll_deg": math.degrees(roll), "height_m": H, "focal_px": f,
              "rms_px": float(np.sqrt(np.mean(r ** 2))), "max_px": float(np.abs(r).max())}
    return camera, report


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.track.calibrate",
                    description="Set a camera from people of known height on the ground (and the horizon).")
    parser.add_argument("--image-size", nargs=2, type=int, required=True, metavar=("W", "H"), help="image size (px)")
    parser.add_argument("--person", nargs=4, type=float, action="append", required=True,
                        metavar=("FOOT_X", "FOOT_Y", "HEAD_X", "HEAD_Y"),
                        help="one upright person: foot pixel (between the feet) and top-of-head pixel; repeat")
    parser.add_argument("--person-height", type=float, default=1.75,
                        help="height of every person (m); default 1.75")
    parser.add_argument("--horizon", nargs=4, type=float, metavar=("X1", "Y1", "X2", "Y2"),
                        help="two pixels on the horizon (the ground's vanishing line), optional")
    parser.add_argument("--focal", type=float, help="focal length (px); default from --fov")
    parser.add_argument("--fov", type=float, default=60.0, help="assumed horizontal field of view (deg); default 60")
    parser.add_argument("--fit-focal", action="store_true", help="fit the focal length too (>= 3 people)")
    parser.add_argument("--leave-one-out", action="store_true",
                        help="also refit without each person in turn and print the spread (sensitivity)")
    parser.add_argument("--out", required=True, help="camera file to write (.yml/.yaml/.xml)")
    args = parser.parse_args(argv)
    if not args.out.lower().endswith((".yml", ".yaml", ".xml")):
        parser.error(f"--out must end in .yml, .yaml or .xml, got {args.out}")
    if problem := output_problem(args.out):
        parser.error(problem)
    if min(args.image_size) < 2 or args.person_height <= 0 or not 1 < args.fov < 179 or \
            (args.focal is not None and args.focal <= 0):
        parser.error("need --image-size >= 2, --person-height > 0, 1 < --fov < 179, --focal > 0")
    people = [Person((p[0], p[1]), (p[2], p[3]), args.person_height) for p in args.person]
    horizon = [] if args.horizon is None else [args.horizon[:2], args.horizon[2:]]
    try:
        camera, report = camera_from_people(tuple(args.image_size), people, horizon, args.focal, args.fov,
                                            args.fit_focal)
    except ValueError as exc:
        parser.error(str(exc))
    if args.leave_one_out and len(people) > (3 if args.fit_focal else 2):
        for i in range(len(people)):
            _, r = camera_from_people(tuple(args.image_size), people[:i] + people[i + 1:], horizon, args.focal,
                                      args.fov, args.fit_focal)
            print(f"without person {i + 1}: height {r['height_m']:.2f} m, pitch {r['pitch_deg']:.1f} deg, "
                  f"roll {r['roll_deg']:.1f} deg, focal {r['focal_px']:.0f} px, rms {r['rms_px']:.2f} px")
    write_camera(args.out, camera)
    print(f"{args.out}: camera {report['height_m']:.2f} m above the ground, pitch {report['pitch_deg']:.1f} deg down, "
          f"roll {report['roll_deg']:.1f} deg, focal {report['focal_px']:.0f} px; residuals rms "
          f"{report['rms_px']:.2f} px, max {report['max_px']:.2f} px", file=sys.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
