"""The corruption corpus of issue 12 item 4: reproducible (seeded) corrupted copies of the
clean shared clips, on which the smoother and the baselines are measured.

Clean clips: the four motion files of ``tests/data/`` (byte copies of ``shared/data``, so the
corpus builds from a clone): DeepMimic walk, run and jump, and the OpenSim Gait2354 walk.
Each clean clip gives two corpus clips, both with every corruption below:

* ``<clip>-global``: world-frame positions, as a motion-capture or multi-view tracker gives;
* ``<clip>-relative``: pelvis-relative positions (root attribute ``root_relative`` true,
  FORMATS.md): every joint minus the clean pelvis of its frame, so the pelvis sits exactly
  at the origin (it is neither noisy nor an outlier, but it is dropped with its frame).

Length: each corpus clip is the first :data:`CLIP_SECONDS` = 2 s of its clean clip (the
DeepMimic walk has 6.3 s, the run 4 s; the jump, 1.77 s, and the OpenSim walk, 1.2 s, are
whole): two strides of the walk, three of the run, so that the smoother's eight corpus
clips fit one 20-minute evaluation on this machine (the full walk alone took ~13 min at
--rate 60). ``trim`` keeps frames 0 .. floor(2 fps), i.e. 2 s inclusive.

Corruptions, applied in this order (all distances in metres, times in seconds):

1. **Temporally correlated noise.** Each joint j gets its own standard deviation
   ``sigma_j ~ U(0.02, 0.05)`` m *per coordinate*; the noise of each coordinate is white
   Gaussian noise convolved with a discrete Gaussian kernel of standard deviation
   :data:`NOISE_TIME_S` = 1/30 s (1 frame at 30 Hz, 2 at 60 Hz) truncated at 4 standard
   deviations and scaled to unit L2 norm, so the process is stationary with marginal
   standard deviation exactly ``sigma_j`` and autocorrelation
   ``exp(-dt^2 / (4 NOISE_TIME_S^2))`` (a Gaussian of standard deviation sqrt(2)/30 s).
   White noise is drawn for the frames plus the kernel's half-width on each side, so the
   first and last frames are as noisy as the others.
2. **Dropped frames.** Exactly ``round(0.10 T)`` distinct frames, uniformly at random:
   every joint of those frames is NaN.
3. **Dropped joints.** (a) one whole foot (ankle, heel, toe and mtp of a random side)
   missing over one contiguous interval of ``round(0.25 T)`` frames at a random start;
   (b) every joint except the pelvis loses runs of 3-10 frames at random starts until
   :data:`JOINT_GAP_FRACTION` = 5 % of its frames are missing from these runs (runs may
   overlap each other and the dropped frames).
4. **Outliers.** Exactly ``round(0.01 N)`` of the N points still present (the pelvis of a
   relative clip excluded) are displaced by exactly :data:`OUTLIER_M` = 0.20 m in a
   uniformly random 3D direction.

Each corpus clip is a valid FORMATS.md motion file: ``/reference/joints/positions`` holds
the clean clip (world frame, also for the relative variant), ``/reference/ground``,
``/reference/grf``, the other ``/reference`` attributes and ``/subject`` are carried over,
and ``source`` says what was done. The random stream of each corpus clip is
``numpy.random.default_rng([seed, clip index, variant index])``, so one clip does not
depend on which others are built.

``python -m problems.smooth.corpus --out DIR [--seed 0]`` writes ``DIR/<name>.h5`` for every
corpus clip and ``DIR/corpus.json`` (parameters and the realised statistics).
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import BAD_INPUT, Parser
from problems.mocap.motion import Motion, MotionError
from problems.mocap.motion_file import read_motion, write_motion

DATA_DIR = Path(__file__).resolve().parents[2] / "tests" / "data"
"""The clean clips, as copied into the repository's test data."""

CLEAN_CLIPS = ("deepmimic_walk", "deepmimic_run", "deepmimic_jump", "opensim_gait2354_walk")
VARIANTS = ("global", "relative")

