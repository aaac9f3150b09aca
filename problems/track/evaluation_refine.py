"""``python -m problems.track.evaluation_refine FROM --out OUT``: the keypoint cases of an
evaluation run with ``--keep-paths`` refined again by ``map_refine`` (its current defaults)
from their kept filter MAP paths, without running the filters.

FROM is an ``evaluation`` output directory (``cases/*.json``, ``paths/*.npz``; its
subdirectories with cases too, e.g. the seeds' occlusion pairs ``seedS``). Each keypoint case
with a kept path is written to the same place under OUT with the refined path's errors
(``abs_mm``, ``rel_mm``, per frame, per joint; mm against the clip's 3D truth) and timings
(``refine_seconds``; ``seconds`` = the filter's + the new refinement's), every other field
(the filter's ``filter_*`` errors, ESS, ...) unchanged, and ``refined_again_from`` = FROM;
its refined path goes to OUT/paths. The filter's MAP path is refined exactly as
``pipeline.track`` refines it (``map_refine.refine_path`` with the case's fitted body,
frame rate and keypoint render), so at unchanged defaults the errors are the case's own.
Reports: ``python -m problems.track.evaluation --out OUT --report-only ...`` (main cases,
occlusion pair, sweep) and ``--occlusion-only --seed S --out OUT/seedS`` (runs nothing when
its two cases are there). ``--ground-sd M``: ``map_refine``'s ground term with sd M (m;
default ``map_refine.GROUND_SD``); ``--no-ground``: without it (the refinement before session 14). Bad input (no cases/ and paths/, a case file that is
not an evaluation case's JSON): one line, exit 2, nothing written.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import Parser, output_dir_problem
from problems.track.evaluation import path_file
from problems.track.map_refine import refine_path
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions
from problems.track.synthetic_clips import joint_errors, make_clip, observations, per_joint_rel_mm


def refine_again(case: dict, filter_joints: np.ndarray, **options: Any) -> tuple[dict, np.ndarray]:
    """The keypoint ``case`` (an ``evaluation.run_case`` dict) with its filter MAP path
    ``filter_joints`` (T, 18, 3) m refined again (``map_refine.refine_path`` with ``options``
    over its defaults): the updated case and the refined joints (T, 18, 3) m."""
    if case.get("likelihood") != "keypoints" or not case.get("body"):
        raise ValueError(f"{case.get('clip')}: not a keypoint case with a fitted body; cannot refine it again")
    name = str(case["clip"])
    clip = make_clip(name.removesuffix("_occluded"), occlude=name.endswith("_occluded"))
    obs = observations(clip, "keypoints", JOINT_NAMES, int(case["seed"]), float(case["keypoint_sigma_px"]))
    start = time.perf_counter()
    joints = refine_path(np.asarray(filter_joints, dtype=float), obs.likelihood, BodyDimensions(**case["body"]),
                         float(case["fps"]), **options).joints
    seconds = time.perf_counter() - start
    truth = np.asarray(clip.motion.positions)
    absolute, relative, common = joint_errors(joints, JOINT_NAMES, truth, clip.motion.names)
    new = {**case, "abs_mm": float(np.mean(absolute)), "rel_mm": float(np.mean(relative)),
           "abs_per_frame": absolute.tolist(), "rel_per_frame": relative.tolist(), "joints": list(common),
           "rel_per_joint_mm": per_joint_rel_mm(joints, JOINT_NAMES, truth, clip.motion.names),
           "refine_seconds": seconds,
           "seconds": float(case["seconds"]) - float(case.get("refine_seconds") or 0.0) + seconds}
    new["frames_per_second"] = new["frames"] / new["seconds"]
    return new, joints


def _write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        write(tmp)


CASE_KEYS = ("clip", "likelihood", "prior", "particles", "seed")
"""The fields of every ``evaluation.run_case`` JSON that name its kept path."""
REFINE_KEYS = ("fps", "keypoint_sigma_px", "seconds", "frames", "body", "abs_mm", "rel_mm")
"""The further fields of a kept keypoint case that refining it again reads."""


def kept_cases(source: Path) -> tuple[list[tuple[Path, dict, Path]], list[str]]:
    """(case file, case, kept path file) of every keypoint case of ``source``/cases with a
    kept path, and the keys of the others; ValueError naming the file for a case file that
    is not an evaluation case's JSON (so nothing is written before all are read)."""
    todo, skipped = [], []
    for case_path in sorted((source / "cases").glob("*.json")):
        try:
            case = json.loads(case_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ValueError(f"{case_path}: not readable as JSON ({e})") from None
        _require(case_path, case, CASE_KEYS)
        kept = path_file(source / "paths", case["clip"], case["likelihood"], case["prior"], case["particles"],
                         case["seed"])
        if case["likelihood"] != "keypoints" or not kept.is_file():
            skipped.append(case_path.stem)
        else:
            _require(case_path, case, REFINE_KEYS)
            todo.append((case_path, case, kept))
    return todo, skipped


def _require(case_path: Path, case: Any, keys: Sequence[str]) -> None:
    """ValueError naming ``case_path`` unless ``case`` is a dict with every one of ``keys``."""
    missing = [k for k in keys if k not in case] if isinstance(case, dict) else list(keys)
    if missing:
        raise ValueError(f"{case_path}: not an evaluation case (no {', '.join(missing)})")


def refine_directory(todo: list[tuple[Path, dict, Path]], source: Path, out: Path, **options: Any) -> None:
    """The cases ``todo`` (``kept_cases(source)``) refined again (``refine_again`` with
    ``options``) into ``out``/cases and ``out``/paths."""
    for case_path, case, kept in todo:
        with np.load(kept) as f:
            filter_joints = f["filter_joints"]
        new, joints = refine_again(case, filter_joints, **options)
        new["refined_again_from"] = str(source)
        _write(out / "cases" / case_path.name, lambda tmp: tmp.write_text(json.dumps(new)))

        def save(tmp: Path) -> None:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, filter_joints=filter_joints, joints=joints, names=np.array(JOINT_NAMES))

        _write(out / "paths" / kept.name, save)
        print(f"{out.name}/{case_path.stem}: rel {case['rel_mm']:.1f} -> {new['rel_mm']:.1f} mm, "
              f"abs {case['abs_mm']:.1f} -> {new['abs_mm']:.1f} mm", flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m problems.track.evaluation_refine",
               description="Refine the kept filter MAP paths of an evaluation run (--keep-paths) again with the "
                           "current map_refine defaults; write the cases with their new errors.")
    p.add_argument("source", help="evaluation output directory with cases/ and paths/ (and seed subdirectories)")
    p.add_argument("--out", required=True, help="output directory (cases/, paths/ and the same subdirectories)")
    p.add_argument("--ground-sd", type=float, default=None,
                   help="m: map_refine's ground term with this sd (default map_refine.GROUND_SD, 0.03)")
    p.add_argument("--no-ground", action="store_true", help="refine without map_refine's ground term")
    args = p.parse_args(argv)
    source, out = Path(args.source), Path(args.out)
    if not (source / "cases").is_dir() or not (source / "paths").is_dir():
        p.error(f"{args.source}: no cases/ and paths/ directories (an evaluation run with --keep-paths)")
    if source.resolve() == out.resolve():
        p.error("--out must differ from the source directory")
    if args.ground_sd is not None and not args.ground_sd > 0:
        p.error("--ground-sd must be > 0")
    if args.no_ground and args.ground_sd is not None:
        p.error("--no-ground excludes --ground-sd")
    if problem := output_dir_problem(args.out):
        p.error(problem)
    dirs = [source] + sorted(d for d in source.iterdir() if (d / "cases").is_dir() and (d / "paths").is_dir())
    try:
        found = [(where, *kept_cases(where)) for where in dirs]
    except ValueError as e:
        p.error(str(e))
    options = {"ground_sd": None} if args.no_ground else {} if args.ground_sd is None else {"ground_sd": args.ground_sd}
    for where, todo, skipped in found:
        refine_directory(todo, where, out / where.relative_to(source), **options)
        if skipped:
            print(f"{where}: not refined again (no kept keypoint path): {', '.join(skipped)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