NOISE_SIGMA_RANGE_M = (0.02, 0.05)
NOISE_TIME_S = 1.0 / 30.0
DROP_FRAME_FRACTION = 0.10
FOOT_GAP_FRACTION = 0.25
JOINT_GAP_FRACTION = 0.05
JOINT_GAP_RUN_FRAMES = (3, 10)
OUTLIER_FRACTION = 0.01
OUTLIER_M = 0.20
FOOT_JOINTS = ("ankle", "heel", "toe", "mtp")
CLIP_SECONDS = 2.0


@dataclass(frozen=True, eq=False)
class CorpusClip:
    """One corrupted clip and the record of what was done to it.

    ``motion`` has the corrupted positions and the clean clip in ``reference_positions``;
    ``noise_sigma`` (J,) m per coordinate; ``dropped_frames`` sorted frame indices;
    ``missing`` (T, J) every point that is NaN; ``outliers`` (T, J) the displaced points;
    ``foot_gap`` (side "l"/"r", first frame, number of frames)."""

    name: str
    clean_name: str
    variant: str
    seed: int
    motion: Motion
    noise_sigma: np.ndarray
    dropped_frames: np.ndarray
    missing: np.ndarray
    outliers: np.ndarray
    foot_gap: tuple[str, int, int]

    @property
    def root_relative(self) -> bool:
        return self.motion.root_relative


def gaussian_kernel(sigma_frames: float) -> np.ndarray:
    """Discrete Gaussian of standard deviation ``sigma_frames``, truncated at 4 standard
    deviations (at least one tap each side) and scaled to unit L2 norm."""
    half = max(1, int(math.ceil(4.0 * sigma_frames)))
    i = np.arange(-half, half + 1, dtype=np.float64)
    g = np.exp(-0.5 * (i / sigma_frames) ** 2)
    return g / np.linalg.norm(g)


def correlated_noise(rng: np.random.Generator, n_frames: int, shape: tuple[int, ...], fps: float,
                     time_s: float = NOISE_TIME_S) -> np.ndarray:
    """(n_frames, *shape) stationary Gaussian noise of unit marginal standard deviation,
    white noise convolved over time with :func:`gaussian_kernel` of ``time_s * fps`` frames."""
    g = gaussian_kernel(time_s * fps)
    half = (len(g) - 1) // 2
    white = rng.standard_normal((n_frames + 2 * half, *shape))
    out = np.zeros((n_frames, *shape))
    for i, w in enumerate(g):
        out += w * white[i:i + n_frames]
    return out


def _joint_gaps(rng: np.random.Generator, n_frames: int) -> np.ndarray:
    """(n_frames,) bool: runs of 3-10 frames at random starts until 5 % are missing."""
    target = int(round(JOINT_GAP_FRACTION * n_frames))
    gap = np.zeros(n_frames, dtype=bool)
    lo, hi = JOINT_GAP_RUN_FRAMES
    while gap.sum() < target:
        length = int(rng.integers(lo, hi + 1))
        start = int(rng.integers(0, n_frames - length + 1))
        gap[start:start + length] = True
    return gap


def corrupt(clean: Motion, rng: np.random.Generator, relative: bool
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, int, int]]:
    """Apply the module's corruptions to the clean positions of ``clean`` (no NaN allowed).
    Returns (positions, noise_sigma, dropped_frames, missing, outliers, foot_gap)."""
    p = np.array(clean.positions, dtype=np.float64)
    if not np.all(np.isfinite(p)):
        raise ValueError("the clean clip must have every joint in every frame")
    T, J, _ = p.shape
    names = clean.names
    pelvis = names.index("pelvis") if "pelvis" in names else None
    if relative:
        if pelvis is None:
            raise ValueError("a pelvis-relative variant needs the pelvis")
        p = p - p[:, pelvis:pelvis + 1, :]
    exact = np.zeros(J, dtype=bool)                   # joints kept noise- and outlier-free
    if relative:
        exact[pelvis] = True

    sigma = rng.uniform(*NOISE_SIGMA_RANGE_M, size=J)
    sigma[exact] = 0.0
    p += sigma[None, :, None] * correlated_noise(rng, T, (J, 3), clean.fps)

    missing = np.zeros((T, J), dtype=bool)
    dropped = np.sort(rng.choice(T, size=int(round(DROP_FRAME_FRACTION * T)), replace=False))
    missing[dropped] = True
    side = "l" if rng.integers(2) == 0 else "r"
    length = int(round(FOOT_GAP_FRACTION * T))
    start = int(rng.integers(0, T - length + 1))
    for part in FOOT_JOINTS:
        if f"{side}_{part}" in names:
            missing[start:start + length, names.index(f"{side}_{part}")] = True
    for j in range(J):
        if j != pelvis:
            missing[:, j] |= _joint_gaps(rng, T)

    candidates = np.argwhere(~missing & ~exact[None, :])
    n_out = int(round(OUTLIER_FRACTION * len(candidates)))
    chosen = candidates[rng.choice(len(candidates), size=n_out, replace=False)]
    direction = rng.standard_normal((n_out, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    outliers = np.zeros((T, J), dtype=bool)
    outliers[chosen[:, 0], chosen[:, 1]] = True
    p[chosen[:, 0], chosen[:, 1]] += OUTLIER_M * direction
    p[missing] = np.nan
    return p, sigma, dropped, missing, outliers, (side, start, length)


def trim(clean: Motion, seconds: float = CLIP_SECONDS) -> Motion:
    """The first ``seconds`` of ``clean`` (frames 0 .. floor(seconds fps)); ``clean`` itself
    when it is not longer. A clip with force plates is not trimmed (their samples would have
    to be cut too): refuse it rather than misalign them."""
    n = int(math.floor(seconds * clean.fps + 1e-9)) + 1
    if clean.n_frames <= n:
        return clean
    if clean.reference_grf is not None:
        raise ValueError(f"cannot trim a clip with force plates to {seconds:g} s")
    cut = {"positions": np.array(clean.positions[:n])}
    if clean.confidence is not None:
        cut["confidence"] = np.array(clean.confidence[:n])
    if clean.reference_positions is not None:
        cut["reference_positions"] = np.array(clean.reference_positions[:n])
    return replace(clean, **cut, source=f"first {seconds:g} s of {clean.source}")


def build_clip(clean: Motion, clean_name: str, variant: str, seed: int,
               seconds: float | None = CLIP_SECONDS) -> CorpusClip:
    """The corpus clip ``<clean_name>-<variant>`` of the first ``seconds`` (default
    :data:`CLIP_SECONDS`; None: the whole clip) of ``clean`` for ``seed``."""
    if seconds is not None:
        clean = trim(clean, seconds)
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r} (expected one of {', '.join(VARIANTS)})")
    index = CLEAN_CLIPS.index(clean_name) if clean_name in CLEAN_CLIPS else len(CLEAN_CLIPS)
    rng = np.random.default_rng([seed, index, VARIANTS.index(variant)])
    relative = variant == "relative"
    p, sigma, dropped, missing, outliers, foot_gap = corrupt(clean, rng, relative)
    source = (f"corruption corpus (problems.smooth.corpus, seed {seed}, variant {variant}) of "
              f"{clean_name}: {clean.source}")
    motion = replace(clean, positions=p, confidence=None, source=source,
                     reference_positions=np.array(clean.positions), root_relative=relative)
    return CorpusClip(name=f"{clean_name}-{variant}", clean_name=clean_name, variant=variant, seed=seed,
                      motion=motion, noise_sigma=sigma, dropped_frames=dropped,
                      missing=missing, outliers=outliers, foot_gap=foot_gap)


def build_corpus(seed: int = 0, data_dir: Path = DATA_DIR, clips: Sequence[str] = CLEAN_CLIPS,
                 seconds: float | None = CLIP_SECONDS) -> list[CorpusClip]:
    """Every corpus clip (each clean clip of ``clips`` in each variant, the first ``seconds``
    of it: :func:`build_clip`), in memory."""
    out = []
    for name in clips:
        clean = read_motion(Path(data_dir) / f"{name}.h5")
        for variant in VARIANTS:
            out.append(build_clip(clean, name, variant, seed, seconds))
    return out


def write_clip(path: str | os.PathLike[str], clip: CorpusClip) -> None:
    """Write ``clip`` as a FORMATS.md motion file, atomically (with ``root_relative``)."""
    write_motion(path, clip.motion)


def statistics(clip: CorpusClip) -> dict:
    """What was realised: noise standard deviation estimated from the present non-outlier
    points (m, per coordinate, pooled over the noisy joints), fractions of dropped frames,
    missing points and outliers (of the present points)."""
    m = clip.motion
    clean = np.array(m.reference_positions)
    if clip.root_relative:
        pelvis = m.names.index("pelvis")
        clean = clean - clean[:, pelvis:pelvis + 1]
    ok = ~clip.missing & ~clip.outliers & (clip.noise_sigma > 0)[None, :]
    err = (np.asarray(m.positions) - clean)[ok]
    present = ~clip.missing
    return {
        "name": clip.name, "variant": clip.variant, "root_relative": clip.root_relative,
        "frames": int(m.n_frames), "fps": float(m.fps), "joints": len(m.names),
        "noise_rms_m": float(np.sqrt(np.mean(err ** 2))),
        "noise_sigma_rms_m": float(np.sqrt(np.mean(clip.noise_sigma[clip.noise_sigma > 0] ** 2))),
        "dropped_frame_fraction": float(len(clip.dropped_frames) / m.n_frames),
        "missing_point_fraction": float(clip.missing.mean()),
        "outlier_fraction_of_present": float(clip.outliers.sum() / present.sum()),
        "foot_gap": {"side": clip.foot_gap[0], "first_frame": clip.foot_gap[1], "frames": clip.foot_gap[2]},
    }


def parameters() -> dict:
    """The corruption parameters, for the corpus manifest and the results."""
    return {
        "noise_sigma_range_m_per_coordinate": list(NOISE_SIGMA_RANGE_M),
        "noise_kernel_std_s": NOISE_TIME_S,
        "drop_frame_fraction": DROP_FRAME_FRACTION,
        "foot_gap_fraction": FOOT_GAP_FRACTION,
        "joint_gap_fraction": JOINT_GAP_FRACTION,
        "joint_gap_run_frames": list(JOINT_GAP_RUN_FRAMES),
        "outlier_fraction": OUTLIER_FRACTION,
        "outlier_m": OUTLIER_M,
    }


def write_corpus(directory: str | os.PathLike[str], seed: int = 0) -> list[Path]:
    """Build the corpus and write every clip plus ``corpus.json``; returns the clip paths."""
    directory = Path(directory)
    clips = build_corpus(seed)
    paths = []
    for clip in clips:
        path = directory / f"{clip.name}.h5"
        write_clip(path, clip)
        paths.append(path)
    manifest = {"seed": seed, "parameters": parameters(), "clips": [statistics(c) for c in clips]}
    with atomic_path(directory / "corpus.json") as tmp:
        tmp.write_text(json.dumps(manifest, indent=2) + "\n")
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.smooth.corpus",
                    description="Write the seeded corruption corpus of the smoothing evaluation "
                                "(issue 12 item 4) as FORMATS.md motion files.")
    parser.add_argument("--out", required=True, type=Path,
                        help="directory for <clip>-<variant>.h5 and corpus.json (created if absent)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (integer >= 0; default 0)")
    args = parser.parse_args(argv)
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    if args.out.exists() and not args.out.is_dir():
        parser.error(f"--out {args.out} exists and is not a directory")
    try:
        paths = write_corpus(args.out, args.seed)
    except (MotionError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return BAD_INPUT
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
